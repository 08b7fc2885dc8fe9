"""Planning outside the map's lock (the compiled engine): reads and other requests do not
wait for a search; a search that saw the table change commits nothing and plans again,
the last time under the lock; two searches on one map run at once."""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import pytest

from app.core import (
    Fleet,
    HeuristicCache,
    NoRoute,
    PlanningBudget,
    PlanningEngine,
    VehicleProfile,
    engine,
    grid_map,
)
from app.core import planner as planner_module
from tests.support.core_helpers import PAPER_PROFILE, fleet, independent_check

pytestmark = pytest.mark.skipif(not engine.native_built(), reason="native engine not built")
SIDE = 300


def walled_fleet() -> Fleet:
    """A big grid whose far corner is walled off for good: a search for it looks at every
    state (about half a second) before it says no route — with a budget above their
    number, so it is the map's size, not the default budget, that sets how long."""
    fl = Fleet("big", grid_map(SIDE, SIDE), VehicleProfile(), HeuristicCache(),
               budget=PlanningBudget(max_expansions=2_000_000, max_seconds=60.0))
    goal = SIDE * SIDE
    for node in (goal - 1, goal - SIDE):
        fl.add_hold("wall", node, -1e9, math.inf)
    return fl


def long_search(fl: Fleet, agv: str, out: dict[str, Any]) -> None:
    began = time.perf_counter()
    try:
        fl.plan(agv, 1, SIDE * SIDE, 0.0, dry_run=True, heuristic="euclidean")
    except NoRoute:
        out[agv] = time.perf_counter() - began


def test_reads_and_other_changes_do_not_wait_for_a_search() -> None:
    fl = walled_fleet()
    out: dict[str, Any] = {}
    search = threading.Thread(target=long_search, args=(fl, "S", out))
    search.start()
    time.sleep(0.2)  # the search is under way
    began = time.perf_counter()
    fl.all_routes()
    fl.windows(node=5)
    read = time.perf_counter() - began
    search.join(60)
    assert out["S"] > 0.3, "the search was too short to tell"
    assert read < out["S"] / 5, (read, out["S"])


@pytest.mark.alone
def test_two_searches_on_one_map_run_at_once() -> None:
    fl = walled_fleet()
    one: dict[str, Any] = {}
    long_search(fl, "A", one)
    both: dict[str, Any] = {}
    threads = [threading.Thread(target=long_search, args=(fl, agv, both)) for agv in "BC"]
    began = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    wall = time.perf_counter() - began
    assert set(both) == {"B", "C"}
    # On two cores two searches take little more than one (serialised: twice as long).
    assert wall < 1.7 * one["A"], (wall, one["A"])


def test_a_change_during_the_search_makes_it_plan_again(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    fl = fleet()
    real = planner_module.plan_route
    calls: list[int] = []

    def racing(request: Any, cache: Any, budget: Any) -> Any:
        calls.append(1)
        result = real(request, cache, budget)
        if len(calls) == 1:  # another client commits while the first search runs
            fl.plan("B", 2, 7, 0.0)
        return result

    monkeypatch.setattr("app.core.fleet.plan_route", racing)
    route = fl.plan("A", 1, 8, 0.0)
    assert len(calls) == 3  # A, B's own, A again
    assert independent_check(fl, fl.all_routes()) == []
    assert {r.agv_id for r in fl.all_routes()} == {"A", "B"}
    assert route.steps == fl.route("A").steps


def test_a_stream_of_changes_cannot_starve_a_search(monkeypatch: pytest.MonkeyPatch) -> None:
    fl = fleet()
    real = planner_module.plan_route
    under_lock: list[bool] = []

    def always_racing(request: Any, cache: Any, budget: Any) -> Any:
        under_lock.append(fl._lock._is_owned())  # type: ignore[attr-defined]
        result = real(request, cache, budget)
        fl.add_hold("crew", 30 + len(under_lock), 500.0, 501.0)  # a change every time
        return result

    monkeypatch.setattr("app.core.fleet.plan_route", always_racing)
    fl.plan("A", 1, 8, 0.0)
    assert under_lock == [False, False, False, True]  # three tries, then under the lock
    assert fl.route("A") and independent_check(fl, fl.all_routes()) == []


def test_the_python_engine_plans_under_the_lock(monkeypatch: pytest.MonkeyPatch) -> None:
    fl = Fleet("test", grid_map(8, 8), PAPER_PROFILE, HeuristicCache(),
               engine=PlanningEngine.python())
    seen: list[bool] = []
    real = planner_module.plan_route

    def watch(request: Any, cache: Any, budget: Any) -> Any:
        seen.append(fl._lock._is_owned())  # type: ignore[attr-defined]
        return real(request, cache, budget)

    monkeypatch.setattr("app.core.fleet.plan_route", watch)
    fl.plan("A", 1, 8, 0.0)
    assert seen == [True]
