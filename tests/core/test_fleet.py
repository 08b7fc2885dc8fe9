"""The fleet: commit is all or nothing, AGVs are bound where they park, progress and
release free what lies behind, the budget ends hopeless searches, and validation catches
the paper algorithm's known failure."""

from __future__ import annotations

import math
import threading

import pytest

from app.core import (
    AgvBound,
    Conflict,
    NoRoute,
    NotFound,
    PlanningBudget,
    PlanningBudgetExceeded,
    RouteRejected,
    grid_map,
)
from tests.support.core_helpers import fleet, independent_check


def snapshot(fl):  # type: ignore[no-untyped-def]
    return sorted((w.id, w.node, w.start, w.end) for w in fl.table.node_windows()), \
        sorted((w.id, w.lane, w.start, w.end) for w in fl.table.lane_windows())


def test_waiting_for_a_crossing_vehicle_is_optimal_and_conflict_free() -> None:
    fl = fleet()
    a = fl.plan("A", 4, 60, 0.0, "S")  # runs down column 4
    b = fl.plan("B", 25, 32, 0.0, "E")  # crosses it at node 28
    assert independent_check(fl, [a, b]) == []
    assert b.arrival_time >= 7.5


def test_replan_must_start_at_the_parking_node() -> None:
    fl = fleet()
    r = fl.plan("A", 1, 8, 0.0, "E")
    with pytest.raises(AgvBound, match=r"bound to node 8 from 7\.5"):
        fl.plan("A", 9, 16, 10.0)
    with pytest.raises(AgvBound):
        fl.plan("A", 8, 16, 5.0)
    nxt = fl.plan("A", 8, 64, r.arrival_time)
    # Heading defaults to the arrival heading (E): must turn S (90°) first.
    assert nxt.arrival_time == pytest.approx(7.5 + 1.0 + 7.5)
    parking = [w for w in fl.table.node_windows(node=fl.map.index(8)) if w.holder == "A"]
    assert max(w.end for w in parking) < math.inf


def test_failed_plan_commits_nothing() -> None:
    fl = fleet()
    fl.set_idle("X", 8)
    fl.plan("A", 1, 2, 0.0, "E")
    before = snapshot(fl)
    with pytest.raises(NoRoute, match="held with no end by 'X'"):
        fl.plan("B", 57, 8, 0.0)
    assert snapshot(fl) == before


def test_start_node_held_is_no_route() -> None:
    fl = fleet()
    fl.add_hold("forklift", 1, 0.0, 5.0)
    with pytest.raises(NoRoute, match="start node 1 is held by 'forklift'"):
        fl.plan("B", 1, 8, 1.0)


def test_budget_exceeded_commits_nothing() -> None:
    fl = fleet(grid_map(16, 16), budget=PlanningBudget(max_expansions=3, max_seconds=5))
    before = snapshot(fl)
    with pytest.raises(PlanningBudgetExceeded, match="expanding 4 states"):
        fl.plan("A", 1, 256, 0.0)
    assert snapshot(fl) == before


