"""`/v1/maps/{map_id}/closures` (api-contract.md "Fleet operations"): closing nodes and
lanes, what it does to the routes that meet them (re-timed, blocked, pending, re-planned),
reopening, and every error path — a refused closure changes nothing."""

from __future__ import annotations

import itertools
from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem

MAP = "/v1/maps/paper-8x8"
B = "/v1/maps/hall-b"


def _route(client: TestClient, base: str, agv: str, start: int, goal: int) -> dict[str, Any]:
    r = client.post(f"{base}/routes", json={"agv_id": agv, "start": start, "goal": goal,
                                            "start_time": 0, "start_heading": "E"})
    assert r.status_code == 201, r.text
    body: dict[str, Any] = r.json()
    return body


def _close(client: TestClient, base: str, **body: Any) -> dict[str, Any]:
    r = client.post(f"{base}/closures", json=body)
    assert r.status_code == 201, r.text
    closure: dict[str, Any] = r.json()
    assert r.headers["location"] == f"{base}/closures/{closure['id']}"
    return closure


def _events(client: TestClient, map_id: str) -> list[tuple[str, Any]]:
    fleet = client.app.state.agv.registry.get(map_id)  # type: ignore[attr-defined]
    return [(e.type, e.data) for e in fleet.events.since(0)]


def _arrival(route: dict[str, Any], node: int) -> float:
    return float(next(s["atime"] for s in route["steps"] if s["node"] == node))


def _hall_b(client: TestClient) -> None:
    r = client.post("/v1/maps", json={"id": "hall-b", "grid": {"rows": 8, "cols": 8},
                                      "execution": "confirmed"})
    assert r.status_code == 201, r.text


def test_a_closed_node_retimes_the_unreleased_steps_after_it(client: TestClient) -> None:
    before = _route(client, MAP, "AGV1", 1, 8)
    assert before["released_until"] == 3
    closure = _close(client, MAP, nodes=[6], start=0.0, end=20.0, reason="spill")
    assert closure == {"id": "c-1", "nodes": [6], "lanes": [], "start": 0.0, "end": 20.0,
                       "reason": "spill", "state": "active", "waiting_for": [],
                       "affected": ["AGV1"], "replanned": []}
    after = client.get(f"{MAP}/routes/AGV1").json()
    # Its window at 6 starts (arrival − clearance) once the closure has ended.
    assert _arrival(after, 6) - 0.5 >= 20.0 - 1e-6
    assert _arrival(after, 3) == _arrival(before, 3)
    assert after["waiting_for"] == []
    windows = client.get(f"{MAP}/reservations", params={"node": 6}).json()["items"]
    assert next((w["kind"], w["agv_id"], w["start"], w["end"]) for w in windows) == (
        "closure", "c-1", 0.0, 20.0)
    assert client.get(f"{MAP}/closures").json() == {"items": [closure]}
    assert client.get(f"{MAP}/closures/c-1").json() == closure
    assert [t for t, _ in _events(client, "paper-8x8")][-2:] == ["closure.added",
                                                                 "route.retimed"]
    assert client.delete(f"{MAP}/closures/c-1").status_code == 204
    assert_problem(client.get(f"{MAP}/closures/c-1"), 404, "not-found")
    assert client.get(f"{MAP}/closures").json() == {"items": []}
    assert [w["kind"] for w in client.get(f"{MAP}/reservations", params={"node": 6})
            .json()["items"]] == ["route"]
    assert _events(client, "paper-8x8")[-1][0] == "closure.removed"


def test_a_closure_waits_for_a_released_step(client: TestClient) -> None:
    _route(client, MAP, "AGV1", 1, 8)
    closure = _close(client, MAP, nodes=[3], start=0.0, end=50.0)
    assert (closure["state"], closure["waiting_for"]) == (
        "pending", [{"node": 3, "agv_id": "AGV1"}])
    r = client.post(f"{MAP}/agvs/AGV1/progress", json={"node": 4, "time": 3.25})
    assert r.status_code == 200, r.text
    assert client.get(f"{MAP}/closures/c-1").json()["state"] == "active"
    assert "closure.active" in [t for t, _ in _events(client, "paper-8x8")]


