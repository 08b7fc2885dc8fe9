"""Execution through the API (api-contract.md "Execution"): reports on a confirmed map,
the release, a breakdown and its repair, a pending hold, the map's clock, re-planning and
cancelling a route in progress, and their errors.

The scene is the README tour's step 5 (an 8×8 confirmed grid): A 11 → 16 from t = 0, B
9 → 14 behind it, waiting at 9 for A to leave 11.
"""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem

B = "/v1/maps/hall-b"


def _scene(client: TestClient) -> None:
    r = client.post("/v1/maps", json={"id": "hall-b", "grid": {"rows": 8, "cols": 8},
                                      "execution": "confirmed"})
    assert r.status_code == 201, r.text
    for agv, start, goal in (("A", 11, 16), ("B", 9, 14)):
        r = client.post(f"{B}/routes", json={"agv_id": agv, "start": start, "goal": goal,
                                             "start_time": 0, "start_heading": "E"})
        assert r.status_code == 201, r.text


def _times(route: dict[str, Any]) -> list[tuple[Any, float, float | None]]:
    return [(s["node"], s["atime"], s["dtime"]) for s in route["steps"]]


def _report(client: TestClient, agv: str, node: int, time: float) -> dict[str, Any]:
    r = client.post(f"{B}/agvs/{agv}/progress", json={"node": node, "time": time})
    assert r.status_code == 200, r.text
    body: dict[str, Any] = r.json()
    return body


def test_the_release_and_its_errors(client: TestClient) -> None:
    _scene(client)
    a, b = (client.get(f"{B}/routes/{x}").json() for x in "AB")
    assert (a["released_until"], a["waiting_for"], a["blocked"]) == (3, [], None)
    assert (b["released_until"], b["waiting_for"]) == (1, [{"node": 11, "agv_id": "A"}])
    # A report on a confirmed map needs its time; B may not be beyond its release.
    body = assert_problem(client.post(f"{B}/agvs/A/progress", json={"node": 12}), 422,
                          "invalid-request")
    assert "'time'" in body["detail"]
    body = assert_problem(client.post(f"{B}/agvs/B/progress",
                                      json={"node": 11, "time": 2.0}), 409, "conflict")
    assert "released only up to step 1" in body["detail"]
    # A at 12 has left 11 (its body is 1 m long): B is released up to 11, waiting for A
    # at 12; A is released one step further.
    done = _report(client, "A", 12, 1.25)
    assert (done["late"], done["released"], done["retimed"]) == (0.0, 1, [])
    assert done["route"]["released_until"] == 4
    b = client.get(f"{B}/routes/B").json()
    assert (b["released_until"], b["waiting_for"]) == (2, [{"node": 12, "agv_id": "A"}])
    # A repeat changes nothing; a report behind the last one is refused.
    again = _report(client, "A", 12, 1.5)
    assert (again["released"], again["retimed"]) == (0, [])
    assert_problem(client.post(f"{B}/agvs/A/progress",
                               json={"node": 11, "time": 2.0, "step": 0}), 422,
                   "invalid-request")
    assert client.get(f"{B}/clock").json() == {"map_id": "hall-b", "time": 1.25}


def test_a_breakdown_blocks_the_route_behind_until_its_repair(client: TestClient) -> None:
    _scene(client)
    _report(client, "A", 12, 1.25)
    r = client.post(f"{B}/agvs/A/delay", json={"until": None})
    assert r.status_code == 200, r.text
    assert r.json()["retimed"] == ["A", "B"]
    assert r.json()["route"]["blocked"] == {"step": 2, "by": {"node": 12, "agv_id": "A"}}
    b = client.get(f"{B}/routes/B").json()
    assert b["blocked"] == {"step": 3, "by": {"node": 12, "agv_id": "A"}}
    assert b["released_until"] == 2  # what was released stays released
    # Repaired: A leaves 12 at 20; B is re-timed exactly as if A had been delayed to 20
    # at once (README tour step 5): it waits at 11 until 21.25 and arrives at 24.75.
    r = client.post(f"{B}/agvs/A/delay", json={"until": 20})
    assert r.status_code == 200 and r.json()["retimed"] == ["A", "B"]
    b = client.get(f"{B}/routes/B").json()
    assert b["blocked"] is None and b["arrival_time"] == 24.75
    assert (11, 3.25, 21.25) in _times(b)


