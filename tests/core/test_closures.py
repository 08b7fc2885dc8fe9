"""Closures in the core (closures.py, fleet_closures.py): a lane part's order of the
traversals of routes committed after it."""

from __future__ import annotations

from app.core import grid_map
from tests.support.core_helpers import fleet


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
