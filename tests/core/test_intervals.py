"""The interval algebra the search intersects departures with (app/core/intervals.py) and
the §4 rules in their two forms (app/core/conflicts.py), against brute force on a grid of
times: a set operation must keep exactly the grid times it should, and a search form must
forbid exactly the departures whose windows the window test calls a conflict."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from app.core.conflicts import (
    free_intervals,
    lane_conflict,
    lane_forbidden,
    overlaps,
    overtakes,
)
from app.core.intervals import Span, intersect, shifted, subtract_covered, subtract_open, union

STEP = 0.25
GRID = [k * STEP for k in range(-8, 49)]  # −2 … 12 s


def spans(max_size: int = 4) -> st.SearchStrategy[list[Span]]:
    """Sorted, disjoint closed intervals with ends on the grid (single instants too)."""
    def build(cuts: list[int]) -> list[Span]:
        cuts = sorted(set(cuts))
        return [(cuts[i] * STEP, cuts[i + 1] * STEP) for i in range(0, len(cuts) - 1, 2)
                if cuts[i] < cuts[i + 1]]
    return st.lists(st.integers(0, 40), max_size=2 * max_size).map(build)


def inside(t: float, s: list[Span]) -> bool:
    return any(lo <= t <= hi for lo, hi in s)


def inside_open(t: float, s: list[Span]) -> bool:
    return any(lo < t < hi for lo, hi in s)


@settings(max_examples=300, deadline=None)
@given(a=spans(), b=spans())
def test_intersect_and_union_keep_exactly_the_right_times(a: list[Span], b: list[Span]) -> None:
    both, either = intersect(a, b), union(a, b)
    for t in GRID:
        assert inside(t, both) == (inside(t, a) and inside(t, b)), (t, a, b, both)
        assert inside(t, either) == (inside(t, a) or inside(t, b)), (t, a, b, either)
    assert all(lo <= hi for lo, hi in both + either)
    assert all(p[1] < q[0] for p, q in itertools.pairwise(either))  # merged


@settings(max_examples=300, deadline=None)
@given(a=spans(), forbidden=spans())
def test_subtract_open_keeps_the_endpoints(a: list[Span], forbidden: list[Span]) -> None:
    left = subtract_open(a, forbidden)
    for t in GRID:
        assert inside(t, left) == (inside(t, a) and not inside_open(t, forbidden)), t


@settings(max_examples=300, deadline=None)
@given(a=spans(), covered=spans())
def test_subtract_covered_drops_what_is_covered(a: list[Span], covered: list[Span]) -> None:
    left = subtract_covered(a, covered, 1e-6)
    for t in GRID:
        if inside(t, a) and not inside(t, covered):
            assert inside(t, left), t  # nothing uncovered is lost
        if inside_open(t, covered) or not inside(t, a):
            assert not inside_open(t, left), t  # nothing covered (inside) is kept
    if not covered:
        assert left is a


@settings(max_examples=200, deadline=None)
@given(s=spans(), offset=st.integers(-8, 8), lo=st.integers(0, 40), width=st.integers(0, 20))
def test_shifted_lists_the_shifted_intervals_that_meet_the_range(
    s: list[Span], offset: int, lo: int, width: int
) -> None:
    los, his = [a for a, _ in s], [b for _, b in s]
    off, a, b = offset * STEP, lo * STEP, (lo + width) * STEP
    expected = [(x - off, y - off) for x, y in s if y - off >= a and x - off <= b]
    assert shifted(los, his, off, a, b) == expected


# -- the §4 rules: search form against window form --------------------------------------------
times = st.integers(-8, 40).map(lambda k: k * STEP)


@settings(max_examples=500, deadline=None)
@given(w_start=times, w_len=st.integers(0, 12), same=st.booleans(), enter=st.integers(0, 8),
       run=st.integers(0, 12))
def test_lane_forbidden_is_exactly_the_departures_in_conflict(
    w_start: float, w_len: int, same: bool, enter: int, run: int
) -> None:
    w_end = w_start + w_len * STEP
    e, lv = enter * STEP, (enter + run) * STEP
    span = lane_forbidden(w_start, w_end, same, e, lv)
    for t in GRID:
        conflict = lane_conflict(t + e, t + lv, 0, w_start, w_end, 0 if same else 1)
        forbidden = span is not None and span[0] < t < span[1]
        assert forbidden == (conflict is not None), (t, span, conflict)


@settings(max_examples=300, deadline=None)
@given(windows=st.lists(st.tuples(times, st.integers(0, 12)), max_size=4),
       clearance=st.sampled_from([0.0, 0.25, 0.5]))
def test_free_intervals_are_the_presences_that_overlap_no_window(
    windows: list[tuple[float, int]], clearance: float
) -> None:
    blocked = sorted((s, s + n * STEP) for s, n in windows)
    free = free_intervals(blocked, clearance)
    for t in GRID:
        # A vehicle present at t holds [t − c, t + c] (§4): free iff that overlaps nothing.
        clear = not any(overlaps(t - clearance, t + clearance, s, e) for s, e in blocked)
        if clearance > 0 or not any(s == e == t for s, e in blocked):
            assert (free.find(t) >= 0) == clear, (t, blocked, free)


def test_the_rules_on_touching_windows() -> None:
    assert not overlaps(0.0, 1.0, 1.0, 2.0)  # touching is fine
    assert not overlaps(0.0, 1.0, 1.0 - 5e-7, 2.0)  # within the tolerance
    assert overlaps(0.0, 1.0, 1.0 - 2e-6, 2.0)
    assert overtakes(0.0, 3.0, 1.0, 2.0) and not overtakes(0.0, 2.0, 1.0, 3.0)
    assert lane_conflict(0.0, 2.0, 0, 1.0, 3.0, 1) == "head-on"
    assert lane_conflict(0.0, 2.0, 0, 1.0, 3.0, 0) is None  # following
    assert lane_conflict(0.0, 3.0, 0, 1.0, 2.0, 0) == "overtaking"
