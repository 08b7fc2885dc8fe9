"""`/v1/maps/{map_id}/agvs`: idle AGVs, progress along a route, removal."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.support.api import assert_problem

MAP = "/v1/maps/paper-8x8"


def test_put_idle(client: TestClient) -> None:
    r = client.put(f"{MAP}/agvs/AGV7", json={"node": 12, "heading": "E", "since": 0.0})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body | {"reservation_id": None} == {
        "agv_id": "AGV7", "map_id": "paper-8x8", "state": "idle", "node": 12,
        "heading": "E", "since": 0.0, "reservation_id": None, "movable": False,
        "vda5050": None, "connection": None, "last_error": None}
    window = client.get(f"{MAP}/reservations/{body['reservation_id']}").json()
    assert window["kind"] == "idle" and window["start"] == 0.0 and window["end"] is None
    assert client.get(f"{MAP}/agvs/AGV7").json() == body
    assert client.get(f"{MAP}/agvs").json() == {"items": [body]}
    # Moving it: the old node is released.
    moved = client.put(f"{MAP}/agvs/AGV7", json={"node": "13"}).json()
    assert moved["node"] == 13 and moved["since"] is None and moved["heading"] is None
    assert [w["node"] for w in client.get(f"{MAP}/reservations").json()["items"]] == [13]


def test_idle_conflicts(client: TestClient) -> None:
    client.put(f"{MAP}/agvs/A", json={"node": 12})
    body = assert_problem(client.put(f"{MAP}/agvs/B", json={"node": 12}), 409, "conflict")
    assert "'A'" in body["detail"]
    client.post(f"{MAP}/routes", json={"agv_id": "R", "start": 1, "goal": 8,
                                       "start_time": 0.0, "start_heading": "E"})
    # Node 3 is passed by R at 2.25 s: standing there all along collides; from 10 s not.
    assert_problem(client.put(f"{MAP}/agvs/C", json={"node": 3}), 409, "conflict")
    assert client.put(f"{MAP}/agvs/C", json={"node": 3, "since": 10.0}).status_code == 200
    assert_problem(client.put(f"{MAP}/agvs/D", json={"node": 99}), 422, "unknown-node")
    assert_problem(client.put(f"{MAP}/agvs/D", json={"node": 5, "heading": "up"}), 422,
                   "validation-error")
    assert_problem(client.put(f"{MAP}/agvs/D", json={}), 422, "validation-error")
    assert_problem(client.put(f"{MAP}/agvs/bad%20id", json={"node": 5}), 422,
                   "validation-error")


def test_idle_cancels_the_route(client: TestClient) -> None:
    client.post(f"{MAP}/routes", json={"agv_id": "R", "start": 1, "goal": 8,
                                       "start_time": 0.0, "start_heading": "E"})
    r = client.put(f"{MAP}/agvs/R", json={"node": 4, "since": 3.25, "heading": "E"})
    assert r.status_code == 200, r.text
    assert_problem(client.get(f"{MAP}/routes/R"), 404, "not-found")
    items = client.get(f"{MAP}/reservations", params={"agv_id": "R"}).json()["items"]
    assert [(w["kind"], w["node"], w["start"]) for w in items] == [("idle", 4, 3.25)]


def test_routed_agv(client: TestClient) -> None:
    client.post(f"{MAP}/routes", json={"agv_id": "R", "start": 1, "goal": 8,
                                       "start_time": 0.0, "start_heading": "E"})
    body = client.get(f"{MAP}/agvs/R").json()
    assert body | {"reservation_id": None} == {
        "agv_id": "R", "map_id": "paper-8x8", "state": "routed", "node": 8,
        "heading": "E", "since": 7.5, "reservation_id": None, "movable": False,
        "vda5050": None, "connection": None, "last_error": None}
    parking = client.get(f"{MAP}/reservations/{body['reservation_id']}").json()
    assert parking["node"] == 8 and parking["end"] is None


def test_remove_agv(client: TestClient) -> None:
    client.post(f"{MAP}/routes", json={"agv_id": "R", "start": 1, "goal": 8,
                                       "start_time": 0.0})
    client.put(f"{MAP}/agvs/I", json={"node": 30})
    for agv in ("R", "I"):
        r = client.delete(f"{MAP}/agvs/{agv}")
        assert r.status_code == 204 and r.content == b""
        assert_problem(client.get(f"{MAP}/agvs/{agv}"), 404, "not-found")
        assert_problem(client.delete(f"{MAP}/agvs/{agv}"), 404, "not-found")
    assert client.get(f"{MAP}/reservations").json() == {"items": []}
    assert client.get(f"{MAP}/agvs").json() == {"items": []}


def test_progress_by_node(client: TestClient) -> None:
    client.post(f"{MAP}/routes", json={"agv_id": "R", "start": 1, "goal": 8,
                                       "start_time": 0.0, "start_heading": "E"})
    r = client.post(f"{MAP}/agvs/R/progress", json={"node": 5})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["agv_id"] == "R" and body["node"] == 5 and body["time"] is None
    assert body["released"] >= 4  # nodes 1-4 (and the lanes between them)
    nodes = [w["node"] for w in client.get(f"{MAP}/reservations",
                                           params={"agv_id": "R"}).json()["items"]]
    assert nodes == [5, 6, 7, 8]
    # Node 2 is behind it now: not on the rest of its route.
    body = assert_problem(client.post(f"{MAP}/agvs/R/progress", json={"node": 2}), 422,
                          "invalid-request")
    assert "not on the rest" in body["detail"]
    assert_problem(client.post(f"{MAP}/agvs/R/progress", json={"node": 40}), 422,
                   "invalid-request")
    assert_problem(client.post(f"{MAP}/agvs/R/progress", json={"node": 99}), 422,
                   "unknown-node")


def test_progress_by_time(client: TestClient) -> None:
    client.post(f"{MAP}/routes", json={"agv_id": "R", "start": 1, "goal": 8,
                                       "start_time": 0.0, "start_heading": "E"})
    r = client.post(f"{MAP}/agvs/R/progress", json={"time": 3.0})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["time"] == 3.0 and body["node"] is None and body["released"] >= 3
    windows = client.get(f"{MAP}/reservations", params={"agv_id": "R"}).json()["items"]
    assert min(w["node"] for w in windows) == 4 and all(
        w["end"] is None or w["end"] > 3.0 for w in windows)


def test_progress_errors(client: TestClient) -> None:
    body = assert_problem(client.post(f"{MAP}/agvs/nobody/progress", json={"node": 5}), 404,
                          "not-found")
    assert "no route" in body["detail"]
    client.put(f"{MAP}/agvs/I", json={"node": 30})
    assert_problem(client.post(f"{MAP}/agvs/I/progress", json={"time": 1.0}), 404,
                   "not-found")
    for bad, says in (({}, "give 'node'"), ({"time": 1.0, "step": 2}, "'step' goes with")):
        body = assert_problem(client.post(f"{MAP}/agvs/I/progress", json=bad), 422,
                              "validation-error")
        assert says in body["detail"]
