"""The README's five-minute tour, step by step, with the numbers it shows."""

from __future__ import annotations

from fastapi.testclient import TestClient

HALL_A = {
    "id": "hall-a",
    "grid": {"rows": 8, "cols": 8, "spacing": 1.0, "blocked_nodes": [20],
             "blocked_arcs": [[3, 4]], "one_way_arcs": [[9, 10]]},
    "vehicle": {"speed": 1.0, "acceleration": 2.0, "deceleration": 2.0,
                "rotation_time": 1.0, "clearance": 0.5},
}
M = "/v1/maps/hall-a"


def test_the_tour(client: TestClient) -> None:
    r = client.post("/v1/maps", json=HALL_A)
    assert r.status_code == 201 and r.headers["location"] == M
    assert (r.json()["node_count"], r.json()["arc_count"]) == (63, 213)

    agv1 = client.post(f"{M}/routes", json={"agv_id": "AGV1", "start": 9, "goal": 16,
                                            "start_time": 0, "start_heading": "E"}).json()
    assert agv1["arrival_time"] == 7.5
    assert agv1["steps"][5]["node"] == 14 and agv1["steps"][5]["atime"] == 5.25

    agv2 = client.post(f"{M}/routes", json={"agv_id": "AGV2", "start": 6, "goal": 62,
                                            "start_time": 4, "start_heading": "S"})
    assert agv2.status_code == 201
    steps = agv2.json()["steps"]
    assert agv2.json()["arrival_time"] == 12.5
    assert (steps[0]["node"], steps[0]["atime"], steps[0]["dtime"]) == (6, 4.0, 5.0)
    assert (steps[1]["node"], steps[1]["atime"]) == (14, 6.25)

    at14 = client.get(f"{M}/reservations?node=14").json()["items"]
    assert [(w["agv_id"], w["start"], w["end"]) for w in at14] == [
        ("AGV1", 4.75, 5.75), ("AGV2", 5.75, 6.75)]

    agv3 = client.post(f"{M}/routes", json={"agv_id": "AGV3", "start": 1, "goal": 16,
                                            "start_time": 0})
    assert agv3.status_code == 409 and agv3.json()["type"] == "/problems/no-route"
    assert "held with no end by 'AGV1'" in agv3.json()["detail"]

    progress = client.post(f"{M}/agvs/AGV1/progress", json={"node": 13}).json()
    assert {k: progress[k] for k in ("agv_id", "node", "released")} == {
        "agv_id": "AGV1", "node": 13, "released": 8}
    assert client.delete(f"{M}/routes/AGV1").status_code == 204
    assert client.get(f"{M}/reservations?agv_id=AGV1").json() == {"items": []}


def test_the_tour_execution_step(client: TestClient) -> None:
    """README step 5: a delay on a confirmed map and what it does to the AGV behind."""
    b = "/v1/maps/hall-b"
    r = client.post("/v1/maps", json={"id": "hall-b", "grid": {"rows": 8, "cols": 8},
                                      "execution": "confirmed"})
    assert r.status_code == 201 and r.json()["execution"] == "confirmed"
    a = client.post(f"{b}/routes", json={"agv_id": "A", "start": 11, "goal": 16,
                                         "start_time": 0, "start_heading": "E"}).json()
    assert (a["arrival_time"], a["released_until"], a["waiting_for"]) == (5.5, 3, [])
    bb = client.post(f"{b}/routes", json={"agv_id": "B", "start": 9, "goal": 14,
                                          "start_time": 0, "start_heading": "E"}).json()
    assert (bb["arrival_time"], bb["released_until"]) == (6.25, 1)
    assert bb["waiting_for"] == [{"node": 11, "agv_id": "A"}]
    r = client.post(f"{b}/agvs/A/progress", json={"node": 12, "time": 1.25})
    assert r.status_code == 200, r.text
    d = client.post(f"{b}/agvs/A/delay", json={"until": 20}).json()
    assert (d["node"], d["late"], d["retimed"]) == (12, 18.75, ["A", "B"])
    route_b = client.get(f"{b}/routes/B").json()
    assert route_b["arrival_time"] == 24.75
    wait = route_b["steps"][2]
    assert (wait["node"], wait["atime"], wait["dtime"], wait["tNode"]) == (11, 3.25, 21.25,
                                                                        True)
    assert route_b["released_until"] == 2
    assert route_b["waiting_for"] == [{"node": 12, "agv_id": "A"}]
