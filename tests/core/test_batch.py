"""Route batches in the core (app/core/batch.py, Fleet.plan_batch): an order is found
where requests in the given order fail, every batch AGV holds its start until it leaves,
refusals name who could not be fitted and leave the fleet exactly as it was; property
tests on random maps check batches with the independent checker."""

from __future__ import annotations

import contextlib
import math
from typing import Any

import pytest
from hypothesis import assume, event, given, note, settings
from hypothesis import strategies as st

from app.core import (
    UNSET,
    CoreError,
    Fleet,
    HeuristicCache,
    PlanningBudget,
    PlanningBudgetExceeded,
    grid_map,
)
from app.core import batch as batch_module
from app.core.batch import (
    BatchFailed,
    BatchItem,
    BatchOutOfTime,
    BatchRequestFailed,
)
from app.core.errors import AgvBound, InvalidRequest, LimitReached, NoRoute, UnknownNode
from app.core.execution import ExecutionModel
from tests.support.core_helpers import PAPER_PROFILE, independent_check
from tests.support.properties import COMMON, PROFILES, MapSpec, map_specs, snapshot

EPS = 1e-6


def line(n: int) -> Fleet:
    """Nodes 1 … n in one row: nobody can pass anybody."""
    return Fleet("line", grid_map(1, n), PAPER_PROFILE, HeuristicCache())


def item(agv: str, start: Any, goal: Any, t0: float = 0.0) -> BatchItem:
    return BatchItem(agv, start, goal, t0, UNSET)


def nodes(fl: Fleet, agv: str) -> list[Any]:
    return [fl.map.node_ids[s.node] for s in fl.route(agv).steps]


def siding() -> Fleet:
    """A corridor 1 … 5 with one siding, 8, below node 3."""
    return Fleet("siding", grid_map(2, 5, blocked_nodes=(6, 7, 9, 10)), PAPER_PROFILE,
                 HeuristicCache())


#: A waits in the siding and parks at 3, in the corridor; B drives through it, 1 → 5.
WAVE = [item("A", 8, 3), item("B", 1, 5)]


def test_one_by_one_in_file_order_fails() -> None:
    fl = siding()
    fl.plan("A", 8, 3, 0.0)
    with pytest.raises(NoRoute):
        fl.plan("B", 1, 5, 0.0)


def test_the_batch_finds_an_order_where_file_order_fails() -> None:
    fl = siding()
    routes, plan = fl.plan_batch(WAVE)
    assert [r.agv_id for r in routes] == ["A", "B"]  # the items' order
    # A, the shorter trip, goes first and parks at 3, on B's way: B fails; A's windows
    # block B's empty-table route, so B is raised above A, and both fit.
    assert [p.route.agv_id for p in plan.planned] == ["B", "A"]  # the planning order
    assert plan.orders_tried == 2
    assert plan.searches == 2 + 2 + 2  # empty-table routes; A, B fails; B, A
    assert nodes(fl, "A") == [8, 3] and nodes(fl, "B") == [1, 2, 3, 4, 5]
    a, b = fl.route("A"), fl.route("B")
    left = b.steps[2].dtime
    assert left is not None and a.steps[-1].atime > left  # A enters 3 once B left it
    assert plan.sum_of_arrivals == pytest.approx(a.arrival_time + b.arrival_time)
    assert independent_check(fl, [a, b]) == []


def test_the_first_order_is_the_shortest_travel_first() -> None:
    fl = Fleet("g", grid_map(4, 8), PAPER_PROFILE, HeuristicCache())
    _, plan = fl.plan_batch([item("far", 1, 32), item("near", 9, 11), item("mid", 17, 22)])
    assert [p.route.agv_id for p in plan.planned] == ["near", "mid", "far"]
    assert plan.orders_tried == 1


def test_an_unplanned_agv_holds_its_start() -> None:
    fl = line(5)
    # A (1 → 3) must pass B's start; B (2 → 5) must pass A's goal: B first, then A, who
    # reaches 2 only once B has left it.
    routes, plan = fl.plan_batch([item("A", 1, 3), item("B", 2, 5)])
    assert [p.route.agv_id for p in plan.planned] == ["B", "A"]
    a, b = fl.route("A"), fl.route("B")
    b_left = b.steps[0].dtime
    assert b_left is not None and a.steps[1].atime > b_left
    assert independent_check(fl, routes) == []


def test_an_unplanned_blocker_is_raised_above_the_failed_agent(
        monkeypatch: pytest.MonkeyPatch) -> None:
    fl = line(5)
    monkeypatch.setattr(batch_module, "_first_order",
                        lambda asks, free: [a.request.agv_id for a in asks])
    routes, plan = fl.plan_batch([item("A", 1, 3), item("B", 2, 5)])
    # A first fails: B stands at 2 until it is planned; B is raised above A.
    assert [p.route.agv_id for p in plan.planned] == ["B", "A"]
    assert plan.orders_tried == 2 and plan.searches == 2 + 1 + 2
    assert independent_check(fl, routes) == []


