"""The passing order of one map (planning model §7): release, re-timing, blocked routes.

At every node the windows of different holders are disjoint, so sorted by start they are
that node's passing order (lanes too, on timetable maps). A route's step is *released*
when the step before it is, it lies within the release horizon, and every window before
its own there is *passed*: a route window once its AGV reported the step that frees it
(it is then gone from the table), a hold or idle window once its end lies behind the
map's clock. Re-timing is a longest-path propagation over step events: a route whose
times moved pushes the windows after its own at each node, transitively, each to the
earliest time its order and the kinematics allow (`execution.retime_steps`).

The fleet calls `Dispatcher` under its lock after every change; nothing here locks.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, replace

from app.core.closures import CLOSED_DIRECTION, Closure, LanePart, order_part, traversals
from app.core.conflicts import TIME_EPS
from app.core.events import EventLog
from app.core.execution import ExecutionModel, StepBounds, backfill, retime_steps
from app.core.graph import WarehouseMap
from app.core.kinematics import VehicleProfile
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import Route, Step

__all__ = ["Dispatcher", "Wait"]

INF = math.inf


@dataclass(frozen=True, slots=True)
class Wait:
    """What a step waits for: another holder's window at a node (or lane)."""

    node: int | None
    lane: tuple[int, int] | None
    agv_id: str | None
    hold_id: str | None
    closure_id: str | None = None

    def public(self, wmap: WarehouseMap) -> dict[str, object]:
        out: dict[str, object] = {}
        if self.node is not None:
            out["node"] = wmap.node_ids[self.node]
        if self.lane is not None:
            out["lane"] = [wmap.node_ids[self.lane[0]], wmap.node_ids[self.lane[1]]]
        if self.agv_id is not None:
            out["agv_id"] = self.agv_id
        if self.hold_id is not None:
            out["hold_id"] = self.hold_id
        if self.closure_id is not None:
            out["closure_id"] = self.closure_id
        return out


def _order(window: NodeWindow | LaneWindow) -> float:
    assert window.order is not None  # the table places every window it holds
    return window.order


def _ordered(a: NodeWindow, b: NodeWindow) -> bool:
    """Whether `a` comes before `b` in their node's passing order: by the order they took
    when added, never by their current times (a re-timing may move a window past the next
    one before it pushes that one on) — except that an idle AGV standing on the node while
    the other window is open comes first, wherever it was added: it is there."""
    if a.holder == b.holder or a.kind == b.kind == "closure":
        return False  # two closures of a node both close it: neither waits for the other
    if a.kind == "idle" and a.start < b.end - TIME_EPS:
        return True
    if b.kind == "idle" and b.start < a.end - TIME_EPS:
        return False
    return _order(a) < _order(b)


def _wait_for(window: NodeWindow) -> Wait:
    if window.kind == "hold":
        return Wait(window.node, None, None, window.id)
    if window.kind == "closure":
        return Wait(window.node, None, None, None, window.holder)
    return Wait(window.node, None, window.holder, None)


@dataclass(frozen=True, slots=True)
class _Released:
    """What one release of a route read (`Dispatcher._unchanged`)."""

    route: Route
    steps: list[Step]
    window_ids: list[str]
    table: ReservationTable
    reported: int
    released_until: int
    blocked_from: int | None
    blocked_by: tuple[Wait, ...]
    vehicle: VehicleProfile | None
    clock: float
    nodes: tuple[int, ...]  # the nodes of the windows read, and their versions then
    node_versions: tuple[int, ...]
    lanes: tuple[int, ...]
    lane_versions: tuple[int, ...]


