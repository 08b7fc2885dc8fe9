"""End to end, the way a warehouse management system calls the service: a real uvicorn
process (`agv-planner serve`) on a free port, 8 client threads with the typed client
sending 20 route requests each, for distinct AGVs with seeded random starts and goals on
one 16×16 grid, all at once. Afterwards the independent checker (tests/support/checker.py) finds
no conflict, every committed route is in the table as it was answered, and every refused
request left nothing behind."""

from __future__ import annotations

import math
import random
import threading
from typing import Any

import pytest

from app.client import AgvClient, ApiError
from tests.support import checker
from tests.support.apps import free_port, server_env, subprocess_server

THREADS = 8
PER_THREAD = 20
SIZE = 16
MAP_ID = "e2e-16"
DEGREES = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}


def degrees(heading: Any) -> float | None:
    if heading is None:
        return None
    return DEGREES[heading] if isinstance(heading, str) else float(heading)


def requests(seed: int = 2024) -> list[dict[str, Any]]:
    rng = random.Random(seed)
    nodes = list(range(1, SIZE * SIZE + 1))
    goals = rng.sample(nodes, THREADS * PER_THREAD)  # distinct goals: AGVs park there
    free = sorted(set(nodes) - set(goals))
    return [{"agv_id": f"agv-{i:03d}", "start": rng.choice(free), "goal": goals[i],
             "start_time": round(rng.uniform(0.0, 20.0), 3),
             "start_heading": rng.choice(["N", "E", "S", "W", None])}
            for i in range(THREADS * PER_THREAD)]


@pytest.mark.slow
def test_concurrent_route_requests_never_conflict() -> None:
    port = free_port()
    env = server_env(AGV_PORT=str(port), AGV_HOST="127.0.0.1", AGV_LOG_LEVEL="warning",
                     # A budget in states, not seconds: the same on a loaded machine.
                     AGV_PLANNING_MAX_EXPANSIONS="5000", AGV_PLANNING_MAX_SECONDS="60")
    with subprocess_server(["agv-planner", "serve"], port, env) as (url, _):
        with AgvClient(url) as setup:
            setup.create_map({"id": MAP_ID, "grid": {"rows": SIZE, "cols": SIZE}})
        todo = requests()
        answers: dict[str, Any] = {}
        unexpected: list[str] = []
        barrier = threading.Barrier(THREADS)

        def work(chunk: list[dict[str, Any]]) -> None:
            with AgvClient(url, timeout=60) as agv:
                barrier.wait()
                for req in chunk:
                    try:
                        answers[req["agv_id"]] = agv.plan_route(MAP_ID, **req)
                    except ApiError as e:
                        answers[req["agv_id"]] = e
                        if e.status not in (409, 503):
                            unexpected.append(f"{req['agv_id']}: {e}")

        threads = [threading.Thread(target=work, args=(todo[t::THREADS],))
                   for t in range(THREADS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=170)
        assert not any(t.is_alive() for t in threads), "requests still running"
        assert not unexpected, unexpected
        assert len(answers) == THREADS * PER_THREAD

        committed = {a: r for a, r in answers.items() if not isinstance(r, ApiError)}
        refused = {a: e for a, e in answers.items() if isinstance(e, ApiError)}
        assert len(committed) >= len(answers) / 2, (len(committed), [
            e.detail for e in list(refused.values())[:5]])
        assert {e.kind for e in refused.values()} <= {"no-route", "planning-budget-exceeded"}

        with AgvClient(url) as agv:
            table = {r.agv_id: r for r in agv.list_routes(MAP_ID)}
            # Every 201 route is in the table, exactly as answered (stats aside).
            assert set(table) == set(committed)
            for agv_id, route in committed.items():
                assert table[agv_id].steps == route.steps, agv_id
                assert agv.get_route(MAP_ID, agv_id).steps == route.steps
            # Every refused request left nothing behind.
            windows = agv.list_reservations(MAP_ID)
            holders = {w.agv_id for w in windows}
            assert holders == set(committed)
            assert not holders & set(refused)
            assert {a.agv_id for a in agv.list_agvs(MAP_ID)} == set(committed)
            # The table holds one node window per step of each route.
            assert len(windows) == sum(len(r.steps) for r in committed.values())
            geometry = agv.get_map(MAP_ID, geometry=True)

    nodes = {n.id: (n.x, n.y) for n in geometry.nodes or []}
    arcs: dict[tuple[Any, Any], float] = {}
    for arc in geometry.arcs or []:
        arcs[(arc.from_, arc.to)] = arc.length
        if arc.two_way:
            arcs[(arc.to, arc.from_)] = arc.length
    plain_map = checker.PlainMap(nodes, arcs)
    profile = geometry.vehicle.model_dump()
    plain_routes = [
        {"agv_id": r.agv_id, "start_time": r.start_time,
         "steps": [{"node": s.node, "atime": s.atime, "dtime": s.dtime, "tNode": s.tNode,
                    "heading_in": degrees(s.heading_in), "heading_out": degrees(s.heading_out)}
                   for s in r.steps]}
        for r in table.values()
    ]
    assert checker.find_conflicts(plain_map, profile, plain_routes, []) == []
    by_id = {req["agv_id"]: req for req in todo}
    for route in plain_routes:
        asked = by_id[route["agv_id"]]
        assert route["steps"][0]["node"] == asked["start"]
        assert route["steps"][-1]["node"] == asked["goal"]
        assert math.isclose(route["start_time"], asked["start_time"])
        assert checker.check_route_kinematics(plain_map, profile, route,
                                              degrees(asked["start_heading"])) == []