def test_children_raise_the_failed_agent_or_the_unplanned_blocker() -> None:
    order = ["a", "b", "c", "d"]
    children = batch_module._children(order, 2, ["a", "d", "b"])
    # Popped last first: the change at the latest position comes last.
    assert children == [["c", "a", "b", "d"], ["a", "c", "b", "d"], ["a", "b", "d", "c"]]


def test_no_order_fits_a_swap_in_a_corridor() -> None:
    fl = line(4)
    before = snapshot(fl)
    with pytest.raises(BatchFailed) as caught:
        fl.plan_batch([item("A", 1, 4), item("B", 4, 1)])
    assert sorted(caught.value.agv_ids) in (["A"], ["B"], ["A", "B"])
    assert caught.value.orders_tried >= 2
    assert snapshot(fl) == before and fl._version == 0


def test_a_swap_on_an_open_grid_fits_in_the_second_round() -> None:
    """A drives to B's start and B to A's: with the unplanned agent's start held for good
    no order fits; the second round lets each leave before the other comes."""
    fl = Fleet("g", grid_map(4, 6), PAPER_PROFILE, HeuristicCache())
    routes, plan = fl.plan_batch([item("A", 1, 6), item("B", 6, 1), item("C", 2, 5)])
    assert plan.orders_tried > 2  # the first round's orders, then the second's
    assert independent_check(fl, routes) == []
    assert _start_respected(fl, ["A", "B", "C"]) == []


def test_an_agent_that_fits_nowhere_is_named_at_once() -> None:
    fl = line(5)
    fl.set_idle("X", 3)  # stands in the corridor for good
    before = snapshot(fl)
    with pytest.raises(BatchFailed) as caught:
        fl.plan_batch([item("A", 1, 5), item("B", 4, 5)])
    assert caught.value.agv_ids == ["A"] and caught.value.orders_tried == 0
    assert snapshot(fl) == before


def test_a_batch_plans_around_a_closure() -> None:
    fl = Fleet("g", grid_map(3, 5), PAPER_PROFILE, HeuristicCache())
    fl.add_closure([3], [], 0.0, None)
    routes, _ = fl.plan_batch([item("A", 1, 5), item("B", 11, 15)])
    assert all(3 not in nodes(fl, r.agv_id) for r in routes)
    assert independent_check(fl, routes) == []
    before = snapshot(fl)
    with pytest.raises(BatchFailed):
        fl.plan_batch([item("C", 6, 3)])  # closed with no end
    assert snapshot(fl) == before


def test_an_idle_agv_of_the_batch_starts_from_its_node() -> None:
    fl = Fleet("g", grid_map(4, 4), PAPER_PROFILE, HeuristicCache())
    fl.set_idle("A", 1, since=0.0)
    routes, _ = fl.plan_batch([item("A", 1, 16, 2.0), item("B", 13, 4, 0.0)])
    assert not fl.idle and set(fl.routes) == {"A", "B"}
    assert fl.route("A").held_from == 0.0  # its start window replaces the idle one
    assert independent_check(fl, routes) == []


def test_dry_run_commits_nothing() -> None:
    fl = line(5)
    before = snapshot(fl)
    routes, plan = fl.plan_batch([item("A", 1, 3), item("B", 2, 5)], dry_run=True)
    assert len(routes) == 2 and plan.orders_tried == 2
    assert snapshot(fl) == before and fl._version == 0


@pytest.mark.parametrize(("items", "error"), [
    ([], InvalidRequest),
    ([item("A", 1, 3), item("A", 2, 5)], InvalidRequest),
])
def test_empty_or_duplicate_batches(items: list[BatchItem], error: type) -> None:
    with pytest.raises(error):
        line(5).plan_batch(items)


def test_a_request_refused_on_its_own_is_named() -> None:
    fl = line(5)
    fl.set_idle("B", 5)
    with pytest.raises(BatchRequestFailed) as caught:
        fl.plan_batch([item("A", 1, 3), item("B", 4, 1)])
    assert caught.value.index == 1 and isinstance(caught.value.cause, AgvBound)
    assert "requests[1]" in caught.value.detail
    with pytest.raises(BatchRequestFailed) as unknown:
        fl.plan_batch([item("A", 99, 3)])
    assert unknown.value.index == 0 and isinstance(unknown.value.cause, UnknownNode)


def test_the_agv_limit_counts_the_whole_batch() -> None:
    fl = Fleet("g", grid_map(1, 5), PAPER_PROFILE, HeuristicCache(), max_agvs=2)
    fl.set_idle("X", 5)
    with pytest.raises(LimitReached):
        fl.plan_batch([item("A", 1, 2), item("B", 3, 4)])


def test_out_of_its_time_budget() -> None:
    fl = line(5)
    before = snapshot(fl)
    with pytest.raises(BatchOutOfTime) as caught:
        fl.plan_batch([item("A", 1, 3), item("B", 2, 5)], max_seconds=1e-9)
    assert caught.value.planned == 0 and caught.value.orders_tried == 0
    assert snapshot(fl) == before


