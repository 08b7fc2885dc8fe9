"""A route's windows (§4) and the conflicts they would cause with what the table holds.

The planner's own output passes through here before every commit: a route that would
collide is refused, whichever algorithm produced it.
"""

from __future__ import annotations

import math

from app.core.graph import WarehouseMap
from app.core.kinematics import TIME_EPS, format_span
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable, overlaps
from app.core.route import Route

__all__ = ["find_conflicts", "route_windows"]


def route_windows(
    wmap: WarehouseMap, table: ReservationTable, route: Route
) -> tuple[list[NodeWindow], list[LaneWindow]]:
    """Node windows [atime − c, dtime + c] (the start's from where the AGV's previous window
    there began, or the start time itself; the goal's with no end) and lane windows [dtime(u), atime(v)] of a route, with new ids."""
    c = table.clearance
    nodes: list[NodeWindow] = []
    lanes: list[LaneWindow] = []
    last = len(route.steps) - 1
    for i, step in enumerate(route.steps):
        start = route.start_window_begin if i == 0 else step.atime - c
        end = math.inf if step.dtime is None else step.dtime + c
        nodes.append(NodeWindow(table.next_id(), "route", route.agv_id, step.node, start, end,
                                step.atime, step.dtime, step.tnode, i))
        if i < last:
            nxt = route.steps[i + 1]
            arc = wmap.arc_between(step.node, nxt.node)
            assert arc is not None and step.dtime is not None
            lanes.append(LaneWindow(table.next_id(), route.agv_id, arc.lane, arc.direction,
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
            found.append(
                f"node conflict at node {wmap.node_ids[w.node]!r}: "
                f"{format_span(w.start, w.end)} overlaps {other.holder!r}'s {other.kind} "
                f"window {format_span(other.start, other.end)}"
            )
            if len(found) >= limit:
                return found
    for lw in lanes:
        for other_lane in table.lane_blockers(lw.lane, lw.start, lw.end, exclude=holder):
            arc = wmap.arcs[lw.arc]
            where = f"lane {wmap.node_ids[arc.tail]!r}–{wmap.node_ids[arc.head]!r}"
            if other_lane.direction != lw.direction:
                if overlaps(other_lane.start, other_lane.end, lw.start, lw.end):
                    found.append(f"head-on conflict on {where} with {other_lane.holder!r} "
                                 f"at {format_span(lw.start, lw.end)}")
            elif (lw.start - other_lane.start) * (lw.end - other_lane.end) < 0 and (
                abs(lw.start - other_lane.start) > TIME_EPS
                and abs(lw.end - other_lane.end) > TIME_EPS
            ):
                found.append(f"overtaking on {where}: {other_lane.holder!r} is passed at "
                             f"{format_span(lw.start, lw.end)}")
            if len(found) >= limit:
                return found
    return found
