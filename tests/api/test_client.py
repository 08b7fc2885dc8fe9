"""The typed client (app/client.py), sync over FastAPI's TestClient and async over ASGI:
one method per operation, typed results, ApiError carrying the problem+json."""

from __future__ import annotations

import asyncio
import json

import httpx
import pytest
from fastapi.testclient import TestClient

from app.client import AgvClient, ApiError, AsyncAgvClient
from app.schemas import ClosureCreate, MapCreate, RouteBatchCreate, RoutePublic, VehicleCreate
from tests.support.apps import make_app


def test_sync_client_covers_the_operations() -> None:
    with TestClient(make_app()) as http, AgvClient(http=http) as agv:
        assert agv.healthz().status == "ok" and agv.readyz().maps == 1
        created = agv.create_map(MapCreate.model_validate(
            {"id": "c", "grid": {"rows": 4, "cols": 4}}))
        assert created.id == "c" and [m.id for m in agv.list_maps()] == ["paper-8x8", "c"]
        assert agv.get_map("c", geometry=True).nodes
        route = agv.plan_route("c", "A", 1, 4, start_time=0.0, start_heading="E")
        assert isinstance(route, RoutePublic) and route.arrival_time == 3.5
        assert route.made_way == []
        dry = agv.plan_route("c", "B", 13, 16, start_time=0.0, dry_run=True)
        resource = RoutePublic.model_validate(route.model_dump(exclude={"made_way"}))
        assert dry.steps[-1].node == 16 and agv.list_routes("c") == [resource]
        assert agv.get_route("c", "A") == resource
        windows = agv.list_reservations("c", agv_id="A")
        assert [w.node for w in windows] == [1, 2, 3, 4]
        assert agv.list_reservations("c", node=4, start=0.0, end=10.0)[0].agv_id == "A"
        hold = agv.create_hold("c", "crew", 16, 0.0, 9.0)
        assert agv.get_reservation("c", hold.id) == hold
        agv.delete_hold("c", hold.id)
        order = agv.get_route_order("c", "A")
        assert order is not None and order.orderUpdateId == 0
        assert order.nodes[0].nodeId == "1" and order.nodes[-1].nodeId == "4"
        delayed = agv.report_delay("c", "A", until=5.0, node=1)
        assert delayed.agv_id == "A"
        progress = agv.report_progress("c", "A", node=3)
        assert progress.node == 3 and progress.released >= 2
        assert agv.report_progress("c", "A", time=100.0).time == 100.0
        assert agv.get_clock("c").time == 100.0
        assert agv.advance_clock("c", 150.0).time == 150.0
        assert agv.get_route_order("c", "A", after_update=0) is None  # nothing new
        idle = agv.set_agv_idle("c", "I", 9, heading="N", since=1.0)
        assert idle.state == "idle" and agv.get_agv("c", "I") == idle
        slow = agv.set_agv_idle("c", "T", 5, vehicle=VehicleCreate(speed=0.5))
        assert slow.state == "idle"
        tugger = agv.plan_route("c", "T", 5, 8, start_time=300.0, dry_run=True)
        agv.remove_agv("c", "T")
        assert tugger.arrival_time > agv.plan_route("c", "U", 5, 8, start_time=300.0,
                                                    dry_run=True).arrival_time
        assert {a.agv_id for a in agv.list_agvs("c")} == {"A", "I"}
        agv.remove_agv("c", "I")
        agv.release_route("c", "A")
        assert agv.list_routes("c") == []
        # A batch (dry run, then committed) and a lane closure round trip.
        wave = {"requests": [{"agv_id": "P", "start": 1, "goal": 4, "start_time": 200.0},
                             {"agv_id": "Q", "start": 4, "goal": 1, "start_time": 200.0}]}
        planned = agv.plan_route_batch("c", {**wave, "dry_run": True})
        assert [r.agv_id for r in planned.items] == ["P", "Q"] and agv.list_routes("c") == []
        batch = agv.plan_route_batch("c", RouteBatchCreate.model_validate(wave))
        assert batch.stats.planned == 2 and {r.agv_id for r in agv.list_routes("c")} == {"P", "Q"}
        closure = agv.create_closure("c", ClosureCreate.model_validate(
            {"lanes": [[13, 14]], "start": 500.0, "end": 600.0, "reason": "spill"}))
        assert closure.lanes == [[13, 14]] and closure.end == 600.0
        assert agv.list_closures("c") == [agv.get_closure("c", closure.id)]
        agv.delete_closure("c", closure.id)
        assert agv.list_closures("c") == []
        # Idle AGVs make way: a movable one on the goal is moved with the request.
        agv.create_map({"id": "w", "grid": {"rows": 2, "cols": 4}, "idle_agvs": "make_way"})
        assert agv.set_agv_idle("w", "P", 4, since=0.0).movable is False
        assert agv.update_agv("w", "P", movable=True).movable is True
        agv.set_agv_idle("w", "A", 1, heading="E", since=0.0)
        answer = agv.plan_route("w", "A", None, 4, start_time=0.0)
        assert answer.start == 1 and [m.agv_id for m in answer.made_way] == ["P"]
        assert agv.get_route("w", "P").reason == "make_way"
        agv.delete_map("w")
        agv.delete_map("c")
        with pytest.raises(ApiError) as caught:
            agv.get_map("c")
        assert caught.value.status == 404 and caught.value.kind == "not-found"