class Dispatcher:
    def __init__(self, wmap: WarehouseMap, model: ExecutionModel, table: ReservationTable,
                 routes: dict[str, Route], events: EventLog,
                 clock: Callable[[], float]) -> None:
        self.map = wmap
        self.model = model
        self.table = table
        self.routes = routes
        self.events = events
        self.clock = clock  # the map's clock (latest reported time)
        #: Models of the vehicle profiles other than the map's (mixed fleets), by profile.
        self.vehicle_models: dict[VehicleProfile, ExecutionModel] = {}
        #: Every direct hold by id (the fleet adds them): whether it is still pending.
        self.hold_pending: dict[str, bool] = {}
        #: The map's closures by id (the fleet's), and whether each is still pending.
        self.closures: dict[str, Closure] = {}
        self.closure_pending: dict[str, bool] = {}
        #: What each AGV's last release read (`_unchanged`).
        self._released: dict[str, _Released] = {}

    def forget_releases(self) -> None:
        """Forget what the releases read (`_unchanged`): the state they read was put back."""
        self._released.clear()

    def model_for(self, vehicle: VehicleProfile | None) -> ExecutionModel:
        """The execution model that times a vehicle of this profile (None: the map's)."""
        if vehicle is None or vehicle == self.model.profile:
            return self.model
        found = self.vehicle_models.get(vehicle)
        if found is None:
            found = self.vehicle_models[vehicle] = self.model.for_vehicle(vehicle)
        return found

    def model_of(self, route: Route) -> ExecutionModel:
        return self.model_for(route.vehicle)

    # -- the order at one node --------------------------------------------------------------
    def before(self, window: NodeWindow) -> list[NodeWindow]:
        """Windows of other holders ordered before this one at its node (`_ordered`)."""
        return [w for w in self.table.node_windows(node=window.node) if _ordered(w, window)]

    def after(self, window: NodeWindow) -> list[NodeWindow]:
        return [w for w in self.table.node_windows(node=window.node) if _ordered(window, w)]

    def passed(self, window: NodeWindow) -> bool:
        """Route windows leave the table once passed; holds and idle windows pass with
        the clock."""
        if window.kind == "route":
            return False
        return window.hi <= self.clock() + TIME_EPS

    def lanes_before(self, lane: LaneWindow) -> list[LaneWindow]:
        """Traversals of the lane the other way that started before this one."""
        assert lane.order is not None
        return [w for w in self.table.lane_windows_from(lane.lane, -INF, lane.holder)
                if w.direction not in (lane.direction, CLOSED_DIRECTION)
                and _order(w) < lane.order]

    # -- windows of a route -----------------------------------------------------------------
    def node_window(self, route: Route, k: int) -> NodeWindow | None:
        w = self.table.get(route.window_ids[k]) if k < len(route.steps) else None
        return w if isinstance(w, NodeWindow) else None

    def lane_window(self, route: Route, k: int) -> LaneWindow | None:
        """The lane window of the arc into step k (timetable maps)."""
        index = len(route.steps) + k - 1
        if k < 1 or index >= len(route.window_ids):
            return None
        w = self.table.get(route.window_ids[index])
        return w if isinstance(w, LaneWindow) else None

    # -- release ------------------------------------------------------------------------------
    def release(self, route: Route) -> bool:
        """Extend the route's released steps as far as the order and horizon allow;
        whether `released_until` grew."""
        if self._unchanged(route):
            return False
        steps = route.steps
        last = len(steps) - 1
        stops = [s.tnode for s in steps]
        model = self.model_of(route)
        limit = min(last, route.reported + model.release_horizon)
        while limit < last and not model.can_stop_at(self.map, steps, stops, limit):
            limit += 1  # the vehicle must be able to stop at its last released step
        # Confirmed maps reserve what they released, so it stays released; timetable maps
        # plan by the clock (v1) and may place a new window before a released step: there
        # the release is the order's view, computed afresh, and may shrink.
        k = max(route.released_until, route.reported) if self.model.confirmed else route.reported
        waits: list[Wait] = []
        nodes: list[int] = []  # what the walk read, for the memo
        lanes: list[int] = []
        # A route blocked by its own AGV's breakdown is still released by its order: the
        # AGV may drive on once it can (a progress report beyond the node ends the
        # breakdown), and every window ordered before its steps must still be passed.
        own = route.delay is not None and route.delay[1] == INF and \
            route.blocked_from == route.delay[0]
        while k < last:
            nxt = k + 1
            if route.blocked_from is not None and nxt > route.blocked_from and not own:
                waits = list(route.blocked_by)
                break
            w, lane = self.node_window(route, nxt), self.lane_window(route, nxt)
            if w is not None:
                nodes.append(w.node)
            if lane is not None:
                lanes.append(lane.lane)
            waits = self._waits_at(route, nxt, w, lane)
            if waits or nxt > limit:
                break
            k = nxt
        grew = k > route.released_until
        route.released_until = k
        if k >= 1 and route.released_at is None:
            route.released_at = max(self.clock(), route.start_time)
        route.waiting_for = [] if k == last else waits
        if self.model.confirmed:  # released steps are reserved: nothing new before them
            for i in range(k + 1):
                w = self.node_window(route, i)
                if w is not None and not w.released:
                    self.table.update(w.id, released=True)
        self._remember(route, nodes, lanes)
        return grew

    def _remember(self, route: Route, nodes: list[int], lanes: list[int]) -> None:
        """Note what this release read (release_all runs after every change, over every
        route: one whose reads did not change is skipped, at the cost of a version check
        per step it walked). Not while there are closures: what a lane part keeps a
        route waiting for is read outside the table (a confirmed map's route has no lane
        window there), so no version would tell when the part is gone."""
        if self.closures:
            self._released.pop(route.agv_id, None)
            return
        # Every node and lane read held a window then: each has a version.
        node_version, lane_version = self.table.node_version, self.table.lane_version
        self._released[route.agv_id] = _Released(
            route, route.steps, route.window_ids, self.table, route.reported,
            route.released_until, route.blocked_from, route.blocked_by, route.vehicle,
            self.clock(), tuple(nodes), tuple(map(node_version.__getitem__, nodes)),
            tuple(lanes), tuple(map(lane_version.__getitem__, lanes)))

    def _unchanged(self, route: Route) -> bool:
        """Whether releasing the route again would read exactly what its last release read
        (and so change nothing): the same route, steps, windows, progress and clock, and
        no window added, removed or changed at the nodes and lanes its walk looked at.
        Closures are read outside the table: while there are any, every release walks
        (and none is remembered, `_remember`)."""
        seen = self._released.get(route.agv_id)
        if seen is None or self.closures or not (
                seen.route is route and seen.steps is route.steps
                and seen.window_ids is route.window_ids and seen.table is self.table
                and seen.reported == route.reported
                and seen.released_until == route.released_until
                and seen.blocked_from == route.blocked_from
                and seen.blocked_by == route.blocked_by and seen.vehicle == route.vehicle
                and seen.clock == self.clock()):
            return False
        node_version, lane_version = self.table.node_version, self.table.lane_version
        return tuple(map(node_version.__getitem__, seen.nodes)) == seen.node_versions and \
            tuple(map(lane_version.__getitem__, seen.lanes)) == seen.lane_versions

    def waits_of(self, route: Route, k: int) -> list[Wait]:
        """The unpassed windows before the route's step k."""
        return self._waits_at(route, k, self.node_window(route, k), self.lane_window(route, k))

    def _waits_at(self, route: Route, k: int, w: NodeWindow | None,
                  lane: LaneWindow | None) -> list[Wait]:
        out: list[Wait] = []
        if w is not None:
            out += [_wait_for(b) for b in self.before(w) if not self.passed(b)]
        if lane is not None:
            arc = self.map.arcs[lane.arc]
            out += [Wait(None, (arc.tail, arc.head), b.holder, None)
                    for b in self.lanes_before(lane)]
        out += [Wait(None, part.ends, None, None, c.id)
                for c, part in self.lane_closures_before(route, k)]
        return out

    # -- closures ---------------------------------------------------------------------------
    def lane_closures_before(self, route: Route, k: int) -> list[tuple[Closure, LanePart]]:
        """The unpassed lane parts of closures ordered before the route's arc into step k
        (closures.py: a part keeps the traversals before it; every other comes after)."""
        arc = route.steps[k].arc_in if self.closures and k >= 1 else None
        if arc is None:
            return []
        lane = self.map.arcs[arc].lane
        clock = self.clock()
        return [(c, part) for c in self.closures.values() if not c.passed(clock)
                for part in c.lanes
                if part.lane == lane and (route.agv_id, route.order_id, k) not in part.before]

    def closure_waits(self, closure: Closure) -> list[Wait]:
        """What a closure's parts wait for: the unpassed windows (traversals) before them;
        empty once it is in force."""
        out: list[Wait] = []
        for window_id in closure.nodes.values():
            w = self.table.get(window_id)
            if isinstance(w, NodeWindow):
                out += [_wait_for(b) for b in self.before(w) if not self.passed(b)]
        for part in closure.lanes:
            out += [Wait(None, part.ends, route.agv_id, None)
                    for route, _ in self._still_before(part)]
        return out

    def _still_before(self, part: LanePart) -> list[tuple[Route, int]]:
        """The traversals ordered before a lane part that are not passed yet (route, the
        step the arc enters), by AGV; entries of routes gone or replaced are skipped."""
        out: list[tuple[Route, int]] = []
        for agv, order_id, k in sorted(part.before):
            route = self.routes.get(agv)
            if route is not None and route.order_id == order_id and \
                    route.reported < k < len(route.steps):
                out.append((route, k))
        return out

    def order_lane_parts(self, route: Route, from_step: int = 0) -> None:
        """Place the route's traversals (from `from_step` on) in the order of every lane
        part of a closure on their lanes."""
        for closure in self.closures.values():
            for part in closure.lanes:
                w = self.table.get(part.window_id)
                start = closure.start if w is None else w.start
                order_part(part, route, traversals(self.map, route, part.lane), start,
                           from_step)

    def settle_lanes(self, closure: Closure) -> None:
        """A lane part holds from when the traversals before it have arrived (as a pending
        node part starts when the windows before it are passed)."""
        for part in closure.lanes:
            w = self.table.get(part.window_id)
            if w is None:
                continue  # pruned
            bound = max((route.steps[k].atime for route, k in self._still_before(part)),
                        default=-INF)
            if w.start + TIME_EPS < bound:
                self.table.update(w.id, start=min(bound, w.end))

    def hold_waits(self, hold: NodeWindow) -> list[Wait]:
        """What a hold waits for before it comes into force: the unpassed windows before it
        (empty: it is active)."""
        return [_wait_for(b) for b in self.before(hold) if not self.passed(b)]

    def release_all(self) -> None:
        for agv in [a for a in self._released if a not in self.routes]:
            del self._released[agv]  # gone: forget what its releases read
        for route in self.routes.values():
            if self.release(route):
                self.events.append("route.advanced", {
                    "agv_id": route.agv_id, "released_until": route.released_until,
                    "waiting_for": [w.public(self.map) for w in route.waiting_for]})
        # The holds only, not every window of the table (this runs after every report).
        for hold_id, was in list(self.hold_pending.items()):
            w = self.table.get(hold_id)
            if not isinstance(w, NodeWindow):  # gone with its holder, or pruned
                del self.hold_pending[hold_id]
                continue
            pending = bool(self.hold_waits(w))
            self.hold_pending[hold_id] = pending
            if was and not pending:
                self.events.append("hold.active", replace(w))
        for closure_id, closure in self.closures.items():
            self.settle_lanes(closure)
            pending = bool(self.closure_waits(closure))
            was = self.closure_pending.get(closure_id, pending)
            self.closure_pending[closure_id] = pending
            if was and not pending:
                self.events.append("closure.active", closure.copy())

    # -- re-timing ----------------------------------------------------------------------------
    def bounds(self, route: Route) -> tuple[StepBounds, dict[int, Wait]]:
        """Lower bounds from the windows before each remaining step; who sets each."""
        window_after: dict[int, float] = {}
        lane_after: dict[int, float] = {}
        by: dict[int, Wait] = {}
        for k in range(route.reported + 1, len(route.steps)):
            w = self.node_window(route, k)
            if w is not None:
                for b in self.before(w):
                    if b.hi > window_after.get(k, -INF):
                        window_after[k] = b.hi
                        by[k] = _wait_for(b)
            lane = self.lane_window(route, k)
            if lane is not None:
                for lb in self.lanes_before(lane):
                    if lb.end > lane_after.get(k, -INF):
                        lane_after[k] = lb.end
            for c, part in self.lane_closures_before(route, k):
                if c.end > lane_after.get(k, -INF):
                    lane_after[k] = c.end
                    by[k] = Wait(None, part.ends, None, None, c.id)
        leave_after: dict[int, float] = {}
        if route.delay is not None and route.delay[0] >= route.reported:
            leave_after[route.delay[0]] = route.delay[1]
        return StepBounds(window_after, lane_after, leave_after), by

    def retime(self, route: Route, report: tuple[float, int] | None = None) -> bool:
        """Re-time one route from its last reported step; whether anything changed.
        `report`: that step was just reported, reached at this time, the step reported
        before it being this one; the steps between are then the past the report proves
        (`execution.backfill`)."""
        bounds, by = self.bounds(route)
        r = route.reported
        arrival = route.steps[r].atime if report is None else report[0]
        model = self.model_of(route)
        result = retime_steps(model, self.map, route.steps, route.start_heading,
                              route.start_window_begin, r, arrival, bounds)
        if report is not None:
            result.steps = backfill(model, self.map, result.steps, route.start_heading,
                                    report[1], r)
        blocked_from = None if result.blocked is None else result.blocked[1]
        blocked_by: tuple[Wait, ...] = ()
        if result.blocked is not None:
            step = result.blocked[0]
            if route.delay is not None and route.delay[1] == INF and step == route.delay[0] + 1:
                blocked_by = (Wait(route.steps[route.delay[0]].node, None, route.agv_id,
                                   None),)
            elif step in by:
                blocked_by = (by[step],)
        changed = result.steps != route.steps or blocked_from != route.blocked_from
        if not changed:
            return False
        became_blocked = blocked_from is not None and route.blocked_from is None
        route.steps = result.steps
        route.blocked_from = blocked_from
        route.blocked_by = blocked_by
        route.blocked = None if result.blocked is None else result.blocked[0]
        self.rewrite_windows(route)
        if became_blocked:
            self.events.append("route.blocked", route.snapshot())
        return True

    def rewrite_windows(self, route: Route) -> None:
        spans = self.model_of(route).spans(self.map, route.steps, route.start_window_begin)
        for k, step in enumerate(route.steps):
            w = self.node_window(route, k)
            if w is None:
                continue
            start, end = spans[k]
            blocked = route.blocked_from is not None and k >= route.blocked_from
            if (w.start, w.end, w.atime, w.dtime, w.tnode, w.blocked) != (
                    start, end, step.atime, step.dtime, step.tnode, blocked):
                self.table.update(w.id, start=start, end=end, atime=step.atime,
                                  dtime=step.dtime, tnode=step.tnode, blocked=blocked)
            lane = self.lane_window(route, k)
            prev = route.steps[k - 1] if k else None
            if lane is not None and prev is not None and prev.dtime is not None and (
                    lane.start, lane.end) != (prev.dtime, step.atime):
                self.table.update(lane.id, start=prev.dtime, end=step.atime)

    def propagate(self, seeds: Iterable[str],
                  reports: Mapping[str, tuple[float, int]] | None = None) -> list[str]:
        """Re-time the seed routes (`reports`: per AGV just reported, its arrival and the
        step reported before: see `retime`), then every route (and pending hold) ordered
        after a window that moved — in the past a report proves too —, transitively.
        Returns the AGVs whose timetables changed."""
        pending = dict(reports or {})
        queue = deque(seeds)
        queued = set(queue)
        changed: list[str] = []
        rounds = 0
        cap = 50 * (len(self.routes) + 10)
        while queue:
            rounds += 1
            if rounds > cap:  # pragma: no cover - the order of step events has no cycle
                raise AssertionError("re-timing did not settle")
            agv = queue.popleft()
            queued.discard(agv)
            route = self.routes.get(agv)
            if route is None:
                continue
            before = self.spans_of(route)
            if not self.retime(route, pending.pop(agv, None)):
                continue
            if agv not in changed:
                changed.append(agv)
            for nxt in self.pushed_by(route, before):
                if nxt not in queued:
                    queue.append(nxt)
                    queued.add(nxt)
            for k in range(1, len(route.steps)):
                lane = self.lane_window(route, k)
                if lane is None:
                    continue
                for other in self.table.lane_windows_from(lane.lane, lane.start, agv):
                    if other.direction != lane.direction and other.holder not in queued:
                        queue.append(other.holder)
                        queued.add(other.holder)
        return changed

    def spans_of(self, route: Route) -> dict[int, tuple[float, float]]:
        """Where the route's node windows are now, by step (to see which ones move)."""
        return {k: (w.start, w.hi) for k in range(len(route.steps))
                if (w := self.node_window(route, k)) is not None}

    def pushed_by(self, route: Route, before: Mapping[int, tuple[float, float]]) -> list[str]:
        """The holders after the route's windows that moved since `before` (pending holds
        move along at once)."""
        out: list[str] = []
        for k, span in before.items():
            w = self.node_window(route, k)
            if w is not None and (w.start, w.hi) != span:
                out += [a for a in self._pushed(w) if a not in out]
        return out

    def _pushed(self, window: NodeWindow) -> list[str]:
        """The holders after this window at its node; pending holds move along (keeping
        their length) and pass the push on."""
        out: list[str] = []
        stack = [window]
        while stack:
            w = stack.pop()
            for nxt in self.after(w):
                if nxt.kind == "route":
                    out.append(nxt.holder)
                elif nxt.kind in ("hold", "closure") and self.settle(nxt):
                    stack.append(nxt)
        return out

    def settle(self, window: NodeWindow) -> bool:
        """A pending hold or closure part starts once the windows before it are passed:
        move it there (a hold keeps its length, a closure its end); whether it moved.
        Behind a window with no end (a breakdown) it has no known start: it stays where
        it is, pending, until that window gets times again."""
        bound = max((b.hi for b in self.before(window) if not self.passed(b)), default=-INF)
        if not window.start + TIME_EPS < bound < INF:
            return False
        if window.kind == "hold":
            self.table.update(window.id, start=bound, end=bound + window.end - window.start)
        else:
            self.table.update(window.id, start=min(bound, window.end))
        return True
