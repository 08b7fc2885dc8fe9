"""The fleet's closures (closures.py has the model): close nodes and lanes, reopen them.

A mixin of `Fleet` (fleet.py), kept apart so that each file stays readable; it uses the
fleet's lock, table, dispatcher and journal like the fleet's other changes, and like them
is all or nothing: the state before a closure is kept, and put back if any part of it
fails (a re-plan that finds no route), with the events it would have sent held back.
"""

from __future__ import annotations

import math
import threading
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any

from app.core.closures import (
    CLOSED_DIRECTION,
    Closure,
    LanePart,
    order_part,
    traversal_span,
    traversals,
)
from app.core.conflicts import TIME_EPS, overlaps
from app.core.dispatch import Dispatcher
from app.core.errors import (
    ClosureRefused,
    Conflict,
    CoreError,
    InvalidRequest,
    NotFound,
    format_time,
)
from app.core.events import EventLog
from app.core.graph import Arc, NodeId, WarehouseMap
from app.core.journal import route_record
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import Route

__all__ = ["FleetClosures"]


class FleetClosures:
    # Provided by Fleet.
    map_id: str
    map: WarehouseMap
    table: ReservationTable
    routes: dict[str, Route]
    closures: dict[str, Closure]
    next_closure: int
    events: EventLog
    dispatch: Dispatcher
    _lock: threading.RLock

    if TYPE_CHECKING:
        def _record(self, op: str, **args: Any) -> None: ...
        def _changing(self) -> AbstractContextManager[None]: ...
        def _announce(self, retimed: list[str], skip: str | None = None) -> None: ...
        def _replan_route(self, agv_id: str) -> tuple[Route, Any]: ...
        def _recommit_replan(self, route: Route) -> None: ...

    def add_closure(self, nodes: list[NodeId], lanes: list[tuple[NodeId, NodeId]],
                    start: float, end: float | None, reason: str = "",
                    replan: bool = False, replanned: list[Route] | None = None) -> Closure:
        """Close `nodes` and `lanes` from `start` until `end` (None: until reopened).
        Each part takes its place in its node's (lane's) passing order; what meets it
        unreleased is re-timed after it. `replan`: every affected route is re-planned
        around it from its last released step, all of them or the closure is refused
        (`ClosureRefused`). `replanned`: those routes as they were answered (a replay)."""
        stop = math.inf if end is None else float(end)
        start = float(start)
        if not math.isfinite(start) or stop <= start:
            raise InvalidRequest("a closure needs a finite start before its end")
        node_parts = list(dict.fromkeys(self.map.index(n) for n in nodes))
        lane_parts = self._lanes_named(lanes)
        if not node_parts and not lane_parts:
            raise InvalidRequest("a closure needs at least one node or lane")
        with self._changing():  # all or nothing: a refused re-plan takes the closure back
            closure = self._place_closure(node_parts, lane_parts, start, stop, reason)
            records = self._replan_around(closure, replan, replanned)
            self.dispatch.release_all()
            self._record("closure.add", nodes=list(nodes), lanes=[list(lane) for lane in lanes],
                         start=start, end=end, reason=reason, replanned=records)
            return closure.view(self.dispatch.closure_waits(closure))

    def _lanes_named(self, lanes: list[tuple[NodeId, NodeId]]
                     ) -> list[tuple[Arc, tuple[int, int]]]:
        out: list[tuple[Arc, tuple[int, int]]] = []
        for a, b in lanes:
            ia, ib = self.map.index(a), self.map.index(b)
            arc = self.map.arc_between(ia, ib) or self.map.arc_between(ib, ia)
            if arc is None:
                raise InvalidRequest(f"there is no lane between nodes {a!r} and {b!r}")
            if all(arc.lane != other.lane for other, _ in out):
                out.append((arc, (ia, ib)))
        return out

    def _place_closure(self, nodes: list[int], lanes: list[tuple[Arc, tuple[int, int]]],
                       start: float, stop: float, reason: str) -> Closure:
        self.next_closure += 1
        closure = Closure(f"c-{self.next_closure}", {}, [], start, stop, reason)
        closure.affected = self._meeting(nodes, [arc.lane for arc, _ in lanes], start, stop)
        seeds: set[str] = set()
        for node in nodes:
            self._check_nobody_stands(node, start, stop)
            window = NodeWindow(self.table.next_id(), "closure", closure.id, node, start, stop)
            window.order = self.table.order_after(node, self._closure_place(node, start))
            self.table.add(window)
            closure.nodes[node] = window.id
            self.dispatch.settle(window)
            seeds |= {w.holder for w in self.dispatch.after(window) if w.kind == "route"}
        for arc, ends in lanes:
            lane_window = LaneWindow(self.table.next_id(), closure.id, arc.lane,
                                     CLOSED_DIRECTION, arc.index, start, stop, -1)
            self.table.add(lane_window)
            # Traversals of an AGV's earlier route still to come (a timetable map commits
            # its next route before it has driven this one): the part holds after them.
            # They are in no route's order any more (`order_part`), so this is their place.
            behind = max((w.end for w in self.table.lane_windows_from(arc.lane, start,
                                                                      closure.id)
                          if self._of_an_earlier_route(w)), default=-math.inf)
            if start + TIME_EPS < behind:
                self.table.update(lane_window.id, start=min(behind, stop))
            part = LanePart(arc.lane, ends, lane_window.id)
            closure.lanes.append(part)
            for route in self.routes.values():
                ks = traversals(self.map, route, arc.lane)
                order_part(part, route, ks, start, 0)
                if any(k > route.reported and (route.agv_id, route.order_id, k)
                       not in part.before for k in ks):
                    seeds.add(route.agv_id)
        self.closures[closure.id] = closure
        self.dispatch.settle_lanes(closure)
        waits = self.dispatch.closure_waits(closure)
        self.dispatch.closure_pending[closure.id] = bool(waits)
        self.events.append("closure.added", closure.view(waits))
        self._announce(self.dispatch.propagate(sorted(seeds)))
        return closure

    def _check_nobody_stands(self, node: int, start: float, stop: float) -> None:
        """A closure never lands on a vehicle: a node part waits for what passes first,
        but not for a window with no end there (an AGV standing idle or parked at its
        goal, broken down, an open-ended hold) — it would wait for ever."""
        for w in self.table.node_windows(node=node):
            if w.kind != "closure" and w.hi == math.inf and overlaps(w.start, w.hi, start,
                                                                      stop) and (
                    w.kind != "route" or self._released(w)):
                what = {"idle": "stands idle there", "hold": "holds it with no end"}.get(
                    w.kind, "stands there with no end (at its goal, or broken down)")
                raise Conflict(
                    f"node {self.map.node_ids[node]!r} cannot be closed from "
                    f"{format_time(start)}: {w.holder!r} {what} — move or remove it first, or "
                    "close the node from when it has left")

    def _closure_place(self, node: int, start: float) -> float:
        """Where a closure part goes in the node's order: after the windows that are over
        before it starts, the released and unpassed steps (a vehicle may be on its way),
        and whoever stands or holds there already; the order number of the last of them
        (−∞: first)."""
        last = -math.inf
        for w in self.table.node_windows(node=node):
            if w.kind == "closure":
                continue  # another closure of the node: unordered (dispatch._ordered)
            if w.hi <= start + TIME_EPS or w.kind != "route" or self._released(w) \
                    or self._of_an_earlier_route(w):
                assert w.order is not None
                last = max(last, w.order)
        return last

    def _of_an_earlier_route(self, window: NodeWindow | LaneWindow) -> bool:
        """A route window its holder's current route does not hold (timetable maps: the
        AGV's previous route, committed and not yet driven to its end)."""
        if window.kind != "route" if isinstance(window, NodeWindow) \
                else window.direction == CLOSED_DIRECTION:
            return False  # not a route's (another closure's lane part, an idle AGV, a hold)
        route = self.routes.get(window.holder)
        return route is None or window.id not in route.window_ids

    def _released(self, window: NodeWindow) -> bool:
        route = self.routes.get(window.holder)
        return route is not None and window.step is not None and \
            window.step <= route.released_until

    def _meeting(self, nodes: list[int], lanes: list[int], start: float, stop: float
                 ) -> list[str]:
        """The AGVs whose windows (routes and idle AGVs) or remaining traversals meet the
        closure's span."""
        found: set[str] = set()
        for node in nodes:
            found |= {w.holder for w in self.table.node_windows(node=node)
                      if w.kind in ("route", "idle") and overlaps(w.start, w.hi, start, stop)}
        for route in self.routes.values():
            for lane in lanes:
                if any(overlaps(*traversal_span(route, k), start, stop)
                       for k in traversals(self.map, route, lane) if k > route.reported):
                    found.add(route.agv_id)
        return sorted(found)

    def _replan_around(self, closure: Closure, replan: bool,
                       replanned: list[Route] | None) -> list[list[Any]]:
        """Re-plan the affected routes that can still change (`replan`), or commit the
        ones a replay brings; the journal's records of them."""
        if replanned is not None:
            for route in replanned:
                self._recommit_replan(route)
            closure.replanned = [r.agv_id for r in replanned]
            return [[r.agv_id, route_record(r)] for r in replanned]
        if not replan:
            return []
        records: list[list[Any]] = []
        failed: list[tuple[str, str]] = []
        for agv in closure.affected:
            current = self.routes.get(agv)
            if current is None or current.released_until >= len(current.steps) - 1:
                continue  # idle, or released to its goal: nothing left to change
            try:
                _, record = self._replan_route(agv)
            except CoreError as exc:
                failed.append((agv, exc.detail))
                continue
            records.append([agv, record])
        if failed:
            raise ClosureRefused(
                "the closure is refused: these routes cannot be re-planned around it — "
                + "; ".join(f"{agv!r}: {why}" for agv, why in failed)
                + ". Nothing changed; close it without 'replan' (the routes wait for it or "
                "are blocked), or later", [agv for agv, _ in failed])
        closure.replanned = [agv for agv, _ in records]
        return records

    def remove_closure(self, closure_id: str) -> Closure:
        """Reopen: the closure's parts go; what waited behind them goes on."""
        with self._changing():
            closure = self.closures.get(closure_id)
            if closure is None:
                raise NotFound(f"no closure {closure_id!r} on map {self.map_id!r}")
            seeds: set[str] = set()
            for window_id in closure.nodes.values():
                w = self.table.get(window_id)
                if isinstance(w, NodeWindow):
                    seeds |= {x.holder for x in self.dispatch.after(w) if x.kind == "route"}
                    self.table.remove(window_id)
            for part in closure.lanes:
                if self.table.get(part.window_id) is not None:
                    self.table.remove(part.window_id)
                seeds |= {r.agv_id for r in self.routes.values()
                          if traversals(self.map, r, part.lane)}
            del self.closures[closure_id]
            self.dispatch.closure_pending.pop(closure_id, None)
            self.events.append("closure.removed", closure.copy())  # no longer waits
            self._announce(self.dispatch.propagate(sorted(seeds)))
            self.dispatch.release_all()
            self._record("closure.remove", id=closure_id)
            return closure.copy()

    # -- queries ------------------------------------------------------------------------
    def all_closures(self) -> list[Closure]:
        """Every closure (views: with what each waits for), by id."""
        with self._lock:
            return [c.view(self.dispatch.closure_waits(c)) for c in self.closures.values()]

    def closure(self, closure_id: str) -> Closure:
        with self._lock:
            closure = self.closures.get(closure_id)
            if closure is None:
                raise NotFound(f"no closure {closure_id!r} on map {self.map_id!r}")
            return closure.view(self.dispatch.closure_waits(closure))
