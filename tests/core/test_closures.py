"""Closures in the core (closures.py, fleet_closures.py): a lane part's order of the
traversals of routes committed after it."""

from __future__ import annotations

from app.core import Fleet, grid_map
from app.core.execution import ExecutionModel
from tests.support.core_helpers import CACHE, PAPER_PROFILE, fleet


def test_a_route_committed_later_passes_a_lane_before_its_closure_starts() -> None:
    fl = fleet(grid_map(1, 10))
    closure = fl.add_closure([], [(3, 4)], 50.0, 60.0, "later")
    route = fl.plan("A", 1, 10, 0.0, "E")
    # It runs 3 → 4 at about 3 s, long before the lane closes: ordered before the part,
    # released as far as its horizon allows, and the closure waits for it.
    assert route.released_until == 3 and route.waiting_for == []
    waits = fl.closure(closure.id).waiting_for
    assert [(w.lane, w.agv_id) for w in waits] == [((2, 3), "A")]
    fl.report("A", 2, 1.25)
    after = fl.route("A")
    assert after.steps[3].atime < 50.0  # not pushed behind the closure
    assert after.waiting_for == []


def test_reopening_a_lane_releases_the_route_that_waited_for_it() -> None:
    """Confirmed maps hold no lane windows, so what a lane closure keeps a route waiting
    for is read outside the table: once the lane reopens, the route's release must be
    walked again, not answered from what the dispatcher remembered of an earlier walk."""
    fl = Fleet("t", grid_map(1, 10), PAPER_PROFILE, CACHE,
               execution=ExecutionModel.build("confirmed", PAPER_PROFILE))
    fl.plan("A", 1, 10, 0.0, "E")
    fl.report("A", 1, 1.25)
    closure = fl.add_closure([], [(4, 5)], 2.0, 3.0, "briefly")
    fl.report("A", 2, 2.25)
    waiting = fl.route("A")
    assert waiting.released_until == 3
    assert [w.closure_id for w in waiting.waiting_for] == [closure.id]
    fl.remove_closure(closure.id)
    reopened = fl.route("A")
    assert reopened.released_until == 4 and reopened.waiting_for == []


def test_a_closure_waits_for_the_traversals_of_an_agvs_earlier_route() -> None:
    """Timetable maps commit an AGV's next route from its goal before it has driven the
    route there. A closure placed then must not land on that earlier route's windows: a
    lane part was ordered by the AGVs' current routes only, a node part put the earlier
    route's unreleased visit after it (both found by the make-way property test)."""
    from tests.support.properties import table_conflicts

    for nodes, lanes in (([], [(1, 2)]), ([2], [])):
        fl = fleet(grid_map(3, 3))
        fl.plan("A", 3, 1, 0.0, None)  # 3 → 2 → 1 (lane 1–2 on [~1.25, ~2.5])
        fl.plan("A", 1, 1, fl.route("A").arrival_time, None)  # its next route, from there
        closure = fl.add_closure(nodes, lanes, 0.0, None, "spill")
        assert table_conflicts(fl) == [], (nodes, lanes)
        window = fl.table.get(next(iter(closure.nodes.values())) if nodes
                              else closure.lanes[0].window_id)
        assert window is not None and window.start > 1.0  # after A has passed


def test_an_agv_blocked_by_a_closure_gets_no_next_route_from_its_goal() -> None:
    """A route blocked by an open-ended closure has no finite arrival: a next route from
    its goal at the old arrival time was committed, leaving the blocked route's windows
    behind (the AGV never gets there; found by the make-way property test)."""
    import pytest

    from app.core import AgvBound

    fl = fleet(grid_map(1, 6))
    route = fl.plan("A", 1, 6, 0.0, "E")
    fl.add_closure([], [(4, 5)], 0.0, None, "spill")
    assert fl.route("A").blocked is not None
    with pytest.raises(AgvBound, match="blocked"):
        fl.plan("A", 6, 1, route.arrival_time + 1.0, None)
