"""Idle AGVs make way through the API (api-contract.md, third wave): the map fields,
`movable` on PUT and PATCH …/agvs, a route request without `start`, `made_way` in the
answer (dry and committed), the make-way route's event and VDA 5050 order, a restart that
restores it, and the errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.api.test_durability import everything
from tests.support.api import assert_problem
from tests.support.apps import make_app

MAP = "/v1/maps/aisle"
#: Row 1 of a 3 × 7 grid with a pocket below node 4 (11, 18) and 17 beside 18.
AISLE: dict[str, Any] = {
    "id": "aisle",
    "grid": {"rows": 3, "cols": 7, "blocked_nodes": [8, 9, 10, 12, 13, 14, 15, 16, 19, 20,
                                                      21]},
    "vehicle": {"speed": 1.0, "acceleration": None, "deceleration": None,
                "rotation_time": 1.0, "clearance": 0.5},
    "idle_agvs": "make_way",
}


def setup(c: TestClient, **fields: Any) -> None:
    r = c.post("/v1/maps", json={**AISLE, **fields})
    assert r.status_code == 201, r.text
    assert c.put(f"{MAP}/agvs/P", json={"node": 3, "heading": "E", "since": 0.0,
                                        "movable": True}).status_code == 200


def test_map_fields_are_answered_and_checked(client: TestClient) -> None:
    r = client.post("/v1/maps", json={**AISLE, "no_parking": [11], "make_way_depth": 2,
                                      "make_way_timeout": 12.5})
    assert r.status_code == 201, r.text
    body = r.json()
    assert (body["idle_agvs"], body["no_parking"], body["make_way_depth"],
            body["make_way_timeout"]) == ("make_way", [11], 2, 12.5)
    for bad in ({"idle_agvs": "shove"}, {"make_way_depth": -1}, {"make_way_timeout": 0},
                {"no_parking": [999]}):
        r = client.post("/v1/maps", json={**AISLE, "id": "other", **bad})
        assert r.status_code in (404, 422), (bad, r.text)
    assert client.get("/v1/maps/other").status_code == 404  # nothing half-registered


def test_a_route_request_moves_the_idle_agv_in_its_way(client: TestClient) -> None:
    setup(client)
    dry = client.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1, "goal": 7,
                                             "start_time": 0.0, "dry_run": True})
    assert dry.status_code == 200, dry.text
    assert [m["agv_id"] for m in dry.json()["made_way"]] == ["P"]
    assert client.get(f"{MAP}/agvs/P").json()["state"] == "idle"  # nothing committed
    r = client.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1, "goal": 7,
                                           "start_time": 0.0})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["reason"] == "request" and body["for_agv"] is None
    (moved,) = body["made_way"]
    assert moved["agv_id"] == "P" and moved["reason"] == "make_way"
    assert moved["for_agv"] == "A"
    assert [s["node"] for s in moved["steps"]] == [3, 4, 11]
    moved.pop("made_way", None)
    assert client.get(f"{MAP}/routes/P").json() == moved
    agv = client.get(f"{MAP}/agvs/P").json()
    assert agv["state"] == "routed" and agv["movable"] is True and agv["node"] == 11


def test_the_make_way_route_is_announced_and_exported_as_an_order(client: TestClient) -> None:
    setup(client)
    assert client.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1, "goal": 7,
                                              "start_time": 0.0}).status_code == 201
    fleet = client.app.state.agv.registry.get("aisle")  # type: ignore[attr-defined]
    committed = [e.data for e in fleet.events.since(0) if e.type == "route.committed"]
    assert [(r.agv_id, r.reason) for r in committed] == [("P", "make_way"), ("A", "request")]
    order = client.get(f"{MAP}/routes/P/order")
    assert order.status_code == 200, order.text
    o = order.json()
    assert [n["nodeId"] for n in o["nodes"]] == ["3", "4", "11"]
    assert [e["startNodeId"] for e in o["edges"]] == ["3", "4"]


def test_patch_agvs_and_a_request_without_start(client: TestClient) -> None:
    assert client.post("/v1/maps", json=AISLE).status_code == 201
    assert_problem(client.patch(f"{MAP}/agvs/P", json={"movable": True}), 404, "not-found")
    assert client.put(f"{MAP}/agvs/P", json={"node": 3, "heading": "E", "since": 0.0}
                      ).json()["movable"] is False
    # Not movable: A cannot pass.
    assert_problem(client.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1, "goal": 7,
                                                      "start_time": 0.0}), 409, "no-route")
    r = client.patch(f"{MAP}/agvs/P", json={"movable": True})
    assert r.status_code == 200 and r.json()["movable"] is True and r.json()["node"] == 3
    assert_problem(client.patch(f"{MAP}/agvs/P", json={"speed": 2}), 422,
                   "validation-error")
    assert client.put(f"{MAP}/agvs/A", json={"node": 1, "heading": "E", "since": 0.0}
                      ).status_code == 200
    r = client.post(f"{MAP}/routes", json={"agv_id": "A", "goal": 7, "start_time": 0.0})
    assert r.status_code == 201, r.text
    assert r.json()["start"] == 1 and [m["agv_id"] for m in r.json()["made_way"]] == ["P"]
    # An AGV the map does not know needs its start.
    assert_problem(client.post(f"{MAP}/routes", json={"agv_id": "Z", "goal": 2}), 422,
                   "invalid-request")


@pytest.mark.parametrize("execution", ["timetable", "confirmed"])
def test_a_restart_restores_make_way_routes(tmp_path: Path, execution: str) -> None:
    path = str(tmp_path / "state.db")
    with TestClient(make_app(state_path=path)) as c:
        setup(c, execution=execution)
        assert c.put(f"{MAP}/agvs/Q", json={"node": 11, "heading": "N", "since": 0.0,
                                            "movable": True}).status_code == 200
        r = c.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1, "goal": 7,
                                          "start_time": 0.0})
        assert r.status_code == 201, r.text
        assert [m["agv_id"] for m in r.json()["made_way"]] == ["Q", "P"]
        before = everything(c)
    with TestClient(make_app(state_path=path)) as c:
        assert everything(c) == before
        routes = {r["agv_id"]: r for r in c.get(f"{MAP}/routes").json()["items"]}
        assert routes["P"]["reason"] == routes["Q"]["reason"] == "make_way"
