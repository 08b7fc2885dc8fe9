"""One map's live state: its routes, idle AGVs and holds, and the lock that makes
"plan, validate, commit" one critical section. Every mutation is all or nothing.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
import zlib
from collections.abc import Callable, Iterator
from dataclasses import asdict, astuple, dataclass, replace
from typing import Any, TypeVar

from app.core import batch
from app.core.checkpoint import Checkpoint
from app.core.closures import Closure
from app.core.conflicts import TIME_EPS
from app.core.dispatch import Dispatcher, Wait
from app.core.engine import PlanningEngine
from app.core.environment import PlanRequest
from app.core.errors import (
    AgvBound,
    Conflict,
    InvalidProfile,
    InvalidRequest,
    LimitReached,
    NoRoute,
    NotFound,
    PlanningBudgetExceeded,
    RouteRejected,
    format_span,
    format_time,
)
from app.core.events import EventLog
from app.core.execution import ExecutionModel, StepBounds, WindowColumns, retime_steps
from app.core.fleet_closures import FleetClosures
from app.core.graph import NodeId, WarehouseMap
from app.core.heuristics import HeuristicCache
from app.core.journal import NO_JOURNAL, Journal, route_from_record, route_record
from app.core.kinematics import VehicleProfile
from app.core.make_way import MakeWayPlan, MakeWayPolicy, Standing, plan_make_way
from app.core.native_arrays import map_arrays
from app.core.planner import PlannedRoute, plan_route
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import Route, Step
from app.core.search_stats import PlanningBudget
from app.core.vda_link import VdaLink

__all__ = ["OPTIMISTIC_TRIES", "UNSET", "Fleet", "IdleAgv", "OrderUpdate", "Planned",
           "Report"]

_A = TypeVar("_A")
_B = TypeVar("_B")
_C = TypeVar("_C")

#: Searches outside the map's lock before one runs under it.
OPTIMISTIC_TRIES = 3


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


@dataclass(frozen=True, slots=True)
class OrderUpdate:
    """One VDA 5050 order update of a route: its id, first step (the stitching node) and
    last released step."""

    route: Route
    update_id: int
    first: int
    released: int


@dataclass(frozen=True, slots=True)
class Planned:
    """A route request's answer: the route, and the make-way routes committed with it (in
    commit order; make_way.py)."""

    route: Route
    made_way: list[Route]


@dataclass(slots=True)
class Report:
    """What a progress or delay report did."""

    agv_id: str
    node: int | None
    time: float | None
    late: float
    released: int
    retimed: list[str]
    route: Route


class Fleet(FleetClosures):
    """All the AGVs of one map. Methods take node ids as the client gives them (closures:
    fleet_closures.py)."""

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
        execution: ExecutionModel | None = None,
        stations: tuple[int, ...] = (),
        journal: Journal = NO_JOURNAL,
        make_way: MakeWayPolicy | None = None,
        engine: PlanningEngine | None = None,
    ) -> None:
        self.map_id = map_id
        #: Which search plans its requests (the registry's; default: native where built).
        self.engine = engine or PlanningEngine.default()
        #: Nodes whose exact heuristic tables were built at registration (kept warm).
        self.stations = stations
        self.map = wmap
        self.profile = profile
        self.cache = cache
        self.budget = budget or PlanningBudget()
        self.max_agvs = max_agvs
        self.clock = clock
        self.execution = execution or ExecutionModel.build("timetable", profile)
        self.table = ReservationTable(self.execution.planning_clearance(wmap))
        self.routes: dict[str, Route] = {}
        self.idle: dict[str, IdleAgv] = {}
        self.closures: dict[str, Closure] = {}
        self.next_closure = 0  # closures made so far (their ids: c-1, c-2, ...)
        #: AGVs with a vehicle profile of their own (mixed fleets).
        self.vehicles: dict[str, VehicleProfile] = {}
        #: What idle AGVs do when a route needs their node (make_way.py), and which AGVs
        #: may be moved (the AGV field `movable`).
        self.make_way = make_way or MakeWayPolicy()
        self.movable: set[str] = set()
        #: AGVs bound to a VDA 5050 vehicle (vda_link.py), and the order rejections the
        #: bridge reported for them (for metrics).
        self.links: dict[str, VdaLink] = {}
        self.order_rejections = 0
        #: The heading (radians, as the vehicle reports it) of each AGV's last report that
        #: gave one.
        self.reported_heading: dict[str, float] = {}
        #: The map's clock: the latest time a report or heartbeat carried (never goes back).
        self.map_time = -math.inf
        self.events = EventLog(events_kept)
        self._lock = threading.RLock()  # private: readers get snapshots
        #: Where every change is recorded before it is answered (durability).
        self.journal = journal
        #: Routes re-timed since the fleet was made (for metrics).
        self.retimings = 0
        #: Changes so far: a search planned outside the lock commits only if it is the same.
        self._version = 0
        #: The change being made (`_changing`), to put back if it fails.
        self._checkpoint: Checkpoint | None = None
        self.dispatch = Dispatcher(wmap, self.execution, self.table, self.routes,
                                   self.events, lambda: self.map_time)
        self.dispatch.closures = self.closures
        if self.engine.native_heuristics:
            # The engine's arrays of the map (its exact heuristic's graphs too) now, when
            # the map is registered, not inside its first route request (17 ms on a
            # 10k-cell map).
            map_arrays(wmap, profile)

    @property
    def confirmed(self) -> bool:
        return self.execution.confirmed

    # -- routes ----------------------------------------------------------------------------
    def request_route(
        self,
        agv_id: str,
        start: NodeId,
        goal: NodeId,
        start_time: float | None = None,
        start_heading: str | float | _Unset | None = UNSET,
        algorithm: str = "sipp",
        heuristic: str = "exact",
        dry_run: bool = False,
        replan: bool = False,
        vehicle: VehicleProfile | None = None,
    ) -> Planned:
        """`plan`, and on a map whose idle AGVs make way, the movable idle AGVs in the
        request's way moved with it, all or nothing (make_way.py): the answer lists the
        make-way routes committed (or, dry, that would be)."""
        if replan or not self.make_way.on or algorithm != "sipp":
            return Planned(self.plan(agv_id, start, goal, start_time, start_heading,
                                     algorithm, heuristic, dry_run, replan, vehicle), [])
        if vehicle is not None:
            self._check_vehicle(vehicle)
        s, g = self.map.index(start), self.map.index(goal)
        t0 = self.clock() if start_time is None else float(start_time)
        # One change throughout: the make-way routes and the request.
        with self._changing():
            request = self._plan_request(agv_id, s, g, t0, start_heading, algorithm,
                                         heuristic, vehicle)
            try:
                direct: PlannedRoute | None = plan_route(request, self.cache, self.budget)
                refusal: NoRoute | None = None
            except NoRoute as exc:
                direct, refusal = None, exc
            found = plan_make_way(request, direct, self._movable_standing(), self.make_way,
                                  self.dispatch, self._make_way_request, self.cache,
                                  self.budget, max(self.map_time, t0))
            if found is not None:
                return self._finish_make_way(found, dry_run)
            if direct is None:
                assert refusal is not None
                raise refusal
            return Planned(self._finish(direct, dry_run), [])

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
        replan: bool = False,
        vehicle: VehicleProfile | None = None,
    ) -> Route:
        """Plan (and unless `dry_run`, commit) a route; nothing is committed on error.
        `replan`: the AGV's route in progress goes on from its last released step.
        `vehicle`: the AGV's own profile from now on (mixed fleets; else the one it has,
        or the map's)."""
        if vehicle is not None:
            self._check_vehicle(vehicle)
        s, g = self.map.index(start), self.map.index(goal)
        t0 = self.clock() if start_time is None else float(start_time)
        if replan:
            with self._changing():
                route, record = self._replan(agv_id, s, g, start_heading, algorithm,
                                             heuristic, dry_run)
                if record is not None:
                    self._record("route.replan", agv=agv_id, route=record)
                return route.snapshot()
        # The compiled search plans outside the lock, against the table as it is then
        # (its window arrays cannot change under it), and commits only if nothing changed
        # meanwhile; else it plans again, the last time under the lock: a stream of
        # changes cannot starve it. The Python search (the reference) plans under the lock.
        tries = OPTIMISTIC_TRIES if algorithm == "sipp" and self.engine.plans_outside_lock \
            else 0
        return self._optimistically(
            tries,
            lambda: self._plan_request(agv_id, s, g, t0, start_heading, algorithm, heuristic,
                                       vehicle),
            lambda request: plan_route(request, self.cache, self.budget),
            lambda planned: self._finish(planned, dry_run))

    def _optimistically(self, tries: int, prepare: Callable[[], _A],
                        search: Callable[[_A], _B], finish: Callable[[_B], _C]) -> _C:
        """`prepare` under the lock, `search` outside it (against the table as it is then:
        its window arrays cannot change under it), `finish` under it if nothing changed
        meanwhile (`_version`); else again, the last try all under the lock, so a stream
        of changes cannot starve it."""
        for attempt in range(tries + 1):
            with self._lock:
                version = self._version
                asked = prepare()
                if attempt == tries:
                    return finish(search(asked))
            try:
                found = search(asked)
            except Exception:
                with self._lock:
                    if self._version == version:
                        raise  # nothing changed: the refusal stands
                continue
            with self._lock:
                if self._version == version:
                    return finish(found)
        raise AssertionError("unreachable: the last attempt runs under the lock")

    def plan_batch(self, items: list[batch.BatchItem], dry_run: bool = False,
                   max_seconds: float = 30.0) -> tuple[list[Route], batch.BatchPlan]:
        """Plan every item conflict-free with the others and with what is held, in an
        order of the batch's choosing (batch.py), and unless `dry_run` commit them all as
        one change; nothing is committed on error. The routes come in the items' order."""
        batch.check_items(items)
        deadline = time.perf_counter() + max_seconds
        # As `plan`: search on a copy outside the lock, commit if nothing changed meanwhile.
        tries = OPTIMISTIC_TRIES if self.engine.plans_outside_lock else 0

        def prepare() -> tuple[list[batch.Ask], ReservationTable, Dispatcher]:
            asks = self._batch_asks(items)
            windows, next_id = self.table.export()
            scratch = ReservationTable.restored(self.table.clearance, windows, next_id)
            return asks, scratch, batch.new_dispatcher(self.dispatch, scratch)

        return self._optimistically(
            tries, prepare,
            lambda asked: batch.plan_batch(*asked, self.cache, self.budget, deadline),
            lambda found: self._finish_batch(items, found, dry_run))

    def _batch_asks(self, items: list[batch.BatchItem]) -> list[batch.Ask]:
        """Each item checked as `plan` checks one (under the lock), naming it if refused."""
        asks: list[batch.Ask] = []
        for i, item in enumerate(items):
            with batch.naming(i, item.agv_id):
                s, g = self.map.index(item.start), self.map.index(item.goal)
                t0 = self.clock() if item.start_time is None else float(item.start_time)
                if item.vehicle is not None:
                    self._check_vehicle(item.vehicle)
                request = self._plan_request(item.agv_id, s, g, t0, item.start_heading,
                                             item.algorithm, item.heuristic, item.vehicle)
            standing = self._standing_window(item.agv_id)
            asks.append(batch.Ask(request, None if standing is None else standing.id))
        new = sum(1 for item in items if self._is_new(item.agv_id))
        if len(self.routes) + len(self.idle) + new > self.max_agvs:
            raise LimitReached(f"the batch brings {new} new AGVs to a map that has "
                               f"{len(self.routes) + len(self.idle)} of at most "
                               f"{self.max_agvs}")
        return asks

    def _finish_batch(self, items: list[batch.BatchItem], found: batch.BatchPlan,
                      dry_run: bool) -> tuple[list[Route], batch.BatchPlan]:
        """Commit a planned batch in its planning order (unless a dry run): one change."""
        if not dry_run:
            records = [{"agv": p.route.agv_id, "route": route_record(p.route)}
                       for p in found.planned]
            with self._changing():
                for planned in found.planned:
                    self._commit(planned)
                self._record("batch.commit", agvs=[r["agv"] for r in records],
                             routes=records)
        by_agv = {p.route.agv_id: p.route.snapshot() for p in found.planned}
        return [by_agv[item.agv_id] for item in items], found

    # -- idle AGVs make way (make_way.py) ----------------------------------------------------
    def _movable_standing(self) -> list[Standing]:
        """The movable AGVs standing idle: put idle, or parked at the goal of a finished
        route (reported on confirmed maps; arrived by the map's clock on timetable maps)."""
        out: list[Standing] = []
        for agv in sorted(self.movable):
            idle = self.idle.get(agv)
            if idle is not None:
                out.append(Standing(agv, idle.node, -math.inf if idle.since is None
                                    else idle.since, idle.window_id))
                continue
            route = self.routes.get(agv)
            if route is None or not self._parked(route):
                continue
            window = self._standing_window(agv)
            if window is not None:
                out.append(Standing(agv, route.goal, route.arrival_time, window.id))
        return out

    def _parked(self, route: Route) -> bool:
        last = len(route.steps) - 1
        if self.confirmed:
            return route.reported == last
        return route.arrival_time <= self.map_time + TIME_EPS

    def _make_way_request(self, standing: Standing, goal: int, t0: float) -> PlanRequest:
        """The search request of a make-way route: from where the AGV stands, as it
        stands (its heading), to `goal` from `t0`."""
        agv = standing.agv_id
        idle = self.idle.get(agv)
        heading = idle.heading if idle is not None else self.routes[agv].steps[-1].heading_in
        return self._request(agv, self.vehicles.get(agv), standing.node, goal, t0, heading,
                             "sipp", "exact", self._standing_since(agv))

    def _finish_make_way(self, found: MakeWayPlan, dry_run: bool) -> Planned:
        """Commit the make-way routes, then the request's, as one change (unless dry)."""
        request = found.request.route
        for planned in found.moves:
            planned.route.reason = "make_way"
            planned.route.for_agv = request.agv_id
        if dry_run:
            return Planned(request, [p.route for p in found.moves])
        planned_all = [*found.moves, found.request]
        records = [{"agv": p.route.agv_id, "route": route_record(p.route)}
                   for p in planned_all]  # as planned: commit may re-time them
        for planned in planned_all:
            self._commit(planned)
        self._record("route.make_way", agv=request.agv_id, routes=records)
        return Planned(request.snapshot(),
                       [self.routes[p.route.agv_id].snapshot() for p in found.moves])

    def standing_node(self, agv_id: str) -> NodeId:
        """Where a known AGV stands for its next route: its idle node, or its route's goal
        (a route request without `start`)."""
        with self._lock:
            idle = self.idle.get(agv_id)
            route = self.routes.get(agv_id)
        if idle is not None:
            return self.map.node_ids[idle.node]
        if route is not None:
            return self.map.node_ids[route.goal]
        raise InvalidRequest(f"AGV {agv_id!r} is not on map {self.map_id!r}: give the "
                             "route's 'start'")

    def patch_agv(self, agv_id: str, movable: bool | None = None,
                  vda5050: tuple[str, str] | _Unset | None = UNSET,
                  connection: str | _Unset | None = UNSET,
                  last_error: str | _Unset | None = UNSET) -> IdleAgv | Route:
        """Change an AGV's attributes (not its route or windows): `movable`; `vda5050`
        (manufacturer, serial number; None unbinds), and for a bound AGV the bridge's
        `connection` and `last_error` (UNSET: unchanged)."""
        with self._changing():
            if self._is_new(agv_id):
                raise NotFound(f"AGV {agv_id!r} is not on map {self.map_id!r}")
            link = self.links.get(agv_id)
            if isinstance(vda5050, tuple) and not self.confirmed:
                # A VDA 5050 vehicle has no clock: only positive confirmation keeps it safe.
                raise InvalidRequest(
                    f"map {self.map_id!r} has execution 'timetable': a VDA 5050 vehicle can "
                    "be bound only on a 'confirmed' map")
            if isinstance(vda5050, tuple):
                same = link is not None and (link.manufacturer, link.serial_number) == vda5050
                link = link if same else VdaLink(*vda5050)
            elif vda5050 is None:
                link = None
            if link is None and not (isinstance(connection, _Unset)
                                     and isinstance(last_error, _Unset)):
                raise InvalidRequest(f"AGV {agv_id!r} is not bound to a VDA 5050 vehicle: "
                                     "'connection' and 'last_error' need 'vda5050'")
            if link is not None and not isinstance(connection, _Unset):
                if connection != link.connection:
                    self.events.append("agv.connection",
                                       {"agv_id": agv_id, "connection": connection})
                link = replace(link, connection=connection)
            if link is not None and not isinstance(last_error, _Unset):
                if last_error is not None and last_error != link.last_error:
                    self.order_rejections += 1
                link = replace(link, last_error=last_error)
            if link is None:
                self.links.pop(agv_id, None)
            else:
                self.links[agv_id] = link
            if movable is not None:
                self._set_movable(agv_id, movable)
            given: dict[str, Any] = {}
            if not isinstance(vda5050, _Unset):
                given["vda5050"] = None if vda5050 is None else list(vda5050)
            if not isinstance(connection, _Unset):
                given["connection"] = connection
            if not isinstance(last_error, _Unset):
                given["last_error"] = last_error
            self._record("agv.patch", agv=agv_id, movable=movable, **given)
            return self.agv(agv_id)

    def _set_movable(self, agv_id: str, movable: bool) -> None:
        if movable:
            self.movable.add(agv_id)
        else:
            self.movable.discard(agv_id)

    def _plan_request(self, agv_id: str, s: int, g: int, t0: float,
                      start_heading: str | float | _Unset | None, algorithm: str,
                      heuristic: str, vehicle: VehicleProfile | None = None) -> PlanRequest:
        """What the search is asked (checked against the fleet as it is: under the lock)."""
        heading = self._bound_start(agv_id, s, t0, start_heading)
        if self._is_new(agv_id) and len(self.routes) + len(self.idle) >= self.max_agvs:
            raise LimitReached(
                f"this map already has {self.max_agvs} AGVs, the limit: remove one "
                "(its route or the AGV) first"
            )
        return self._request(agv_id, vehicle or self.vehicles.get(agv_id), s, g, t0, heading,
                             algorithm, heuristic, self._standing_since(agv_id))

    def _request(self, agv_id: str, vehicle: VehicleProfile | None, s: int, g: int,
                 t0: float, heading: float | None, algorithm: str, heuristic: str,
                 held_from: float | None) -> PlanRequest:
        """A search request timed for the vehicle (None or the map's profile: the map's)."""
        own = self._own_profile(vehicle)
        return PlanRequest(self.map, own or self.profile, self.table,
                           self.dispatch.model_for(own), agv_id, s, g, t0, heading,
                           algorithm, heuristic, held_from, self.lane_class(own), own,
                           engine=self.engine)

    # -- mixed fleets ------------------------------------------------------------------------
    def lane_class(self, vehicle: VehicleProfile | None) -> int:
        """The lane class of a profile: 1 for the map's, else a number the profile's values
        give (a checksum: the same for the same profile wherever and whenever it is asked,
        so requests planned side by side, a batch and a replay agree without keeping a
        register). Two profiles that shared one (odds of about 10⁻⁹) would follow each
        other by the overtaking rule, as vehicles of one profile do."""
        own = self._own_profile(vehicle)
        if own is None:
            return 1
        return 2 + zlib.crc32(repr(astuple(own)).encode()) % (2**30 - 2)

    def _check_vehicle(self, vehicle: VehicleProfile) -> None:
        """A vehicle profile other than the map's plans against the map's table, whose
        windows the searches shave by the map's planning clearance: the vehicle's own may
        not be larger (it would be planned too close to others)."""
        own = self.dispatch.model_for(vehicle).planning_clearance(self.map)
        if own > self.table.clearance + TIME_EPS:
            raise InvalidProfile(
                f"this vehicle's clearance ({own:.6g} s as planned on this map) is larger "
                f"than the map's ({self.table.clearance:.6g} s): register the map with the "
                "most cautious profile of its fleet, or give this one at most that clearance")

    def _own_vehicle(self, agv_id: str, vehicle: VehicleProfile | None) -> None:
        """The AGV's profile from now on (None or the map's: the map's)."""
        own = self._own_profile(vehicle)
        if own is None:
            self.vehicles.pop(agv_id, None)
        else:
            self.vehicles[agv_id] = own

    def _own_profile(self, vehicle: VehicleProfile | None) -> VehicleProfile | None:
        """A profile of the AGV's own, or None where it is the map's (or none is given)."""
        return None if vehicle is None or vehicle == self.profile else vehicle

    def _columns_of(self, route: Route) -> WindowColumns:
        """The windows the route holds, timed by its vehicle (as columns)."""
        return self.dispatch.model_of(route).columns(self.map, route,
                                                    self.lane_class(route.vehicle))

    def _finish(self, planned: PlannedRoute, dry_run: bool) -> Route:
        """Commit a planned route (unless a dry run), under the lock."""
        if not dry_run:
            record = route_record(planned.route)  # as planned: commit may re-time it
            with self._changing():
                self._commit(planned)
                self._record("route.commit", agv=planned.route.agv_id, route=record)
            return planned.route.snapshot()
        return planned.route  # a dry run's route is nobody else's: no copy needed

    def _route_of(self, agv_id: str) -> Route:
        route = self.routes.get(agv_id)
        if route is None:
            raise NotFound(f"AGV {agv_id!r} has no route on map {self.map_id!r}")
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
                    f"{format_time(goal.atime)} (the goal of its route): its next route must start "
                    "there, no earlier; or its route must be cancelled first"
                )
            if old.blocked is not None:
                raise AgvBound(
                    f"AGV {agv_id!r} is blocked at step {old.blocked} of its route (it has "
                    "no finite arrival at its goal): its next route comes once it is "
                    "unblocked, or re-plan this one (replan)"
                )
            if self.confirmed and 0 < old.reported < len(old.steps) - 1:
                raise AgvBound(
                    f"AGV {agv_id!r} is on its way (its last report was step "
                    f"{old.reported} of {len(old.steps) - 1}): on a confirmed map its next "
                    "route comes after its goal is reported, or re-plans this one (replan)"
                )
            return goal.heading_in if isinstance(heading, _Unset) else given
        if idle is not None:
            since = -math.inf if idle.since is None else idle.since
            if start != idle.node or t0 < since - TIME_EPS:
                raise AgvBound(
                    f"AGV {agv_id!r} stands idle at node {self.map.node_ids[idle.node]!r}"
                    + ("" if idle.since is None else f" since {format_time(idle.since)}")
                    + ": its route must start there; or the AGV must be removed first"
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

    def _commit(self, planned: PlannedRoute) -> None:
        route = planned.route
        agv = route.agv_id
        # An AGV standing at a node always holds it: the route's start window begins where
        # the standing window began (route.held_from), and that window ends there, i.e. it
        # is replaced whole.
        standing = self._standing_window(agv)
        if standing is not None:
            self.table.remove(standing.id)
        self.idle.pop(agv, None)
        self._own_vehicle(agv, route.vehicle)
        self._place(route, planned.nodes, planned.lanes, from_step=0)
        self.routes[agv] = route
        route.order_id = f"{agv}-{self.events.last_id + 1}"  # the id of its commit event
        # Its traversals in closed lanes' orders, named by that order id (set first).
        self.dispatch.order_lane_parts(route)
        self.dispatch.release(route)  # the committed route says how far it is released
        self.events.append("route.committed", route.snapshot())
        self.dispatch.release_all()

    def _replan(self, agv_id: str, start: int, goal: int,
                start_heading: str | float | _Unset | None, algorithm: str, heuristic: str,
                dry_run: bool) -> tuple[Route, dict[str, Any] | None]:
        """The route in progress keeps its released steps; the rest is planned anew from
        the last released one, where the AGV now stops. Returns the route and (unless a
        dry run) the journal's record of it, which the caller records."""
        old = self.routes.get(agv_id)
        if old is None:
            raise NotFound(f"AGV {agv_id!r} has no route on map {self.map_id!r} to re-plan")
        k = old.released_until
        at = old.steps[k]
        if start != at.node:
            raise AgvBound(
                f"AGV {agv_id!r} is released up to step {k} (node "
                f"{self.map.node_ids[at.node]!r}): a re-plan starts there"
            )
        kept = old.steps[: k + 1]
        stopped = self._stop_at_end(kept, old)
        t0 = stopped[-1].atime
        heading = (at.heading_in if k > 0 else old.start_heading) if isinstance(
            start_heading, _Unset) else self.map.parse_heading(start_heading)
        window = self.dispatch.node_window(old, k)
        held = window.start if window is not None else t0
        tail = plan_route(self._request(agv_id, old.vehicle, start, goal, t0, heading,
                                        algorithm, heuristic, held),
                          self.cache, self.budget).route
        first = tail.steps[0]
        join = stopped[-1]
        joined = Step(join.node, join.atime, first.dtime, True, join.heading_in,
                      first.heading_out, join.arc_in)
        steps = [*stopped[:-1], joined, *tail.steps[1:]]
        route = Route(agv_id, steps, old.start_time, tail.stats, start_heading=old.start_heading,
                      held_from=old.held_from, reported=old.reported,
                      released_until=old.released_until, delay=old.delay,
                      order_updates=list(old.order_updates),
                      order_shapes=list(old.order_shapes), order_id=old.order_id,
                      vehicle=old.vehicle, reason="replan")
        if dry_run:
            return route, None
        record = route_record(route)  # as planned: commit may re-time it
        self._commit_replan(old, route)
        return route, record

    def _replan_route(self, agv_id: str) -> tuple[Route, dict[str, Any]]:
        """Re-plan the AGV's route to its goal from its last released step (a closure)."""
        old = self._route_of(agv_id)
        route, record = self._replan(agv_id, old.steps[old.released_until].node, old.goal,
                                     UNSET, "sipp", "exact", dry_run=False)
        assert record is not None
        return route, record

    def _recommit_replan(self, new: Route) -> None:
        """Commit a re-planned route as it was answered (a replay): the route in progress
        keeps what is its own (start, reports, release, VDA order)."""
        old = self._route_of(new.agv_id)
        self._commit_replan(old, replace(
            new, start_time=old.start_time, start_heading=old.start_heading,
            held_from=old.held_from, reported=old.reported,
            released_until=old.released_until, delay=old.delay,
            order_updates=list(old.order_updates),
            order_shapes=list(old.order_shapes), order_id=old.order_id))

    def _commit_replan(self, old: Route, route: Route) -> None:
        agv_id = route.agv_id
        for window_id in old.window_ids:
            if self.table.get(window_id) is not None:
                self.table.remove(window_id)
        # The joined route's windows (the tail alone was validated: the kept steps are
        # the old route's, already held).
        self._place(route, *self._columns_of(route).objects(), from_step=old.reported)
        self.routes[agv_id] = route
        self.dispatch.order_lane_parts(route, from_step=old.released_until + 1)
        self.dispatch.release(route)
        self.events.append("route.committed", route.snapshot())
        retimed = self.dispatch.propagate([agv_id])
        self._announce(retimed, skip=agv_id)
        self.dispatch.release_all()

    def _place(self, route: Route, nodes: list[NodeWindow], lanes: list[LaneWindow],
               from_step: int) -> None:
        """Give the route's windows ids and add those from step `from_step` on to the table
        (the steps before it are passed: their windows are freed already)."""
        windows: list[NodeWindow | LaneWindow] = [*nodes, *lanes]
        for window in windows:
            window.id = self.table.next_id()
            if window.step is not None and window.step >= from_step:
                self.table.add(window)
        route.window_ids = [w.id for w in nodes] + [w.id for w in lanes]

    def _stop_at_end(self, steps: list[Step], route: Route) -> list[Step]:
        """The steps with the last one made a stop (a cut or re-planned route ends there)."""
        last = steps[-1]
        cut = [*steps[:-1], Step(last.node, last.atime, None, True, last.heading_in, None,
                                 last.arc_in)]
        if len(cut) == 1:
            return cut
        r = min(route.reported, len(cut) - 1)
        result = retime_steps(self.dispatch.model_of(route), self.map, cut, route.start_heading,
                              route.start_window_begin, r, cut[r].atime,
                              StepBounds({}, {}, {}))
        return result.steps

    def release_route(self, agv_id: str, stop_now: bool = False) -> Route:
        """Cancel the AGV's route. Timetable maps: every window it holds is released.
        Confirmed maps: the route is cut at its stop point (its breakdown node, else its
        last released step; for an AGV bound to a VDA 5050 vehicle always the last
        released step: a base cannot be shortened) and everything beyond is freed; the AGV
        drives there and then stands idle there. `stop_now` (a bound AGV only): the vehicle
        is sent cancelOrder instead, and what was released stays held until it reports or
        an operator puts it where it stands."""
        with self._changing():
            route = self._route_of(agv_id)
            bound = agv_id in self.links
            if stop_now and not bound:
                raise InvalidRequest(f"AGV {agv_id!r} is not bound to a VDA 5050 vehicle: "
                                     "'stop=now' sends cancelOrder to one")
            if self.confirmed and route.reported < len(route.steps) - 1:
                route.stop_now = stop_now
                route = self._cut(route, at_release=bound)
            else:
                self.routes.pop(agv_id)
                self._release_all(agv_id)
                self.events.append("route.released", route.snapshot())
                self.dispatch.release_all()
            self._record("route.release", agv=agv_id,
                         **({"stop_now": True} if stop_now else {}))
            return route.snapshot()

    def _cut(self, route: Route, at_release: bool = False) -> Route:
        broken = route.delay is not None and route.delay[1] == math.inf
        k = route.delay[0] if broken and not at_release and route.delay is not None \
            else route.released_until
        k = max(k, route.reported)
        n = len(route.steps)
        for window_id in route.window_ids[k + 1: n] + [
                i for i in route.window_ids[n:]
                if isinstance(w := self.table.get(i), LaneWindow) and w.step >= k]:
            if self.table.get(window_id) is not None:
                self.table.remove(window_id)
        route.steps = self._stop_at_end(route.steps[: k + 1], route)
        route.window_ids = route.window_ids[: k + 1] + [
            i for i in route.window_ids[n:] if self.table.get(i) is not None]
        route.cancelled = True
        route.blocked = route.blocked_from = None
        route.blocked_by = ()
        route.released_until = min(route.released_until, k)
        self.dispatch.rewrite_windows(route)
        self.events.append("route.released", route.snapshot())
        if route.reported >= k:
            self._park_idle(route)
        self.dispatch.release_all()
        return route

    def _park_idle(self, route: Route) -> None:
        """A cancelled route driven to its end: its AGV now stands idle there."""
        agv = route.agv_id
        window = self.dispatch.node_window(route, len(route.steps) - 1)
        since = route.steps[-1].atime if window is None else window.start
        self.routes.pop(agv, None)
        self._release_all(agv)
        node = route.steps[-1].node
        idle_window = NodeWindow(self.table.next_id(), "idle", agv, node, since, math.inf)
        self.table.add(idle_window)
        idle = IdleAgv(agv, node, route.steps[-1].heading_in,
                       None if since == -math.inf else since, idle_window.id)
        self.idle[agv] = idle
        self.events.append("agv.idle", idle)

    # -- reports ---------------------------------------------------------------------------
    def report(self, agv_id: str, node: NodeId, time: float | None = None,
               step: int | None = None, expired: list[dict[str, Any]] | None = None,
               heading: float | None = None) -> Report:
        """The AGV reached `node` (step `step` of its route) at `time`: the windows it has
        left are freed, its timetable (and the ones behind it) re-timed if it is late or
        early, and the releases extended."""
        with self._changing():
            route = self._route_of(agv_id)
            if self.confirmed and time is None:
                raise InvalidRequest("on a confirmed map a progress report needs its 'time'")
            k = self._reported_step(route, self.map.index(node), step, node)
            if heading is not None:
                # VDA 5050: the next order's first theta is the heading the vehicle has.
                self.reported_heading[agv_id] = float(heading)
            if k == route.reported:
                return Report(agv_id, route.steps[k].node, time, 0.0, 0, [], route.snapshot())
            if self.confirmed and k > route.released_until:
                raise Conflict(
                    f"AGV {agv_id!r} reports step {k} (node {node!r}) but is released only "
                    f"up to step {route.released_until}: it must not be there"
                )
            planned = route.steps[k].atime
            late = 0.0 if time is None else max(0.0, float(time) - planned)
            if time is not None:
                self._advance_clock(float(time))
            if route.delay is not None and k > route.delay[0]:
                route.delay = None  # it left the node it was delayed at
            since, route.reported = route.reported, k
            retimed: list[str] = []
            if time is not None:  # a late or early report, and the past it proves
                retimed = self.dispatch.propagate([agv_id], {agv_id: (float(time), since)})
            released = self._free_passed(route)
            self.events.append("progress", {"agv_id": agv_id, "node": node,
                                            "time": time, "step": k,
                                            "released": released})
            self._announce(retimed)
            if route.cancelled and k == len(route.steps) - 1:
                self._park_idle(route)
            self.dispatch.release_all()
            self._record("report", agv=agv_id, node=node, time=time, step=k,
                         **({"heading": heading} if heading is not None else {}),
                         **self._expire_make_way(expired))
            return Report(agv_id, route.steps[k].node, time, late, released, retimed,
                          route.snapshot())

    def _reported_step(self, route: Route, index: int, step: int | None,
                       node: NodeId) -> int:
        steps = route.steps
        if step is not None:
            if not 0 <= step < len(steps) or steps[step].node != index:
                raise InvalidRequest(
                    f"step {step} of AGV {route.agv_id!r}'s route is not node {node!r}"
                )
            if step < route.reported:
                raise InvalidRequest(
                    f"step {step} lies behind the last reported one ({route.reported})"
                )
            return step
        if steps[route.reported].node == index:
            return route.reported  # the last reported node again: a repeat
        ahead = [i for i in range(route.reported + 1, len(steps)) if steps[i].node == index]
        if not ahead:
            raise InvalidRequest(
                f"node {node!r} is not on the rest of AGV {route.agv_id!r}'s route"
            )
        if len(ahead) > 1:
            raise InvalidRequest(
                f"AGV {route.agv_id!r}'s route visits node {node!r} again later (steps "
                f"{', '.join(map(str, ahead))}): say which with 'step'"
            )
        return ahead[0]

    def report_time(self, agv_id: str, at_time: float,
                    expired: list[dict[str, Any]] | None = None) -> Report:
        """The AGV's clock reads `at_time` (it says nothing of where it is): the map's
        clock moves; on timetable maps the AGV's windows that ended by then are freed (v1).
        """
        at_time = float(at_time)
        with self._changing():
            route = self._route_of(agv_id)
            self._advance_clock(at_time)
            released = 0
            if not self.confirmed:
                ends = [w for w in self.table.holder_windows(agv_id)
                        if _of_a_route(w) and w.end <= at_time + TIME_EPS]
                for w in ends:
                    self.table.remove(w.id)
                released = len(ends)
                reached = next((i for i, s in enumerate(route.steps)
                                if s.dtime is None
                                or s.dtime + (route.vehicle or self.profile).clearance
                                > at_time + TIME_EPS), len(route.steps) - 1)
                route.reported = max(route.reported, reached)
            self.events.append("progress", {"agv_id": agv_id, "time": at_time,
                                            "released": released})
            self.dispatch.release_all()
            self._record("report_time", agv=agv_id, time=at_time,
                         **self._expire_make_way(expired))
            return Report(agv_id, None, at_time, 0.0, released, [], route.snapshot())

    def _free_passed(self, route: Route) -> int:
        """Free the route's windows its last report proves passed, and any windows of the
        AGV's earlier routes still held."""
        k = route.reported
        current = set(route.window_ids)
        count = 0
        for w in self.table.holder_windows(route.agv_id):
            if not _of_a_route(w):
                continue  # a hold under the AGV's id stays until it is removed
            if w.id not in current:
                gone = True
            elif isinstance(w, LaneWindow):
                gone = w.step < k
            else:
                assert w.step is not None
                m = self.dispatch.model_of(route).pass_step(self.map, route.steps, w.step)
                gone = m is not None and m <= k
            if gone:
                self.table.remove(w.id)
                count += 1
        return count

    def delay(self, agv_id: str, node: NodeId | None, until: float | None,
              expired: list[dict[str, Any]] | None = None) -> Report:
        """The AGV stands at `node` (its last reported one by default, or a later released
        step it stopped at) and cannot leave before `until` (None: broken down, it holds
        the node with no end). Its timetable and every one behind it are re-timed."""
        with self._changing():
            route = self._route_of(agv_id)
            k = route.reported
            if node is not None:
                index = self.map.index(node)
                ahead = [i for i in range(route.reported, route.released_until + 1)
                         if route.steps[i].node == index]
                if not ahead:
                    raise InvalidRequest(
                        f"node {node!r} is not the last reported or a released step of "
                        f"AGV {agv_id!r}'s route"
                    )
                k = ahead[0]
            if k == len(route.steps) - 1 and until is not None:
                raise InvalidRequest("the AGV is at its goal: there is nothing to delay")
            stop = math.inf if until is None else float(until)
            now = self.map_time
            late = 0.0
            first: dict[str, tuple[float, int]] = {}
            if k > route.reported:  # it stopped at a released step it had not reported
                arrival = max(route.steps[k].atime, now)
                route.reported = k
                # Its arrival there is the service's guess, not a report: no past to set.
                first[agv_id] = (arrival, k)
            dtime = route.steps[k].dtime
            if dtime is not None and math.isfinite(stop):
                late = max(0.0, stop - dtime)
            route.delay = (k, stop)
            retimed = self.dispatch.propagate([agv_id], first)
            released = self._free_passed(route)
            self.events.append("delay", {"agv_id": agv_id, "node": self.map.node_ids[
                route.steps[k].node], "until": until})
            self._announce(retimed)
            self.dispatch.release_all()
            self._record("delay", agv=agv_id, node=node, until=until,
                         **self._expire_make_way(expired))
            return Report(agv_id, route.steps[k].node, None if now == -math.inf else now,
                          late, released, retimed, route.snapshot())

    def advance_clock(self, at_time: float,
                      expired: list[dict[str, Any]] | None = None) -> float:
        """A heartbeat: the map's clock moves to `at_time` (never back)."""
        with self._changing():
            self._advance_clock(float(at_time))
            self.dispatch.release_all()
            self._record("clock", time=float(at_time), **self._expire_make_way(expired))
            return self.map_time

    def _expire_make_way(self, recorded: list[dict[str, Any]] | None = None
                         ) -> dict[str, Any]:
        """Confirmed maps, after the clock moved: a make-way route with no report
        `make_way_timeout` s after its step 1 was released is cut back at its
        `released_until` step (as a cancel is: its AGV may be on its way), and the route it
        made way for is re-planned from its own `released_until` step (left as it is where
        that fails). Returns what to record with the operation (`expired`), so that a
        replay cuts and re-commits the same (`recorded`), never searching again."""
        if recorded is not None:
            for item in recorded:
                self._cut(self._route_of(item["agv"]))
                if item["replanned"] is not None:
                    self._recommit_replan(route_from_record(item["for"], item["replanned"]))
            return {"expired": recorded}
        if not self.confirmed or not self.make_way.on:
            return {}
        done: list[dict[str, Any]] = []
        for route in sorted(self.routes.values(), key=lambda r: r.agv_id):
            if route.reason != "make_way" or route.cancelled or route.reported > 0 \
                    or route.released_at is None \
                    or self.map_time < route.released_at + self.make_way.timeout - TIME_EPS:
                continue
            self._cut(route)
            replanned = None
            waiting = self.routes.get(route.for_agv or "")
            if waiting is not None and not waiting.cancelled \
                    and waiting.reported < len(waiting.steps) - 1:
                # Where no way is found it waits (or stays blocked) where it is.
                with contextlib.suppress(NoRoute, PlanningBudgetExceeded, RouteRejected):
                    _, replanned = self._replan_route(waiting.agv_id)
            done.append({"agv": route.agv_id, "for": route.for_agv, "replanned": replanned})
        return {"expired": done} if done else {}

    def _advance_clock(self, at_time: float) -> None:
        if not math.isfinite(at_time):
            raise InvalidRequest("a time must be a finite number of seconds")
        self.map_time = max(self.map_time, at_time)

    def _announce(self, retimed: list[str], skip: str | None = None) -> None:
        for agv in retimed:
            if agv != skip and agv in self.routes:
                self.retimings += 1
                self.events.append("route.retimed", self.routes[agv].snapshot())

    def _release_all(self, agv_id: str) -> None:
        """Release everything held under the AGV's id; holds placed under it say so."""
        for w in self.table.release_holder(agv_id):
            if isinstance(w, NodeWindow) and w.kind == "hold":
                self.events.append("hold.removed", replace(w))

    # -- idle AGVs and holds ------------------------------------------------------------------
    def set_idle(self, agv_id: str, node: NodeId, heading: str | float | None = None,
                 since: float | None = None, vehicle: VehicleProfile | None = None,
                 movable: bool | None = None) -> IdleAgv:
        """The AGV stands at `node` from `since` (None: all along), holding it with no end.
        A route it had is cancelled first. `vehicle`: its own profile from now on (mixed
        fleets; else the one it has). `movable`: whether it may be moved out of the way
        (None: as it was; a new AGV is not)."""
        if vehicle is not None:
            self._check_vehicle(vehicle)
        index = self.map.index(node)
        parsed = self.map.parse_heading(heading)
        start = -math.inf if since is None else float(since)
        with self._changing():
            blockers = self.table.node_blockers(index, start, math.inf, exclude=agv_id)
            if self.confirmed:
                # A fact: routes ordered after it there are blocked, unless one may already
                # be on its way there.
                blockers = [b for b in blockers if b.kind != "route" or b.released]
            if blockers:
                b = blockers[0]
                raise Conflict(
                    f"node {node!r} is held by {b.holder!r} ({b.kind} window "
                    f"{format_span(b.start, b.end)}"
                    + (", released and not yet passed" if b.released else "")
                    + "): the AGV cannot stand there then"
                )
            if self._is_new(agv_id) and len(self.routes) + len(self.idle) >= self.max_agvs:
                raise LimitReached(f"this map already has {self.max_agvs} AGVs, the limit")
            route = self.routes.pop(agv_id, None)
            self._release_all(agv_id)
            if route is not None:
                self.events.append("route.released", route.snapshot())
            window = NodeWindow(self.table.next_id(), "idle", agv_id, index, start, math.inf)
            self.table.add(window)
            idle = IdleAgv(agv_id, index, parsed, since, window.id)
            self.idle[agv_id] = idle
            if vehicle is not None:
                self._own_vehicle(agv_id, vehicle)
            if movable is not None:
                self._set_movable(agv_id, movable)
            self.events.append("agv.idle", idle)
            self._retime_after(window)
            self._record("idle", agv=agv_id, node=node, heading=parsed, since=since,
                         vehicle=None if vehicle is None else asdict(vehicle),
                         movable=movable)
            return idle

    def _retime_after(self, window: NodeWindow) -> None:
        """Re-time what is ordered after a new window at its node, then release."""
        seeds = sorted({w.holder for w in self.dispatch.after(window) if w.kind == "route"})
        self._announce(self.dispatch.propagate(seeds))
        self.dispatch.release_all()

    def remove_agv(self, agv_id: str) -> None:
        with self._changing():
            if agv_id not in self.routes and agv_id not in self.idle:
                raise NotFound(f"AGV {agv_id!r} is not on map {self.map_id!r}")
            self.routes.pop(agv_id, None)
            self.idle.pop(agv_id, None)
            self.vehicles.pop(agv_id, None)
            self.movable.discard(agv_id)
            self.links.pop(agv_id, None)
            self.reported_heading.pop(agv_id, None)
            self._release_all(agv_id)
            self.events.append("agv.removed", {"agv_id": agv_id})
            self.dispatch.release_all()
            self._record("agv.remove", agv=agv_id)

    def add_hold(self, holder: str, node: NodeId, start: float, end: float | None
                 ) -> NodeWindow:
        """Reserve exactly [start, end] (no clearance added) at a node for a holder."""
        index = self.map.index(node)
        stop = math.inf if end is None else float(end)
        if not math.isfinite(start) or stop <= start:
            raise InvalidRequest("a hold needs a finite start before its end")
        with self._changing():
            blockers = self.table.node_blockers(index, start, stop, exclude=holder)
            if blockers:
                b = blockers[0]
                raise Conflict(
                    f"node {node!r} is held by {b.holder!r} ({b.kind} window "
                    f"{format_span(b.start, b.end)}), which overlaps the hold"
                    + ("; that step is released and not yet passed: nothing new may come "
                       "before it" if b.released else "")
                )
            window = NodeWindow(self.table.next_id(), "hold", holder, index, start, stop)
            self.table.add(window)
            self.dispatch.hold_pending[window.id] = bool(self.dispatch.hold_waits(window))
            self.events.append("hold.added", replace(window))
            self.dispatch.release_all()
            self._record("hold.add", holder=holder, node=node, start=float(start), end=end)
            return replace(window)

    def remove_hold(self, window_id: str) -> NodeWindow:
        with self._changing():
            window = self.table.get(window_id)
            if not isinstance(window, NodeWindow):
                raise NotFound(f"no reservation {window_id!r} on map {self.map_id!r}")
            if window.kind != "hold":
                raise Conflict(
                    f"reservation {window_id!r} is a {window.kind} window: it goes with its "
                    "route or AGV, not on its own", remedy="remove-route-or-agv"
                )
            self.table.remove(window_id)
            self.dispatch.hold_pending.pop(window_id, None)
            self.events.append("hold.removed", replace(window))
            self.dispatch.release_all()
            self._record("hold.remove", id=window_id)
            return window

    # -- queries: snapshots, safe to read outside the lock ---------------------------------
    def route(self, agv_id: str) -> Route:
        """The AGV's route as it is now (NotFound if it has none)."""
        with self._lock:
            route = self._route_of(agv_id)
            return route.snapshot()

    def all_routes(self) -> list[Route]:
        with self._lock:
            return [r.snapshot() for r in self.routes.values()]

    def agvs(self) -> tuple[list[IdleAgv], list[Route]]:
        """The idle AGVs and the routed ones (their routes)."""
        with self._lock:
            return ([replace(i) for i in self.idle.values()],
                    [r.snapshot() for r in self.routes.values()])

    def agv(self, agv_id: str) -> IdleAgv | Route:
        """Where the AGV stands idle, or its route (NotFound if it is not on the map)."""
        with self._lock:
            idle = self.idle.get(agv_id)
            if idle is not None:
                return replace(idle)
            route = self.routes.get(agv_id)
            if route is not None:
                return route.snapshot()
        raise NotFound(f"AGV {agv_id!r} is not on map {self.map_id!r}")

    def counts(self) -> tuple[int, int]:
        """(AGVs, routes) on the map. No lock (a search may hold it for seconds): len() is
        atomic, and an AGV is either routed or idle, never both."""
        return len(self.routes) + len(self.idle), len(self.routes)

    def window_count(self) -> int:
        """Windows held (node and lane); no lock, as `counts`."""
        return len(self.table)

    def reservation(self, window_id: str) -> NodeWindow:
        """One node window by id, of any kind (NotFound if there is none)."""
        with self._lock:
            window = self.table.get(window_id)
            if not isinstance(window, NodeWindow):
                raise NotFound(f"no reservation {window_id!r} on map {self.map_id!r}")
            return replace(window)

    def order_update(self, agv_id: str, after: int | None) -> OrderUpdate | None:
        """VDA 5050: the order of the AGV's route (update 0 from step 0) or the update
        after update `after`, which starts at that update's last released node (the
        stitching node); None when nothing was released since. Every update sent is
        remembered, so asking again for one gives it again."""
        with self._changing():
            route = self._route_of(agv_id)
            sent = route.order_updates
            shapes = route.order_shapes
            if len(shapes) < len(sent):  # a route saved before shapes were kept
                shapes = [*shapes, *[route.order_shape] * (len(sent) - len(shapes))]
            if after is None:
                if not sent:  # (new lists, never ones changed in place: checkpoint.py)
                    route.order_updates = [route.released_until]
                    route.order_shapes = [route.order_shape]
                    self._record("order.sent", agv=agv_id, after=None)
                return OrderUpdate(route.snapshot(), 0, 0, route.released_until)
            if after >= len(sent):
                raise NotFound(f"update {after} of the order of AGV {agv_id!r} was never "
                               f"sent (updates sent: {len(sent)})")
            update = after + 1
            if update < len(sent):  # already sent: the same update again
                released = sent[update]
            elif getattr(route, "stop_now", False):
                return None  # the vehicle was sent cancelOrder: nothing more to drive
            elif route.released_until > sent[after] or route.order_shape != shapes[after]:
                # The base grew, or the horizon changed (a cut, a re-plan): both need the
                # vehicle to hear of it.
                released = max(route.released_until, sent[after])
                route.order_updates = [*sent, released]
                route.order_shapes = [*shapes, route.order_shape]
                self._record("order.sent", agv=agv_id, after=after)
            else:
                return None
            first = min(sent[after], len(route.steps) - 1)
            return OrderUpdate(route.snapshot(), update, first, released)

    def hold_waits(self, window: NodeWindow) -> list[Wait]:
        """A hold's `waiting_for`: empty once it is in force (active), else the windows
        before it at its node not yet passed (pending)."""
        with self._lock:
            return self.dispatch.hold_waits(window) if window.kind == "hold" else []

    def windows(self, node: NodeId | None = None, agv_id: str | None = None,
                start: float | None = None, end: float | None = None) -> list[NodeWindow]:
        index = None if node is None else self.map.index(node)
        with self._lock:
            found = [replace(w) for w in self.table.node_windows(index, agv_id, start, end)]
        found.sort(key=lambda w: (w.start, w.node, w.id))
        return found

    def prune(self, before: float) -> int:
        """Forget every window that ended before `before`."""
        with self._changing():
            count = self.table.prune(before)
            self._record("prune", before=before)
            return count

    # -- all or nothing ---------------------------------------------------------------------
    @contextlib.contextmanager
    def _changing(self) -> Iterator[None]:
        """One change, all or nothing (checkpoint.py): under the lock, its events held
        back until it is done and recorded; on any error (a refusal half-way, a journal
        that cannot write) the fleet is put back as it was and the events are dropped.
        A change made inside another is part of it."""
        with self._lock:
            if self._checkpoint is not None:
                yield
                return
            checkpoint = self._checkpoint = Checkpoint.take(self)
            try:
                with self.events.held():
                    yield
            except BaseException:
                checkpoint.restore(self)
                # A search planning outside the lock saw the change half-made: it must
                # not commit.
                self._version += 1
                raise
            else:
                checkpoint.done(self)
            finally:
                self._checkpoint = None

    # -- durability: every change is recorded (journal.py; replay.py plays it back) --------
    def _record(self, op: str, **args: Any) -> None:
        """Every change ends here (under the lock): it is counted, then recorded."""
        self._version += 1
        self.journal.record(self.map_id, op, args)


def _of_a_route(window: NodeWindow | LaneWindow) -> bool:
    return isinstance(window, LaneWindow) or window.kind == "route"