def test_progress_by_node_and_time() -> None:
    fl = fleet()
    r = fl.plan("A", 1, 64, 0.0, None)
    total = len(fl.table.holder_windows("A"))
    mid = r.steps[len(r.steps) // 2]
    released = fl.report("A", fl.map.node_ids[mid.node]).released
    assert released > 0 and len(fl.table.holder_windows("A")) == total - released
    left = fl.table.holder_windows("A")
    assert all(w.step is None or w.step >= len(r.steps) // 2 for w in left)
    fl.report_time("A", r.arrival_time)
    remaining = fl.table.holder_windows("A")
    assert [w.end for w in remaining if w.end == math.inf]  # the parking window stays
    with pytest.raises(NotFound):
        fl.report("nobody", 1)


def test_a_dry_run_changes_nothing_not_even_the_window_ids() -> None:
    """The route's windows are computed once, by the planner; the table gives them ids
    only when they are committed."""
    plain, dry = fleet(), fleet()
    before = snapshot(dry)
    dry_route = dry.plan("A", 1, 64, 0.0, dry_run=True)
    assert snapshot(dry) == before and dry.routes == {}
    assert dry.plan("A", 1, 64, 0.0).steps == dry_route.steps
    plain.plan("A", 1, 64, 0.0)
    assert snapshot(dry) == snapshot(plain)  # the same ids: the dry run drew none


def test_release_route_frees_everything() -> None:
    fl = fleet()
    fl.plan("A", 1, 64, 0.0)
    fl.release_route("A")
    assert fl.table.holder_windows("A") == []
    assert fl.events.since(0) is not None


def test_idle_and_holds() -> None:
    fl = fleet()
    fl.set_idle("X", 20, "N", since=3.0)
    with pytest.raises(Conflict, match="held by 'X'"):
        fl.add_hold("fork", 20, 10.0, 12.0)
    w = fl.add_hold("fork", 21, 10.0, 12.0)
    with pytest.raises(Conflict, match="idle window"):
        fl.remove_hold(fl.idle["X"].window_id)
    fl.remove_hold(w.id)
    with pytest.raises(NotFound):
        fl.remove_hold(w.id)
    with pytest.raises(AgvBound, match="idle at node 20"):
        fl.plan("X", 1, 8, 5.0)
    r = fl.plan("X", 20, 24, 5.0)
    assert r.steps[0].atime == 5.0 and "X" not in fl.idle


def test_paper_algorithm_waits_on_a_crossed_node_and_validation_refuses() -> None:
    """The paper's rule waits before node 4 (held 2–6 s) at node 3, which a crossing vehicle
    holds at 4.0–4.5 s: its route collides, validation catches it, sipp finds a real one."""
    fl = fleet()
    fl.add_hold("X", 4, 2.0, 6.0)
    fl.add_hold("Y", 3, 4.0, 4.5)
    before = snapshot(fl)
    with pytest.raises(RouteRejected, match="node conflict at node 3"):
        fl.plan("B", 1, 8, 0.0, "E", algorithm="paper")
    assert snapshot(fl) == before
    ok = fl.plan("B", 1, 8, 0.0, "E")
    assert independent_check(fl, [ok]) == []


def test_concurrent_plans_never_double_book() -> None:
    fl = fleet(grid_map(10, 10))
    done: list = []
    errors: list = []

    def worker(k: int) -> None:
        for j in range(6):
            agv = f"T{k}-{j}"
            try:
                done.append(fl.plan(agv, 1 + (k * 13 + j * 7) % 100, 1 + (k * 31 + j * 17) % 100,
                                    0.0))
            except (NoRoute, AgvBound, PlanningBudgetExceeded) as exc:
                errors.append(exc)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(done) >= 12
    assert independent_check(fl, done) == []


def test_waiting_for_a_late_goal_is_done_in_one_stop() -> None:
    # The goal is held until 60 s: every route that arrives then is equally early, and the
    # calmest one waits once (at the start, free all along) and then runs straight there.
    fl = fleet()
    fl.add_hold("fork", 8, 0.0, 60.0)
    r = fl.plan("A", 1, 8, 0.0, "E")
    assert r.arrival_time == pytest.approx(60.5)
    assert r.stops == 2, [(s.node, s.atime, s.dtime) for s in r.steps]
    assert r.steps[0].dtime is not None and r.steps[0].dtime > 50.0


def test_a_late_goal_around_a_corner_waits_once_and_turns_once() -> None:
    fl = fleet()
    fl.add_hold("fork", 64, 0.0, 80.0)
    r = fl.plan("A", 1, 64, 0.0, "E")
    assert r.arrival_time == pytest.approx(80.5)
    turns = sum(1 for s in r.steps if s.tnode and s.heading_in is not None
                and s.heading_out is not None and s.heading_in != s.heading_out)
    assert (r.stops, turns) == (3, 1), [(s.node, s.atime, s.dtime) for s in r.steps]


def test_a_hold_under_an_agvs_id_survives_progress_and_is_announced_when_released() -> None:
    fl = fleet()
    r = fl.plan("A", 1, 8, 0.0, "E")
    hold = fl.add_hold("A", 30, 0.0, 100.0)  # kept for A: others plan around it
    fl.report("A", 5)
    fl.report_time("A", r.arrival_time)
    assert fl.table.get(hold.id) is not None
    last = fl.events.since(0) or []
    fl.release_route("A")
    new = fl.events.since(last[-1].id) or []
    assert [e.type for e in new] == ["hold.removed", "route.released"]
    assert fl.table.get(hold.id) is None