def test_a_search_out_of_its_own_budget_names_the_request() -> None:
    fl = Fleet("g", grid_map(6, 6), PAPER_PROFILE, HeuristicCache(),
               PlanningBudget(max_expansions=6))
    with pytest.raises(BatchRequestFailed) as caught:
        fl.plan_batch([item("A", 1, 2), item("B", 7, 36)])
    assert caught.value.index == 1
    assert isinstance(caught.value.cause, PlanningBudgetExceeded)


def test_out_of_time_while_reordering(monkeypatch: pytest.MonkeyPatch) -> None:
    fl = siding()
    before = snapshot(fl)
    real = batch_module._Search.route

    def slow(self: Any, agent: str, table: Any) -> Any:
        if self.searches == 4:  # A fitted, B failed: the time is up before the next order
            self.deadline = 0.0
        return real(self, agent, table)

    monkeypatch.setattr(batch_module._Search, "route", slow)
    with pytest.raises(BatchOutOfTime) as caught:
        fl.plan_batch(WAVE)
    assert caught.value.planned == 1 and caught.value.orders_tried == 2
    assert snapshot(fl) == before


def test_a_change_meanwhile_plans_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """The search runs on a copy outside the lock: a change committed meanwhile makes it
    plan again, around that change."""
    fl = Fleet("g", grid_map(3, 5), PAPER_PROFILE, HeuristicCache())
    real = batch_module.plan_batch
    calls = 0

    def meanwhile(*args: Any, **kwargs: Any) -> Any:
        nonlocal calls
        calls += 1
        if calls == 1:
            fl.set_idle("X", 3)  # another request, while the batch searches
        return real(*args, **kwargs)

    monkeypatch.setattr(batch_module, "plan_batch", meanwhile)
    routes, _ = fl.plan_batch([item("A", 1, 5), item("B", 11, 15)])
    assert calls == 2 and set(fl.routes) == {"A", "B"} and "X" in fl.idle
    assert independent_check(fl, routes) == []


# -- properties ---------------------------------------------------------------------------------
@st.composite
def batches(draw: st.DrawFn) -> tuple[MapSpec, str, list[tuple[int, int]], int]:
    """A random map, 2-5 agents with distinct starts and distinct goals, and how many of
    them are planned (one by one) before the batch."""
    spec = draw(map_specs())
    free = spec.free
    n = draw(st.integers(2, min(5, len(free) // 2))) if len(free) >= 4 else 0
    starts = draw(st.permutations(free))[:n] if n else []
    goals = draw(st.permutations(free))[:n] if n else []
    pairs = [(s, g) for s, g in zip(starts, goals, strict=True) if s != g]
    held = draw(st.integers(0, 1))
    return spec, draw(st.sampled_from(sorted(PROFILES))), pairs, held


def _start_respected(fl: Fleet, agvs: list[str]) -> list[str]:
    """No other vehicle at a batch AGV's start before it leaves (all start at t = 0)."""
    found = []
    for agv in agvs:
        route = fl.routes[agv]
        start, left = route.steps[0].node, route.steps[0].dtime
        until = math.inf if left is None else left
        for other in fl.routes.values():
            if other.agv_id != agv:
                found += [f"{other.agv_id} at {agv}'s start at {s.atime}"
                          for s in other.steps if s.node == start and s.atime < until - EPS]
    return found


@settings(max_examples=150, **COMMON)  # type: ignore[arg-type]
@given(case=batches(), mode=st.sampled_from(["timetable", "confirmed"]))
def test_random_batches_are_conflict_free_or_change_nothing(
        case: tuple[MapSpec, str, list[tuple[int, int]], int], mode: str) -> None:
    spec, profile, pairs, held = case
    fl = Fleet("p", spec.build(), PROFILES[profile], HeuristicCache(),
               execution=ExecutionModel.build(mode, PROFILES[profile]))
    taken = {n for pair in pairs for n in pair}
    extra = [n for n in spec.free if n not in taken]
    if held and len(extra) >= 2:  # a route already held, which the batch plans around
        with contextlib.suppress(CoreError):
            fl.plan("H", extra[0], extra[1], 0.0)
    items = [item(f"a{k}", s, g) for k, (s, g) in enumerate(pairs)]
    assume(items)
    before = snapshot(fl)
    try:
        routes, plan = fl.plan_batch(items)
    except (BatchFailed, BatchRequestFailed) as exc:
        note(f"refused: {exc}")
        event("refused")
        assert snapshot(fl) == before
        return
    note(f"order {[p.route.agv_id for p in plan.planned]}")
    event("planned" if plan.orders_tried == 1 else "planned after reordering")
    assert [r.agv_id for r in routes] == [i.agv_id for i in items]
    for r, it in zip(routes, items, strict=True):
        assert fl.map.node_ids[r.steps[0].node] == it.start
        assert fl.map.node_ids[r.steps[-1].node] == it.goal
    assert independent_check(fl, list(fl.routes.values())) == []
    assert _start_respected(fl, [i.agv_id for i in items]) == []
