"""One map's live state: its routes, idle AGVs and holds, and the lock that makes
"plan, validate, commit" one critical section. Every mutation is all or nothing.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from app.core.budget import PlanningBudget
from app.core.errors import AgvBound, Conflict, InvalidRequest, LimitReached, NotFound
from app.core.events import EventLog
from app.core.graph import NodeId, WarehouseMap
from app.core.heuristics import HeuristicCache
from app.core.kinematics import TIME_EPS, VehicleProfile, format_span
from app.core.planner import plan_route
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import Route
from app.core.validation import route_windows

__all__ = ["UNSET", "Fleet", "IdleAgv"]


class _Unset:
    def __repr__(self) -> str:
        return "UNSET"


#: "Not given": a re-planned AGV's start heading then defaults to its arrival heading.
UNSET = _Unset()


@dataclass(slots=True)
class IdleAgv:
    agv_id: str
    node: int
    heading: float | None
    since: float | None  # None: all along
    window_id: str


class Fleet:
    """All the AGVs of one map. Methods take node ids as the client gives them."""

    def __init__(
        self,
        map_id: str,
        wmap: WarehouseMap,
        profile: VehicleProfile,
        cache: HeuristicCache,
        budget: PlanningBudget | None = None,
        max_agvs: int = 10_000,
        clock: Callable[[], float] = time.time,
        events_kept: int = 1000,
    ) -> None:
        self.map_id = map_id
        self.map = wmap
        self.profile = profile
        self.cache = cache
        self.budget = budget or PlanningBudget()
        self.max_agvs = max_agvs
        self.clock = clock
        self.table = ReservationTable(profile.clearance)
        self.routes: dict[str, Route] = {}
        self.idle: dict[str, IdleAgv] = {}
        self._progress: dict[str, int] = {}  # first step of the route still held
        self.events = EventLog(events_kept)
        self.lock = threading.RLock()

    # -- routes ----------------------------------------------------------------------------
    def plan(
        self,
        agv_id: str,
        start: NodeId,
        goal: NodeId,
        start_time: float | None = None,
        start_heading: str | float | _Unset | None = UNSET,
        algorithm: str = "sipp",
        heuristic: str = "exact",
        dry_run: bool = False,
    ) -> Route:
        """Plan (and unless `dry_run`, commit) a route; nothing is committed on error."""
        s, g = self.map.index(start), self.map.index(goal)
        with self.lock:
            t0 = self.clock() if start_time is None else float(start_time)
            heading = self._bound_start(agv_id, s, t0, start_heading)
            if self._is_new(agv_id) and len(self.routes) + len(self.idle) >= self.max_agvs:
                raise LimitReached(
                    f"this map already has {self.max_agvs} AGVs, the limit: remove one "
                    "(DELETE its route or the AGV) first"
                )
            route = plan_route(self.map, self.profile, self.table, self.cache, self.budget,
                               agv_id, s, g, t0, heading, algorithm, heuristic,
                               held_from=self._standing_since(agv_id))
            if not dry_run:
                self._commit(route)
            return route

    def _is_new(self, agv_id: str) -> bool:
        return agv_id not in self.routes and agv_id not in self.idle

    def _bound_start(
        self, agv_id: str, start: int, t0: float, heading: str | float | _Unset | None
    ) -> float | None:
        """Check that the AGV may start there and then; the heading it starts with."""
        old = self.routes.get(agv_id)
        idle = self.idle.get(agv_id)
        given = None if isinstance(heading, _Unset) else self.map.parse_heading(heading)
        if old is not None:
            goal = old.steps[-1]
            if start != goal.node or t0 < goal.atime - TIME_EPS:
                raise AgvBound(
                    f"AGV {agv_id!r} is bound to node {self.map.node_ids[goal.node]!r} from "
                    f"{goal.atime:.6g} s (the goal of its route): its next route must start "
                    "there, no earlier; or DELETE its route first"
                )
            return goal.heading_in if isinstance(heading, _Unset) else given
        if idle is not None:
            since = -math.inf if idle.since is None else idle.since
            if start != idle.node or t0 < since - TIME_EPS:
                raise AgvBound(
                    f"AGV {agv_id!r} stands idle at node {self.map.node_ids[idle.node]!r}"
                    + ("" if idle.since is None else f" since {idle.since:.6g} s")
                    + ": its route must start there; or DELETE the AGV first"
                )
            return idle.heading if isinstance(heading, _Unset) else given
        return given

    def _standing_window(self, agv_id: str) -> NodeWindow | None:
        """The window of the node the AGV stands at before its next route: its last goal's
        (parked) or its idle window; None if it holds none."""
        old = self.routes.get(agv_id)
        idle = self.idle.get(agv_id)
        window_id = (old.window_ids[len(old.steps) - 1] if old is not None
                     else idle.window_id if idle is not None else None)
        window = None if window_id is None else self.table.get(window_id)
        return window if isinstance(window, NodeWindow) else None

    def _standing_since(self, agv_id: str) -> float | None:
        window = self._standing_window(agv_id)
        return None if window is None else window.start

    def _commit(self, route: Route) -> None:
        agv = route.agv_id
        # An AGV standing at a node always holds it: the route's start window begins where
        # the standing window began (route.held_from), and that window ends there, i.e. it
        # is replaced whole.
        standing = self._standing_window(agv)
        if standing is not None:
            self.table.remove(standing.id)
        self.idle.pop(agv, None)
        nodes, lanes = route_windows(self.map, self.table, route)
        for node_window in nodes:
            self.table.add(node_window)
        for lane_window in lanes:
            self.table.add(lane_window)
        route.window_ids = [w.id for w in nodes] + [w.id for w in lanes]
        self.routes[agv] = route
        self._progress[agv] = 0
        self.events.append("route.committed", route)

    def release_route(self, agv_id: str) -> Route:
        """Cancel the AGV's route: every window it holds is released."""
        with self.lock:
            route = self.routes.pop(agv_id, None)
            if route is None:
                raise NotFound(f"AGV {agv_id!r} has no route on map {self.map_id!r}")
            self._progress.pop(agv_id, None)
            self._release_all(agv_id)
            self.events.append("route.released", route)
            return route

    def progress(self, agv_id: str, node: NodeId | None = None,
                 at_time: float | None = None) -> int:
        """The AGV reached `node` (or `at_time`) on its route: release what lies behind."""
        if (node is None) == (at_time is None):
            raise InvalidRequest("give exactly one of 'node' and 'time'")
        with self.lock:
            route = self.routes.get(agv_id)
            if route is None:
                raise NotFound(f"AGV {agv_id!r} has no route on map {self.map_id!r}")
            done = self._progress.get(agv_id, 0)
            if node is not None:
                index = self.map.index(node)
                reached = next((i for i in range(done, len(route.steps))
                                if route.steps[i].node == index), None)
                if reached is None:
                    raise InvalidRequest(
                        f"node {node!r} is not on the rest of AGV {agv_id!r}'s route"
                    )
                released = self._release_before(agv_id, route, reached)
                self._progress[agv_id] = reached
                payload: dict[str, object] = {"agv_id": agv_id, "node": node}
            else:
                assert at_time is not None
                ends = [w for w in self.table.holder_windows(agv_id)
                        if _of_a_route(w) and w.end <= at_time + TIME_EPS]
                for w in ends:
                    self.table.remove(w.id)
                released = len(ends)
                reached = next((i for i, s in enumerate(route.steps)
                                if s.dtime is None or s.dtime + self.profile.clearance
                                > at_time + TIME_EPS), len(route.steps) - 1)
                self._progress[agv_id] = max(done, reached)
                payload = {"agv_id": agv_id, "time": at_time}
            payload["released"] = released
            self.events.append("progress", payload)
            return released

    def _release_all(self, agv_id: str) -> None:
        """Release everything held under the AGV's id; holds placed under it say so."""
        for w in self.table.release_holder(agv_id):
            if isinstance(w, NodeWindow) and w.kind == "hold":
                self.events.append("hold.removed", w)

    def _release_before(self, agv_id: str, route: Route, step: int) -> int:
        current = set(route.window_ids)
        count = 0
        for w in self.table.holder_windows(agv_id):
            if not _of_a_route(w):
                continue  # a hold under the AGV's id stays until it is removed
            if w.id not in current or (w.step is not None and w.step < step):
                self.table.remove(w.id)
                count += 1
        return count

    # -- idle AGVs and holds ------------------------------------------------------------------
    def set_idle(self, agv_id: str, node: NodeId, heading: str | float | None = None,
                 since: float | None = None) -> IdleAgv:
        """The AGV stands at `node` from `since` (None: all along), holding it with no end.
        A route it had is cancelled first."""
        index = self.map.index(node)
        parsed = self.map.parse_heading(heading)
        start = -math.inf if since is None else float(since)
        with self.lock:
            blockers = self.table.node_blockers(index, start, math.inf, exclude=agv_id)
            if blockers:
                b = blockers[0]
                raise Conflict(
                    f"node {node!r} is held by {b.holder!r} ({b.kind} window "
                    f"{format_span(b.start, b.end)}): the AGV cannot stand there then"
                )
            if self._is_new(agv_id) and len(self.routes) + len(self.idle) >= self.max_agvs:
                raise LimitReached(f"this map already has {self.max_agvs} AGVs, the limit")
            if agv_id in self.routes:
                self.release_route(agv_id)
            self._release_all(agv_id)
            window = NodeWindow(self.table.next_id(), "idle", agv_id, index, start, math.inf)
            self.table.add(window)
            idle = IdleAgv(agv_id, index, parsed, since, window.id)
            self.idle[agv_id] = idle
            self.events.append("agv.idle", idle)
            return idle

    def remove_agv(self, agv_id: str) -> None:
        with self.lock:
            if agv_id not in self.routes and agv_id not in self.idle:
                raise NotFound(f"AGV {agv_id!r} is not on map {self.map_id!r}")
            self.routes.pop(agv_id, None)
            self._progress.pop(agv_id, None)
            self.idle.pop(agv_id, None)
            self._release_all(agv_id)
            self.events.append("agv.removed", {"agv_id": agv_id})

    def add_hold(self, holder: str, node: NodeId, start: float, end: float | None
                 ) -> NodeWindow:
        """Reserve exactly [start, end] (no clearance added) at a node for a holder."""
        index = self.map.index(node)
        stop = math.inf if end is None else float(end)
        if not math.isfinite(start) or stop <= start:
            raise InvalidRequest("a hold needs a finite start before its end")
        with self.lock:
            blockers = self.table.node_blockers(index, start, stop, exclude=holder)
            if blockers:
                b = blockers[0]
                raise Conflict(
                    f"node {node!r} is held by {b.holder!r} ({b.kind} window "
                    f"{format_span(b.start, b.end)}), which overlaps the hold"
                )
            window = NodeWindow(self.table.next_id(), "hold", holder, index, start, stop)
            self.table.add(window)
            self.events.append("hold.added", window)
            return window

    def remove_hold(self, window_id: str) -> NodeWindow:
        with self.lock:
            window = self.table.get(window_id)
            if not isinstance(window, NodeWindow):
                raise NotFound(f"no reservation {window_id!r} on map {self.map_id!r}")
            if window.kind != "hold":
                raise Conflict(
                    f"reservation {window_id!r} is a {window.kind} window: it goes with its "
                    "route or AGV (DELETE the route, or the AGV), not on its own"
                )
            self.table.remove(window_id)
            self.events.append("hold.removed", window)
            return window

    # -- queries -------------------------------------------------------------------------------
    def windows(self, node: NodeId | None = None, agv_id: str | None = None,
                start: float | None = None, end: float | None = None) -> list[NodeWindow]:
        index = None if node is None else self.map.index(node)
        with self.lock:
            found = list(self.table.node_windows(index, agv_id, start, end))
        found.sort(key=lambda w: (w.start, w.node, w.id))
        return found

    def prune(self, before: float) -> int:
        """Forget every window that ended before `before`."""
        with self.lock:
            return self.table.prune(before)


def _of_a_route(window: NodeWindow | LaneWindow) -> bool:
    return isinstance(window, LaneWindow) or window.kind == "route"