def test_api_error_carries_the_problem() -> None:
    with TestClient(make_app()) as http, AgvClient(http=http) as agv:
        agv.plan_route("paper-8x8", "A", 1, 8, start_time=0.0)
        with pytest.raises(ApiError) as caught:
            agv.plan_route("paper-8x8", "B", 2, 8, start_time=0.0)
        e = caught.value
        assert e.status == 409 and e.type == "/problems/no-route" and e.kind == "no-route"
        assert "'A'" in e.detail and e.problem.instance == "/v1/maps/paper-8x8/routes"
        with pytest.raises(ApiError) as caught:
            agv.create_map({"grid": {"rows": 0, "cols": 1}})
        assert caught.value.errors[0]["loc"] == ["body", "grid", "rows"]


def test_api_key_is_sent() -> None:
    with TestClient(make_app(api_keys="k")) as http:
        with pytest.raises(ApiError) as caught:
            AgvClient(http=http).list_maps()
        assert caught.value.status == 401
    with TestClient(make_app(api_keys="k")) as http:
        assert AgvClient(http=http, api_key="k").list_maps()[0].id == "paper-8x8"


def test_a_non_problem_error_still_raises() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(502, text="bad gateway")

    http = httpx.Client(transport=httpx.MockTransport(handler), base_url="http://x")
    with pytest.raises(ApiError) as caught:
        AgvClient(http=http).healthz()
    assert caught.value.status == 502 and "bad gateway" in caught.value.detail


def test_async_client() -> None:
    async def main() -> None:
        transport = httpx.ASGITransport(app=make_app())
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as http:
            agv = AsyncAgvClient(http=http)
            assert (await agv.healthz()).status == "ok"
            assert (await agv.readyz()).maps == 1
            await agv.create_map({"id": "a", "grid": {"rows": 2, "cols": 2}})
            assert len(await agv.list_maps()) == 2
            assert (await agv.get_map("a", geometry=True)).blocked_nodes == []
            route = await agv.plan_route("a", "A", 1, 2, start_time=0.0)
            resource = RoutePublic.model_validate(route.model_dump(exclude={"made_way"}))
            assert route.arrival_time == 1.5 and await agv.list_routes("a") == [resource]
            assert await agv.get_route("a", "A") == resource
            assert (await agv.set_agv_idle("a", "M", 4, movable=True)).movable is True
            assert (await agv.update_agv("a", "M", movable=False)).movable is False
            await agv.remove_agv("a", "M")
            windows = await agv.list_reservations("a")
            assert await agv.get_reservation("a", windows[0].id) == windows[0]
            hold = await agv.create_hold("a", "crew", 4, 0.0, None)
            await agv.delete_hold("a", hold.id)
            assert (await agv.get_route_order("a", "A")) is not None
            assert (await agv.report_delay("a", "A", until=3.0)).agv_id == "A"
            assert (await agv.report_progress("a", "A", node=2)).released >= 1
            assert (await agv.advance_clock("a", 60.0)).time == 60.0
            assert (await agv.get_clock("a")).time == 60.0
            idle = await agv.set_agv_idle("a", "I", 3)
            assert await agv.get_agv("a", "I") == idle and len(await agv.list_agvs("a")) == 2
            await agv.remove_agv("a", "I")
            await agv.release_route("a", "A")
            batch = await agv.plan_route_batch("a", {"requests": [
                {"agv_id": "B", "start": 1, "goal": 2, "start_time": 50.0}]})
            assert [r.agv_id for r in batch.items] == ["B"]
            closure = await agv.create_closure("a", {"nodes": [4], "start": 90.0,
                                                     "end": 95.0})
            assert (await agv.get_closure("a", closure.id)).nodes == [4]
            assert await agv.list_closures("a") == [closure]
            await agv.delete_closure("a", closure.id)
            await agv.release_route("a", "B")
            with pytest.raises(ApiError) as caught:
                await agv.plan_route("a", "X", 1, 9)
            assert caught.value.kind == "unknown-node"
            await agv.delete_map("a")
            await agv.aclose()

    asyncio.run(main())


def test_options_go_into_the_request_body() -> None:
    """`replan`, and a vehicle profile of the AGV's own, reach the API as its schema
    names them (only when given)."""
    sent: list[dict[str, object]] = []

    def handler(request: httpx.Request) -> httpx.Response:
        sent.append(json.loads(request.content))
        return httpx.Response(500, json={"type": "about:blank", "title": "stop",
                                         "status": 500})

    http = httpx.Client(transport=httpx.MockTransport(handler), base_url="http://x")
    agv = AgvClient(http=http)
    tugger = {"speed": 0.5, "clearance": 0.5}
    for call in (lambda: agv.plan_route("m", "A", 1, 2, replan=True, vehicle=tugger),
                 lambda: agv.plan_route("m", "A", 1, 2),
                 lambda: agv.set_agv_idle("m", "A", 3, vehicle=tugger)):
        with pytest.raises(ApiError):
            call()
    assert sent[0]["replan"] is True and sent[0]["vehicle"] == tugger
    assert "replan" not in sent[1] and "vehicle" not in sent[1]
    assert sent[2]["vehicle"] == tugger
