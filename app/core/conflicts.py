"""The conflict rules of planning model §4, each written once, with one tolerance.

Each rule has two forms: a test between two windows (what validation, the paper's
algorithm and the table's look-ups ask) and what a search must avoid (what SIPP asks):

    rule           two windows          what a search avoids
    node           overlaps             free_intervals: when a vehicle may be at the node
    head-on        lane_conflict        lane_forbidden: departures that would meet one
    overtaking     lane_conflict        lane_forbidden: departures that would pass one

Windows are open intervals, so windows that only touch do not conflict, and every time
comparison allows TIME_EPS: two windows overlap when s1 < e2 − ε and s2 < e1 − ε. The
search forms are exact (they forbid a little more than the rules, never less), so whatever
a search allows passes the window tests.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

__all__ = [
    "FREE",
    "TIME_EPS",
    "SafeIntervals",
    "free_intervals",
    "lane_conflict",
    "lane_forbidden",
    "overlaps",
    "overtakes",
]

#: The tolerance of every time comparison (§4), in seconds.
TIME_EPS = 1e-6
INF = math.inf


# -- node conflict ---------------------------------------------------------------------------
def overlaps(s1: float, e1: float, s2: float, e2: float) -> bool:
    """Rule 1 (and the overlap of rule 2): open intervals, with the tolerance."""
    return s1 < e2 - TIME_EPS and s2 < e1 - TIME_EPS


@dataclass(frozen=True, slots=True)
class SafeIntervals:
    """Sorted disjoint presence intervals [lo, hi]: a vehicle may be at the node (passing,
    or stopped from lo to hi) at any time inside one. `lo` is −∞ or a blocking window's
    end plus clearance; `hi` the next window's start minus clearance, or ∞."""

    los: list[float]
    his: list[float]

    def find(self, t: float) -> int:
        """Index of the interval that holds time t, or -1."""
        i = bisect_right(self.los, t + TIME_EPS) - 1
        if i >= 0 and t <= self.his[i] + TIME_EPS:
            return i
        return -1

    def first_from(self, t: float) -> int:
        """Index of the first interval that ends at or after t (may start later), or -1."""
        i = max(0, bisect_right(self.los, t + TIME_EPS) - 1)
        while i < len(self.los):
            if self.his[i] + TIME_EPS >= t:
                return i
            i += 1
        return -1


#: A node nobody holds: free at every time.
FREE = SafeIntervals([-INF], [INF])


def free_intervals(blocked: list[tuple[float, float]], clearance: float) -> SafeIntervals:
    """Rule 1 for a search: the presence intervals a node's windows (sorted by start) leave
    free, with the vehicle's own clearance kept out of every one of them (its window at the
    node reaches `clearance` either side of its presence)."""
    if not blocked:
        return FREE
    los: list[float] = []
    his: list[float] = []
    cur_end = -INF
    for s, e in blocked:
        if s >= cur_end:
            # A gap [cur_end, s] of the union; for presence the clearance is shaved off.
            lo = -INF if cur_end == -INF else cur_end + clearance
            hi = s - clearance
            if lo - TIME_EPS <= hi + TIME_EPS and not (cur_end == -INF and s == -INF):
                los.append(lo)
                his.append(hi)
            cur_end = e
        else:
            cur_end = max(cur_end, e)
    if cur_end < INF:
        los.append(cur_end + clearance)
        his.append(INF)
    return SafeIntervals(los, his)


# -- head-on and overtaking ------------------------------------------------------------------
def overtakes(s1: float, e1: float, s2: float, e2: float) -> bool:
    """Rule 3: one enters the lane first and leaves it last (the same direction)."""
    return (s1 < s2 - TIME_EPS and e1 > e2 + TIME_EPS) or (
        s2 < s1 - TIME_EPS and e2 > e1 + TIME_EPS)


def lane_conflict(
    start: float, end: float, direction: int,
    other_start: float, other_end: float, other_direction: int,
) -> str | None:
    """Rules 2 and 3 between two windows on one lane: "head-on", "overtaking" or None."""
    if direction != other_direction:
        return "head-on" if overlaps(start, end, other_start, other_end) else None
    return "overtaking" if overtakes(start, end, other_start, other_end) else None


def lane_forbidden(
    w_start: float, w_end: float, same_direction: bool, enter: float, leave: float
) -> tuple[float, float] | None:
    """Rules 2 and 3 for a search: the departures t (an open interval) for which running a
    lane over [t + enter, t + leave] conflicts with another vehicle's window [w_start,
    w_end] on it: head-on if opposite, overtaking if the same direction (entering after it
    but leaving before, or the other way round)."""
    if not same_direction:
        lo, hi = w_start - leave, w_end - enter
    elif leave - enter < w_end - w_start:
        lo, hi = w_start - enter, w_end - leave  # we would pass it
    else:
        lo, hi = w_end - leave, w_start - enter  # it would pass us
    return (lo, hi) if hi > lo and not math.isnan(hi - lo) else None