def test_a_hold_waits_for_the_windows_before_it(client: TestClient) -> None:
    _scene(client)
    r = client.post(f"{B}/reservations", json={"agv_id": "crew", "node": 12, "start": 30,
                                               "end": 40})
    assert r.status_code == 201, r.text
    hold = r.json()
    assert (hold["state"], hold["waiting_for"]) == (
        "pending", [{"node": 12, "agv_id": "A"}, {"node": 12, "agv_id": "B"}])
    # Route and idle windows carry no hold fields.
    assert all("state" not in w for w in client.get(f"{B}/reservations?agv_id=A")
               .json()["items"])
    # A breaks down at 12 and is repaired: the hold is not pushed to "never" meanwhile.
    _report(client, "A", 12, 1.25)
    client.post(f"{B}/agvs/A/delay", json={"until": None})
    assert client.get(f"{B}/reservations/{hold['id']}").json()["start"] == 30.0
    client.post(f"{B}/agvs/A/delay", json={"until": 20})
    for node, t in ((13, 21.0), (14, 22.0)):
        _report(client, "A", node, t)
    now = client.get(f"{B}/reservations/{hold['id']}").json()
    assert (now["state"], now["waiting_for"]) == ("pending", [{"node": 12, "agv_id": "B"}])
    for node, t in ((10, 20.0), (11, 21.0), (12, 23.0), (13, 24.0)):
        _report(client, "B", node, t)
    now = client.get(f"{B}/reservations/{hold['id']}").json()
    assert (now["state"], now["waiting_for"], now["start"], now["end"]) == (
        "active", [], 30.0, 40.0)


def test_a_pending_hold_moves_with_the_late_route_before_it(client: TestClient) -> None:
    _scene(client)
    a = client.get(f"{B}/routes/A").json()
    window = next(w for w in client.get(f"{B}/reservations?node=15").json()["items"]
                  if w["agv_id"] == "A")
    r = client.post(f"{B}/reservations", json={"agv_id": "crew", "node": 15,
                                               "start": window["end"], "end": 10.0})
    assert r.status_code == 201, r.text
    length = 10.0 - window["end"]
    # A is 5 s late at 12: its window at 15 ends 5 s later, and the hold keeps its length.
    done = _report(client, "A", 12, a["steps"][1]["atime"] + 5.0)
    assert done["late"] == 5.0
    moved = client.get(f"{B}/reservations/{r.json()['id']}").json()
    assert moved["start"] == window["end"] + 5.0
    assert moved["end"] - moved["start"] == length
    assert moved["state"] == "pending"


def test_the_clock(client: TestClient) -> None:
    _scene(client)
    assert client.get(f"{B}/clock").json() == {"map_id": "hall-b", "time": None}
    assert client.post(f"{B}/clock", json={"time": 5.0}).json()["time"] == 5.0
    assert client.post(f"{B}/clock", json={"time": 3.0}).json()["time"] == 5.0  # no going back
    assert client.get(f"{B}/clock").json()["time"] == 5.0
    assert_problem(client.post(f"{B}/clock", json={}), 422, "validation-error")
    assert_problem(client.post(f"{B}/clock", json={"time": "soon"}), 422, "validation-error")
    assert_problem(client.get("/v1/maps/nowhere/clock"), 404, "not-found")


def test_replanning_a_route_in_progress(client: TestClient) -> None:
    _scene(client)
    _report(client, "A", 12, 1.25)
    a = client.get(f"{B}/routes/A").json()
    k = a["released_until"]
    at = a["steps"][k]
    # Without replan, a confirmed route with reports gets its next route after its goal.
    assert_problem(client.post(f"{B}/routes", json={
        "agv_id": "A", "start": at["node"], "goal": 40, "start_time": at["atime"]}), 409,
        "agv-bound")
    r = client.post(f"{B}/routes", json={"agv_id": "A", "start": at["node"], "goal": 40,
                                          "start_time": at["atime"], "replan": True})
    assert r.status_code == 201, r.text
    new = r.json()
    # The released steps stay (their times too, but for the arrival at the stitching node,
    # where it now stops to turn); the rest goes to the new goal.
    assert [s["node"] for s in new["steps"][:k + 1]] == [s["node"] for s in a["steps"][:k + 1]]
    assert _times(new)[:k] == _times(a)[:k]
    assert new["steps"][k]["tNode"] and new["steps"][k]["atime"] > at["atime"]
    assert new["steps"][-1]["node"] == 40 and new["reported"] == 1
    # A re-plan from anywhere but the released_until step is refused, saying where.
    body = assert_problem(client.post(f"{B}/routes", json={
        "agv_id": "B", "start": 9, "goal": 16, "start_time": 0, "replan": True}), 409,
        "agv-bound")
    assert "a re-plan starts there" in body["detail"]


def test_cancelling_on_a_confirmed_map_cuts_at_the_stop_point(client: TestClient) -> None:
    _scene(client)
    _report(client, "A", 12, 1.25)
    k = client.get(f"{B}/routes/A").json()["released_until"]
    r = client.delete(f"{B}/routes/A")
    assert r.status_code in (200, 204), r.text
    cut = client.get(f"{B}/routes/A").json()
    assert cut["cancelled"] is True and len(cut["steps"]) == k + 1
    stop = cut["steps"][-1]
    # It goes on reporting up to there and is then idle at that node.
    _report(client, "A", 13, 2.25)
    _report(client, "A", stop["node"], stop["atime"])
    assert client.get(f"{B}/agvs/A").json()["state"] == "idle"
    assert client.get(f"{B}/agvs/A").json()["node"] == stop["node"]
