"""`/v1/maps/{map_id}/reservations`: node windows with filters, direct holds."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem

MAP = "/v1/maps/paper-8x8"
RES = f"{MAP}/reservations"


def commit_example(client: TestClient) -> dict[str, Any]:
    r = client.post(f"{MAP}/routes", json={"agv_id": "AGV1", "start": 1, "goal": 8,
                                           "start_time": 0.0, "start_heading": "E"})
    assert r.status_code == 201
    body: dict[str, Any] = r.json()
    return body


def test_route_windows(client: TestClient) -> None:
    commit_example(client)
    items = client.get(RES).json()["items"]
    assert [w["node"] for w in items] == [1, 2, 3, 4, 5, 6, 7, 8]
    assert all(w["kind"] == "route" and w["agv_id"] == "AGV1" for w in items)
    assert items[0] == {"id": items[0]["id"], "kind": "route", "node": 1, "agv_id": "AGV1",
                        "atime": 0.0, "dtime": 0.0, "tNode": True, "start": 0.0, "end": 0.5}
    assert items[3] | {"id": None} == {"id": None, "kind": "route", "node": 4,
                                       "agv_id": "AGV1", "atime": 3.25, "dtime": 3.25,
                                       "tNode": False, "start": 2.75, "end": 3.75}
    assert items[-1]["end"] is None and items[-1]["dtime"] is None
    assert items[-1]["start"] == 7.0
    one = client.get(f"{RES}/{items[3]['id']}")
    assert one.status_code == 200 and one.json() == items[3]


def test_filters(client: TestClient) -> None:
    commit_example(client)
    client.put(f"{MAP}/agvs/X", json={"node": 30})
    by_node = client.get(RES, params={"node": "4"}).json()["items"]
    assert [(w["node"], w["agv_id"]) for w in by_node] == [(4, "AGV1")]
    assert client.get(RES, params={"agv_id": "X"}).json()["items"][0] | {"id": None} == {
        "id": None, "kind": "idle", "node": 30, "agv_id": "X", "atime": None, "dtime": None,
        "tNode": None, "start": None, "end": None}
    span = client.get(RES, params={"start": 3.0, "end": 4.0}).json()["items"]
    assert sorted(w["node"] for w in span) == [4, 5, 30]  # node 5 only touches 4.0
    both = client.get(RES, params={"agv_id": "AGV1", "node": 8, "start": 100}).json()
    assert [w["node"] for w in both["items"]] == [8]
    none = client.get(RES, params={"agv_id": "AGV1", "node": 30}).json()
    assert none == {"items": []}
    assert_problem(client.get(RES, params={"node": "99"}), 422, "unknown-node")
    assert_problem(client.get(RES, params={"start": "soon"}), 422, "validation-error")
    assert_problem(client.get(RES, params={"start": "inf"}), 422, "validation-error")


def test_query_node_ids_on_a_graph(client: TestClient) -> None:
    client.post("/v1/maps", json={"id": "g", "nodes": [{"id": 1, "x": 0, "y": 0},
                                                       {"id": "B", "x": 1, "y": 0}],
                                  "arcs": [{"from": 1, "to": "B"}]})
    client.post("/v1/maps/g/reservations", json={"agv_id": "f", "node": 1, "start": 0,
                                                 "end": 1})
    client.post("/v1/maps/g/reservations", json={"agv_id": "f", "node": "B", "start": 0,
                                                 "end": 1})
    assert [w["node"] for w in client.get("/v1/maps/g/reservations?node=1").json()
            ["items"]] == [1]
    assert [w["node"] for w in client.get("/v1/maps/g/reservations?node=B").json()
            ["items"]] == ["B"]


def test_holds(client: TestClient) -> None:
    r = client.post(RES, json={"agv_id": "forklift-3", "node": 20, "start": 10.0,
                               "end": 25.0})
    assert r.status_code == 201, r.text
    hold = r.json()
    assert r.headers["location"] == f"{RES}/{hold['id']}"
    assert hold | {"id": None} == {"id": None, "kind": "hold", "node": 20,
                                   "agv_id": "forklift-3", "atime": None, "dtime": None,
                                   "tNode": None, "start": 10.0, "end": 25.0,
                                   "state": "active", "waiting_for": []}
    assert client.get(f"{RES}/{hold['id']}").json() == hold
    # Exactly [start, end]: one that only touches is fine, one that overlaps is not.
    assert client.post(RES, json={"agv_id": "crew", "node": 20, "start": 25.0,
                                  "end": 30.0}).status_code == 201
    clash = assert_problem(client.post(RES, json={"agv_id": "crew", "node": 20,
                                                  "start": 24.0, "end": 26.0}), 409,
                           "conflict")
    assert "forklift-3" in clash["detail"]
    # The planner works around it: a route through 20 at that time waits or detours.
    forever = client.post(RES, json={"agv_id": "blocker", "node": 64, "end": None,
                                     "start": 0.0}).json()
    assert forever["end"] is None
    assert_problem(client.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1,
                                                      "goal": 64, "start_time": 0.0}),
                   409, "no-route")
    assert client.delete(f"{RES}/{forever['id']}").status_code == 204
    assert_problem(client.get(f"{RES}/{forever['id']}"), 404, "not-found")
    assert_problem(client.delete(f"{RES}/{forever['id']}"), 404, "not-found")
    assert client.post(f"{MAP}/routes", json={"agv_id": "A", "start": 1, "goal": 64,
                                              "start_time": 0.0}).status_code == 201


def test_hold_defaults_and_errors(client: TestClient) -> None:
    import time

    before = time.time()
    r = client.post(RES, json={"agv_id": "crew", "node": "5"})
    assert r.status_code == 201
    body = r.json()
    assert body["node"] == 5 and body["end"] is None and before <= body["start"] <= time.time()
    assert_problem(client.post(RES, json={"agv_id": "crew", "node": 6, "start": 5.0,
                                          "end": 5.0}), 422, "invalid-request")
    assert_problem(client.post(RES, json={"agv_id": "crew", "node": 99, "start": 0.0}),
                   422, "unknown-node")
    assert_problem(client.post(RES, json={"agv_id": "crew", "start": 0.0}), 422,
                   "validation-error")
    assert_problem(client.post("/v1/maps/nope/reservations",
                               json={"agv_id": "crew", "node": 1}), 404, "not-found")


def test_route_and_idle_windows_go_with_their_owner(client: TestClient) -> None:
    commit_example(client)
    client.put(f"{MAP}/agvs/X", json={"node": 30})
    route_window = client.get(RES, params={"agv_id": "AGV1"}).json()["items"][0]
    idle_window = client.get(RES, params={"agv_id": "X"}).json()["items"][0]
    for window in (route_window, idle_window):
        body = assert_problem(client.delete(f"{RES}/{window['id']}"), 409, "conflict")
        assert window["kind"] in body["detail"]
    assert len(client.get(RES).json()["items"]) == 9
    assert_problem(client.get(f"{RES}/r-999999"), 404, "not-found")
