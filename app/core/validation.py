"""A route's windows (§4) and the conflicts they would cause with what the table holds.

The planner's own output passes through here before every commit: a route that would
collide is refused, whichever algorithm produced it.
"""

from __future__ import annotations

from collections.abc import Callable

from app.core.conflicts import lane_conflict, overlaps
from app.core.errors import format_span
from app.core.execution import ExecutionModel
from app.core.graph import WarehouseMap
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import Route

__all__ = ["find_conflicts", "route_windows"]


def route_windows(
    wmap: WarehouseMap, model: ExecutionModel, route: Route, next_id: Callable[[], str]
) -> tuple[list[NodeWindow], list[LaneWindow]]:
    """A route's windows in its map's execution mode, with new ids from `next_id`:
    timetable, node windows [atime − c, dtime + c] (the start's from where the AGV's
    previous window there began, or the start time itself; the goal's with no end) and lane
    windows [dtime(u), atime(v)]; confirmed, node windows [commit, confirm] only (§7)."""
    nodes: list[NodeWindow] = []
    lanes: list[LaneWindow] = []
    spans = model.spans(wmap, route.steps, route.start_window_begin)
    last = len(route.steps) - 1
    for i, (step, (start, end)) in enumerate(zip(route.steps, spans, strict=True)):
        nodes.append(NodeWindow(next_id(), "route", route.agv_id, step.node, start, end,
                                step.atime, step.dtime, step.tnode, i))
    if not model.confirmed:
        for i, step in enumerate(route.steps[:last]):
            nxt = route.steps[i + 1]
            arc = wmap.arc_between(step.node, nxt.node)
            assert arc is not None and step.dtime is not None
            lanes.append(LaneWindow(next_id(), route.agv_id, arc.lane, arc.direction,
                                    arc.index, step.dtime, nxt.atime, i))
    return nodes, lanes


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
