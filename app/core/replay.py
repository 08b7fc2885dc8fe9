"""Playing a map's recorded changes back (journal.py): replay one operation on a fleet,
take a snapshot of a fleet's state, build a fleet from one.

Replay goes through the fleet's own methods with the recorded arguments, so a change
happens again exactly as it did; a route is committed as it was answered through the
fleet's commit path (`_commit`, `_commit_replan`: what `plan` does once it has a route),
never searched for again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from app.core.dispatch import Dispatcher
from app.core.engine import PlanningEngine
from app.core.events import EventLog
from app.core.fleet import UNSET, Fleet
from app.core.heuristics import HeuristicCache
from app.core.journal import (
    NO_JOURNAL,
    SNAPSHOT_FORMAT,
    FleetState,
    Journal,
    MapSpec,
    make_way_from_spec,
    map_from_spec,
    map_spec,
    route_from_record,
)
from app.core.kinematics import VehicleProfile
from app.core.planner import PlannedRoute
from app.core.reservations import ReservationTable
from app.core.search_stats import PlanningBudget

__all__ = ["apply", "capture", "new_fleet", "restore"]


def apply(fleet: Fleet, op: str, a: dict[str, Any]) -> None:
    """Replay one recorded operation (on a fleet with no journal: nothing is recorded
    again)."""
    if op == "route.commit":
        route = route_from_record(a["agv"], a["route"])
        with fleet._lock:
            fleet._commit(PlannedRoute(route, fleet._columns_of(route)))
    elif op in ("batch.commit", "route.make_way"):
        # One change: every route of the batch in planning order; the make-way routes,
        # then the request's.
        with fleet._lock:
            for item in a["routes"]:
                route = route_from_record(item["agv"], item["route"])
                fleet._commit(PlannedRoute(route, fleet._columns_of(route)))
    elif op == "route.replan":
        with fleet._lock:
            fleet._recommit_replan(route_from_record(a["agv"], a["route"]))
    elif op == "route.release":
        fleet.release_route(a["agv"], a.get("stop_now", False))
    elif op == "report":
        fleet.report(a["agv"], a["node"], a["time"], a["step"], a.get("expired"),
                     a.get("heading"))
    elif op == "report_time":
        fleet.report_time(a["agv"], a["time"], a.get("expired"))
    elif op == "delay":
        fleet.delay(a["agv"], a["node"], a["until"], a.get("expired"))
    elif op == "clock":
        fleet.advance_clock(a["time"], a.get("expired"))
    elif op == "idle":
        vehicle = a.get("vehicle")
        fleet.set_idle(a["agv"], a["node"], a["heading"], a["since"],
                       None if vehicle is None else VehicleProfile(**vehicle),
                       a.get("movable"))
    elif op == "agv.patch":
        vda = a.get("vda5050", UNSET)
        fleet.patch_agv(a["agv"], a["movable"],
                        (vda[0], vda[1]) if isinstance(vda, list) else vda,
                        a.get("connection", UNSET), a.get("last_error", UNSET))
    elif op == "agv.remove":
        fleet.remove_agv(a["agv"])
    elif op == "hold.add":
        fleet.add_hold(a["holder"], a["node"], a["start"], a["end"])
    elif op == "hold.remove":
        fleet.remove_hold(a["id"])
    elif op == "closure.add":
        fleet.add_closure(a["nodes"], [tuple(lane) for lane in a["lanes"]], a["start"],
                          a["end"], a["reason"], replanned=[
                              route_from_record(agv, r) for agv, r in a["replanned"]])
    elif op == "closure.remove":
        fleet.remove_closure(a["id"])
    elif op == "order.sent":
        fleet.order_update(a["agv"], a["after"])
    elif op == "prune":
        fleet.prune(a["before"])
    else:
        raise ValueError(f"unknown operation {op!r}")


def capture(fleet: Fleet) -> FleetState:
    """The fleet's state as plain data (a consistent copy: taken under its lock)."""
    with fleet._lock:
        windows, next_id = fleet.table.export()
        events, next_event = fleet.events.export()
        return FleetState(
            SNAPSHOT_FORMAT,
            map_spec(fleet.map_id, fleet.map, fleet.profile, fleet.execution, fleet.stations,
                     fleet.make_way),
            windows, next_id,
            {agv: r.snapshot() for agv, r in fleet.routes.items()},
            {agv: replace(i) for agv, i in fleet.idle.items()},
            fleet.map_time, events, next_event, dict(fleet.dispatch.hold_pending),
            {i: c.copy() for i, c in fleet.closures.items()},
            dict(fleet.dispatch.closure_pending), fleet.next_closure,
            dict(fleet.vehicles), set(fleet.movable), dict(fleet.links),
            fleet.order_rejections, dict(fleet.reported_heading))


def new_fleet(spec: MapSpec, cache: HeuristicCache, budget: PlanningBudget, max_agvs: int,
              clock: Callable[[], float], journal: Journal = NO_JOURNAL,
              engine: PlanningEngine | None = None) -> Fleet:
    """An empty fleet on the map a spec describes (its `map.add`, or a snapshot's),
    planning with `engine` (the registry's: an engine is no part of a map's state)."""
    wmap, profile, execution, stations = map_from_spec(spec)
    return Fleet(spec["id"], wmap, profile, cache, budget, max_agvs, clock,
                 execution=execution, stations=stations, journal=journal,
                 make_way=make_way_from_spec(spec), engine=engine)


def restore(state: FleetState, cache: HeuristicCache, budget: PlanningBudget, max_agvs: int,
            clock: Callable[[], float], journal: Journal = NO_JOURNAL,
            engine: PlanningEngine | None = None) -> Fleet:
    """A fleet with the state `capture` took (its map built anew from the spec)."""
    fleet = new_fleet(state.spec, cache, budget, max_agvs, clock, journal, engine)
    wmap = fleet.map
    fleet.table = ReservationTable.restored(fleet.table.clearance, state.windows,
                                            state.next_window_id)
    fleet.routes.update(state.routes)
    fleet.idle.update(state.idle)
    fleet.map_time = state.map_time
    fleet.events = EventLog.restored(state.events, state.next_event_id, fleet.events.keep)
    fleet.dispatch = Dispatcher(wmap, fleet.execution, fleet.table, fleet.routes,
                                fleet.events, lambda: fleet.map_time)
    fleet.dispatch.hold_pending.update(state.hold_pending)
    fleet.closures.update(state.closures)
    fleet.dispatch.closures = fleet.closures
    fleet.dispatch.closure_pending.update(state.closure_pending)
    fleet.next_closure = state.next_closure
    fleet.vehicles.update(state.vehicles)
    fleet.movable.update(state.movable)
    # getattr: snapshots pickled before VDA 5050 bindings existed lack the fields.
    fleet.links.update(getattr(state, "links", {}))
    fleet.order_rejections = getattr(state, "order_rejections", 0)
    fleet.reported_heading.update(getattr(state, "reported_heading", {}))
    return fleet
