"""The conflicts a route's windows would cause with what the table holds, in words.

The planner's own output passes through here before every commit: a route that would
collide is refused, whichever algorithm produced it.
"""

from __future__ import annotations

from app.core.conflicts import lane_conflict, overlaps
from app.core.errors import format_span
from app.core.graph import WarehouseMap
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable

__all__ = ["find_conflicts"]


def find_conflicts(
    wmap: WarehouseMap,
    table: ReservationTable,
    nodes: list[NodeWindow],
    lanes: list[LaneWindow],
    holder: str,
    limit: int = 5,
) -> list[str]:
    """Plain-words descriptions of the conflicts (at most `limit`) of these windows with
    every window of another holder."""
    found: list[str] = []
    for w in nodes:
        for other in table.node_blockers(w.node, w.start, w.end, exclude=holder):
            if other.released and not overlaps(other.start, other.end, w.start, w.end):
                found.append(
                    f"node {wmap.node_ids[w.node]!r}: {format_span(w.start, w.end)} would "
                    f"come before {other.holder!r}'s step there "
                    f"{format_span(other.start, other.end)}, which is released (the AGV may "
                    "already be on its way) and not yet passed"
                )
            else:
                found.append(
                    f"node conflict at node {wmap.node_ids[w.node]!r}: "
                    f"{format_span(w.start, w.end)} overlaps {other.holder!r}'s {other.kind} "
                    f"window {format_span(other.lo, other.hi)}"
                )
            if len(found) >= limit:
                return found
    for lw in lanes:
        for other_lane in table.lane_blockers(lw.lane, lw.start, lw.end, exclude=holder):
            arc = wmap.arcs[lw.arc]
            where = f"lane {wmap.node_ids[arc.tail]!r}–{wmap.node_ids[arc.head]!r}"
            rule = lane_conflict(lw.start, lw.end, lw.direction,
                                 other_lane.start, other_lane.end, other_lane.direction)
            if rule == "head-on":
                found.append(f"head-on conflict on {where} with {other_lane.holder!r} "
                             f"at {format_span(lw.start, lw.end)}")
            elif rule == "overtaking":
                found.append(f"overtaking on {where}: {other_lane.holder!r} is passed at "
                             f"{format_span(lw.start, lw.end)}")
            if len(found) >= limit:
                return found
    return found
