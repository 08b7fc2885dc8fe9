"""The conflicts a route's windows would cause with what the table holds.

The planner's own output passes through here before every commit: a route that would
collide is refused, whichever algorithm produced it. `conflicting` finds them (a batch
asks it who is in an agent's way); `find_conflicts` says them in words. With the compiled
engine, its twin (`WindowArrays.first_conflict_of`) checks first and this walk only words
what it finds.
"""

from __future__ import annotations

from collections.abc import Iterator

from app.core.conflicts import lane_conflict, overlaps
from app.core.errors import format_span
from app.core.graph import WarehouseMap
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable

__all__ = ["Clash", "conflicting", "find_conflicts"]

#: (one of the route's windows, another holder's it meets, the rule: "node", "head-on" or
#: "overtaking").
Clash = tuple[NodeWindow, NodeWindow, str] | tuple[LaneWindow, LaneWindow, str]


def conflicting(table: ReservationTable, nodes: list[NodeWindow], lanes: list[LaneWindow],
                holder: str) -> Iterator[Clash]:
    """Every window of another holder that these windows meet (§4), node windows first."""
    for w in nodes:
        for other in table.node_blockers(w.node, w.start, w.end, exclude=holder):
            yield w, other, "node"
    for lw in lanes:
        for other_lane in table.lane_blockers(lw.lane, lw.start, lw.end, exclude=holder):
            rule = lane_conflict(lw.start, lw.end, lw.direction,
                                 other_lane.start, other_lane.end, other_lane.direction)
            if rule is not None:
                yield lw, other_lane, rule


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
    for mine, other, rule in conflicting(table, nodes, lanes, holder):
        if isinstance(mine, NodeWindow) and isinstance(other, NodeWindow):
            found.append(_node_words(wmap, mine, other))
        elif isinstance(mine, LaneWindow):
            arc = wmap.arcs[mine.arc]
            where = f"lane {wmap.node_ids[arc.tail]!r}–{wmap.node_ids[arc.head]!r}"
            if rule == "head-on":
                found.append(f"head-on conflict on {where} with {other.holder!r} "
                             f"at {format_span(mine.start, mine.end)}")
            else:
                found.append(f"overtaking on {where}: {other.holder!r} is passed at "
                             f"{format_span(mine.start, mine.end)}")
        if len(found) >= limit:
            break
    return found


def _node_words(wmap: WarehouseMap, w: NodeWindow, other: NodeWindow) -> str:
    if other.released and not overlaps(other.start, other.end, w.start, w.end):
        return (f"node {wmap.node_ids[w.node]!r}: {format_span(w.start, w.end)} would "
                f"come before {other.holder!r}'s step there "
                f"{format_span(other.start, other.end)}, which is released (the AGV may "
                "already be on its way) and not yet passed")
    return (f"node conflict at node {wmap.node_ids[w.node]!r}: "
            f"{format_span(w.start, w.end)} overlaps {other.holder!r}'s {other.kind} "
            f"window {format_span(other.lo, other.hi)}")