def test_an_open_ended_lane_closure_blocks_and_reopening_frees(client: TestClient) -> None:
    _route(client, MAP, "AGV1", 1, 8)
    closure = _close(client, MAP, lanes=[[7, 6]], start=0.0, end=None)
    assert (closure["lanes"], closure["end"], closure["affected"]) == ([[7, 6]], None,
                                                                       ["AGV1"])
    blocked = client.get(f"{MAP}/routes/AGV1").json()
    assert blocked["blocked"] == {"step": 6, "by": {"lane": [7, 6], "closure_id": "c-1"}}
    # Nothing plans through a closed lane: a later route from 9 to 12 goes round 10–11.
    _close(client, MAP, lanes=[[10, 11]], start=0.0)
    other = _route(client, MAP, "AGV2", 9, 12)
    nodes = [s["node"] for s in other["steps"]]
    assert nodes[0] == 9 and nodes[-1] == 12
    assert all({a, b} != {10, 11} for a, b in itertools.pairwise(nodes))
    assert client.delete(f"{MAP}/closures/{closure['id']}").status_code == 204
    assert client.get(f"{MAP}/routes/AGV1").json()["blocked"] is None


def test_replan_routes_around_the_closure(client: TestClient) -> None:
    _hall_b(client)
    a = _route(client, B, "A", 11, 16)
    assert a["released_until"] == 3  # up to node 14
    closure = _close(client, B, nodes=[15], start=0.0, end=None, replan=True)
    assert (closure["affected"], closure["replanned"], closure["state"]) == (
        ["A"], ["A"], "active")
    after = client.get(f"{B}/routes/A").json()
    nodes = [s["node"] for s in after["steps"]]
    assert nodes[:4] == [11, 12, 13, 14] and nodes[-1] == 16 and 15 not in nodes
    assert after["blocked"] is None


def test_a_refused_replan_changes_nothing(client: TestClient) -> None:
    _hall_b(client)
    _route(client, B, "A", 11, 16)
    windows = client.get(f"{B}/reservations").json()
    route = client.get(f"{B}/routes/A").json()
    events = len(_events(client, "hall-b"))
    # 16's neighbours closed for good: A cannot reach its goal any more.
    r = client.post(f"{B}/closures", json={"nodes": [8, 15, 24], "end": None, "start": 0,
                                           "replan": True})
    body = assert_problem(r, 409, "closure-refused")
    assert body["agv_ids"] == ["A"] and "'A'" in body["detail"]
    assert client.get(f"{B}/reservations").json() == windows
    assert client.get(f"{B}/routes/A").json() == route
    assert client.get(f"{B}/closures").json() == {"items": []}
    assert len(_events(client, "hall-b")) == events
    # Without replan it is taken: A waits at the last node it can stop at, blocked.
    closure = _close(client, B, nodes=[8, 15, 24], start=0, end=None)
    assert closure["id"] == "c-1" and client.get(f"{B}/routes/A").json()["blocked"]


def test_the_errors(client: TestClient) -> None:
    assert_problem(client.post(f"{MAP}/closures", json={"nodes": [999]}), 422,
                   "unknown-node")
    body = assert_problem(client.post(f"{MAP}/closures", json={"lanes": [[1, 3]]}), 422,
                          "invalid-request")
    assert "no lane between nodes 1 and 3" in body["detail"]
    assert_problem(client.post(f"{MAP}/closures", json={"lanes": [[1]]}), 422,
                   "invalid-request")
    assert_problem(client.post(f"{MAP}/closures", json={"nodes": [1], "start": 5,
                                                        "end": 5}), 422, "invalid-request")
    assert_problem(client.post(f"{MAP}/closures", json={}), 422, "invalid-request")
    assert_problem(client.post(f"{MAP}/closures", json={"nodes": [1], "until": 3}), 422,
                   "validation-error")
    assert_problem(client.delete(f"{MAP}/closures/c-9"), 404, "not-found")
    assert_problem(client.get("/v1/maps/nope/closures"), 404, "not-found")
    assert client.get(f"{MAP}/closures").json() == {"items": []}


def test_an_idempotent_retry_closes_once(client: TestClient) -> None:
    headers = {"Idempotency-Key": "close-1"}
    first = client.post(f"{MAP}/closures", json={"nodes": [5]}, headers=headers)
    again = client.post(f"{MAP}/closures", json={"nodes": [5]}, headers=headers)
    assert first.status_code == again.status_code == 201
    assert again.json() == first.json() and again.headers["idempotent-replayed"] == "true"
    assert len(client.get(f"{MAP}/closures").json()["items"]) == 1
