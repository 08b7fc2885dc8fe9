"""`/v1/maps/{map_id}/routes`: the paper example, dry runs, re-planning from the goal,
graphs with degrees, and every error the contract names."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem
from tests.support.apps import make_app

ROUTES = "/v1/maps/paper-8x8/routes"
EXAMPLE = {"agv_id": "AGV2", "start": 1, "goal": 8, "start_time": 0.0, "start_heading": "E",
           "algorithm": "sipp", "heuristic": "exact", "dry_run": False}


def plan(client: TestClient, **body: Any) -> Any:
    return client.post(ROUTES, json={"start_time": 0.0, **body})


def test_the_contract_example(client: TestClient) -> None:
    r = client.post(ROUTES, json=EXAMPLE)
    assert r.status_code == 201, r.text
    assert r.headers["location"] == "/v1/maps/paper-8x8/routes/AGV2"
    body = r.json()
    assert body["agv_id"] == "AGV2" and body["map_id"] == "paper-8x8"
    assert (body["start"], body["goal"]) == (1, 8)
    assert body["start_time"] == 0.0 and body["arrival_time"] == 7.5
    steps = body["steps"]
    assert [s["node"] for s in steps] == [1, 2, 3, 4, 5, 6, 7, 8]
    assert steps[0] == {"node": 1, "atime": 0.0, "dtime": 0.0, "tNode": True,
                        "heading_in": None, "heading_out": "E"}
    assert steps[1] == {"node": 2, "atime": 1.25, "dtime": 1.25, "tNode": False,
                        "heading_in": "E", "heading_out": "E"}
    assert steps[-1] == {"node": 8, "atime": 7.5, "dtime": None, "tNode": True,
                         "heading_in": "E", "heading_out": None}
    stats = body["stats"]
    assert stats["algorithm"] == "sipp" and stats["heuristic"] == "exact"
    assert stats["expanded"] >= 1 and stats["generated"] >= 1 and stats["planning_ms"] >= 0
    # The answer also lists the make-way routes committed with it (none here); the route
    # resource is the rest.
    assert body.pop("made_way") == []
    assert client.get(f"{ROUTES}/AGV2").json() == body
    assert client.get(ROUTES).json() == {"items": [body]}


def test_reference_numbers_through_the_api(client: TestClient) -> None:
    west = plan(client, agv_id="W", start=1, goal=8, start_heading="W", dry_run=True)
    assert west.status_code == 200 and west.json()["arrival_time"] == 9.5
    free = plan(client, agv_id="F", start=1, goal=64, dry_run=True).json()
    assert free["arrival_time"] == 16.0
    turns = [s for s in free["steps"][1:-1] if s["tNode"]]
    assert len(turns) == 1
    # §6: X idle at node 5 all along; B 1 → 8 heading E detours and arrives at 13.5 s.
    assert client.put("/v1/maps/paper-8x8/agvs/X", json={"node": 5}).status_code == 200
    detour = plan(client, agv_id="B", start=1, goal=8, start_heading="E").json()
    assert detour["arrival_time"] == 13.5
    assert [s["node"] for s in detour["steps"]] == [1, 9, 10, 11, 12, 13, 14, 15, 16, 8]


def test_dry_run_commits_nothing(client: TestClient) -> None:
    r = plan(client, agv_id="AGV2", start=1, goal=8, start_heading="E", dry_run=True)
    assert r.status_code == 200 and "location" not in r.headers
    assert r.json()["arrival_time"] == 7.5
    assert client.get(ROUTES).json() == {"items": []}
    assert client.get("/v1/maps/paper-8x8/reservations").json() == {"items": []}
    assert_problem(client.get(f"{ROUTES}/AGV2"), 404, "not-found")


def test_one_waits_for_the_other(client: TestClient) -> None:
    # AGV1 runs along row 1 (9 → 16) and passes node 12 at 3.25 s; AGV2, going south down
    # column 4 from t = 2, would cross node 12 at that very time: it waits 1 s at its start.
    first = plan(client, agv_id="AGV1", start=9, goal=16, start_heading="E").json()
    alone = plan(client, agv_id="AGV2", start=4, goal=60, start_time=2.0,
                 start_heading="S", dry_run=True)
    assert first["arrival_time"] == 7.5
    second = plan(client, agv_id="AGV2", start=4, goal=60, start_time=2.0,
                  start_heading="S").json()
    assert second["arrival_time"] == 10.5  # 9.5 alone, plus the wait
    assert second["steps"][0] == {"node": 4, "atime": 2.0, "dtime": 3.0, "tNode": True,
                                  "heading_in": None, "heading_out": "S"}
    assert second["steps"][1]["node"] == 12 and second["steps"][1]["atime"] == 4.25
    dry = alone.json()
    assert dry["steps"] == second["steps"]  # the dry run planned against AGV1 too


def test_no_route_commits_nothing(client: TestClient) -> None:
    plan(client, agv_id="A", start=1, goal=8, start_heading="E")
    before = client.get("/v1/maps/paper-8x8/reservations").json()
    body = assert_problem(plan(client, agv_id="B", start=2, goal=8), 409, "no-route")
    assert "'A'" in body["detail"]
    assert client.get("/v1/maps/paper-8x8/reservations").json() == before
    assert_problem(client.get(f"{ROUTES}/B"), 404, "not-found")
    # The start is held by A at that time (A passes node 2 at 1.25 s).
    assert_problem(plan(client, agv_id="C", start=2, goal=30, start_time=1.25), 409,
                   "no-route")


def test_start_equals_goal_parks_the_agv(client: TestClient) -> None:
    r = plan(client, agv_id="P", start=30, goal=30)
    assert r.status_code == 201, r.text
    steps = r.json()["steps"]
    assert len(steps) == 1 and steps[0]["node"] == 30 and steps[0]["dtime"] is None


def test_replanning_from_the_goal(client: TestClient) -> None:
    plan(client, agv_id="A", start=1, goal=8, start_heading="E")
    early = assert_problem(plan(client, agv_id="A", start=8, goal=64, start_time=7.0), 409,
                           "agv-bound")
    assert "node 8" in early["detail"] and "7.5 s" in early["detail"]
    elsewhere = assert_problem(plan(client, agv_id="A", start=1, goal=64, start_time=9.0),
                               409, "agv-bound")
    assert "node 8" in elsewhere["detail"]
    # Heading defaults to the arrival heading (E): going south needs a 90° turn (1 s).
    again = plan(client, agv_id="A", start=8, goal=16, start_time=10.0)
    assert again.status_code == 201, again.text
    body = again.json()
    assert body["start_heading"] == "E"  # the route says which heading it started with
    assert body["steps"][0]["heading_out"] == "S"
    assert body["arrival_time"] == 10.0 + 1.0 + 1.5
    free = plan(client, agv_id="A", start=16, goal=24, start_time=20.0, start_heading=None)
    assert free.json()["arrival_time"] == 21.5  # no rotation charged
    assert free.json()["start_heading"] is None
    assert client.get(f"{ROUTES}/A").json()["start_heading"] is None
    routes = client.get(ROUTES).json()["items"]
    assert [r["agv_id"] for r in routes] == ["A"] and routes[0]["goal"] == 24


def test_an_idle_agv_starts_where_it_stands(client: TestClient) -> None:
    client.put("/v1/maps/paper-8x8/agvs/I", json={"node": 12, "heading": "E"})
    body = assert_problem(plan(client, agv_id="I", start=1, goal=8), 409, "agv-bound")
    assert "idle at node 12" in body["detail"]
    r = plan(client, agv_id="I", start=12, goal=16)
    assert r.status_code == 201 and r.json()["arrival_time"] == 4.5  # heading E kept
    assert client.get("/v1/maps/paper-8x8/agvs/I").json()["state"] == "routed"


def test_node_ids_as_strings_on_a_grid(client: TestClient) -> None:
    r = plan(client, agv_id="S", start="1", goal="8", start_heading="E")
    assert r.status_code == 201 and r.json()["start"] == 1 and r.json()["goal"] == 8


def test_graph_headings_in_degrees(client: TestClient) -> None:
    client.post("/v1/maps", json={
        "id": "g", "nodes": [{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 1, "y": 1},
                             {"id": "C", "x": 1, "y": 3}],
        "arcs": [{"from": "A", "to": "B"}, {"from": "B", "to": "C"}]})
    euclid = client.post("/v1/maps/g/routes", json={"agv_id": "H", "start": "C",
                                                    "goal": "A", "start_time": 100.0,
                                                    "heuristic": "manhattan",
                                                    "dry_run": True}).json()
    assert "fallback" in euclid["stats"]["heuristic_used"]
    r = client.post("/v1/maps/g/routes", json={"agv_id": "G", "start": "A", "goal": "C",
                                               "start_time": 0.0, "start_heading": 45.0})
    assert r.status_code == 201, r.text
    steps = r.json()["steps"]
    assert r.json()["start_heading"] == 45.0
    assert steps[0]["heading_out"] == 45.0 and steps[1]["heading_in"] == 45.0
    assert steps[1]["heading_out"] == 90.0 and steps[1]["tNode"] is True  # a 45° turn
    assert r.json()["stats"]["heuristic_used"] == "exact"


def test_the_paper_algorithm(client: TestClient) -> None:
    r = plan(client, agv_id="P", start=1, goal=8, start_heading="E", algorithm="paper",
             heuristic="paper")
    assert r.status_code == 201, r.text
    assert r.json()["stats"]["algorithm"] == "paper" and r.json()["arrival_time"] == 7.5


def test_bad_requests(client: TestClient) -> None:
    unknown = assert_problem(plan(client, agv_id="U", start=1, goal=99), 422, "unknown-node")
    assert "99" in unknown["detail"]
    assert_problem(plan(client, agv_id="U", start=1, goal="nine"), 422, "unknown-node")
    heading = assert_problem(plan(client, agv_id="U", start=1, goal=8, start_heading="NE"),
                             422, "validation-error")
    assert heading["errors"][0]["loc"][:2] == ["body", "start_heading"]
    algorithm = assert_problem(plan(client, agv_id="U", start=1, goal=8, algorithm="dijkstra"),
                               422, "validation-error")
    assert algorithm["errors"][0]["loc"] == ["body", "algorithm"]
    missing = assert_problem(client.post(ROUTES, json={"agv_id": "U", "start": 1}), 422,
                             "validation-error")
    assert missing["errors"] == [{"loc": ["body", "goal"], "msg": "Field required",
                                  "type": "missing"}]
    assert_problem(plan(client, agv_id="bad id", start=1, goal=8), 422, "validation-error")
    assert_problem(plan(client, agv_id="U", start=True, goal=8), 422, "validation-error")
    assert_problem(plan(client, agv_id="U", start=1.5, goal=8), 422, "validation-error")
    assert_problem(client.post("/v1/maps/nope/routes", json=EXAMPLE), 404, "not-found")
    assert client.get(ROUTES).json() == {"items": []}


def test_start_time_defaults_to_the_server_clock(client: TestClient) -> None:
    import time

    before = time.time()
    body = client.post(ROUTES, json={"agv_id": "T", "start": 1, "goal": 2}).json()
    assert before <= body["start_time"] <= time.time()


def test_planning_budget() -> None:
    with TestClient(make_app(planning_max_expansions=1)) as c:
        r = c.post(ROUTES, json={**EXAMPLE, "start": 1, "goal": 64})
        body = assert_problem(r, 503, "planning-budget-exceeded")
        assert body["expanded"] >= 1 and body["elapsed_ms"] >= 0
        assert "expanding" in body["detail"] and "nothing was committed" in body["detail"]
        assert c.get(ROUTES).json() == {"items": []}
        assert c.get("/v1/maps/paper-8x8/reservations").json() == {"items": []}


def test_agv_limit() -> None:
    with TestClient(make_app(max_agvs=2)) as c:
        assert c.post(ROUTES, json={**EXAMPLE, "agv_id": "A", "goal": 2}).status_code == 201
        assert c.put("/v1/maps/paper-8x8/agvs/B", json={"node": 64}).status_code == 200
        body = assert_problem(c.post(ROUTES, json={**EXAMPLE, "agv_id": "C", "start": 30,
                                                   "goal": 31}), 409, "limit-reached")
        assert "2 AGVs" in body["detail"]
        # An AGV already there may still plan.
        assert c.post(ROUTES, json={**EXAMPLE, "agv_id": "A", "start": 2, "goal": 3,
                                    "start_time": 5.0}).status_code == 201


def test_release(client: TestClient) -> None:
    plan(client, agv_id="A", start=1, goal=8, start_heading="E")
    assert client.get("/v1/maps/paper-8x8/reservations?agv_id=A").json()["items"]
    r = client.delete(f"{ROUTES}/A")
    assert r.status_code == 204 and r.content == b""
    assert client.get("/v1/maps/paper-8x8/reservations?agv_id=A").json() == {"items": []}
    assert_problem(client.get(f"{ROUTES}/A"), 404, "not-found")
    assert_problem(client.delete(f"{ROUTES}/A"), 404, "not-found")
    # Released: B may now park at 8.
    assert plan(client, agv_id="B", start=2, goal=8).status_code == 201


def test_a_goal_that_can_never_be_reached(client: TestClient) -> None:
    client.post("/v1/maps", json={"id": "oneway", "nodes": [{"id": "A", "x": 0, "y": 0},
                                                            {"id": "B", "x": 1, "y": 0}],
                                  "arcs": [{"from": "A", "to": "B", "two_way": False}]})
    body = assert_problem(client.post("/v1/maps/oneway/routes", json={
        "agv_id": "X", "start": "B", "goal": "A", "start_time": 0.0}), 409, "no-route")
    assert "'B'" in body["detail"] and "'A'" in body["detail"]
    assert client.get("/v1/maps/oneway/reservations").json() == {"items": []}
