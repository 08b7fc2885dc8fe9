"""Core objects to response schemas (and back): the only place that knows both."""

from __future__ import annotations

import math
from typing import Any

from app.api.errors import ApiProblem
from app.core import Fleet, IdleAgv, Route, VehicleProfile
from app.core.closures import Closure
from app.core.dispatch import Wait
from app.core.reservations import NodeWindow
from app.schemas import (
    AgvPublic,
    ArcPublic,
    BlockedPublic,
    ClosurePublic,
    MapPublic,
    NodePublic,
    PlanStatsPublic,
    ReservationPublic,
    RoutePublic,
    StepPublic,
    Vda5050Binding,
    VehicleCreate,
    VehiclePublic,
    WaitPublic,
)

__all__ = [
    "agv_public",
    "closure_public",
    "map_public",
    "reservation_public",
    "route_public",
    "routed_agv_public",
    "vehicle_profile",
    "vehicle_public",
    "wait_public",
]


def _time(t: float) -> float | None:
    return None if math.isinf(t) else t


def vehicle_public(profile: VehicleProfile, length: float) -> VehiclePublic:
    """The vehicle as the map answers it; `length` is the map's execution model's (its
    default, 2·v·c, is set there)."""
    return VehiclePublic(speed=profile.speed, acceleration=profile.acceleration,
                         deceleration=profile.deceleration,
                         rotation_time=profile.rotation_time, clearance=profile.clearance,
                         length=length)


def map_public(fleet: Fleet, geometry: bool = False) -> MapPublic:
    wmap = fleet.map
    body: dict[str, Any] = {
        "id": fleet.map_id,
        "kind": "grid" if wmap.kind == "grid" else "graph",
        "node_count": wmap.node_count,
        "arc_count": wmap.arc_count,
        "rows": wmap.rows,
        "cols": wmap.cols,
        "spacing": wmap.spacing,
        "vehicle": vehicle_public(fleet.profile, fleet.execution.length),
        "execution": fleet.execution.mode,
        "release_horizon": fleet.execution.release_horizon,
        "clock": _time(fleet.map_time),
        "stations": [wmap.node_ids[n] for n in fleet.stations],
        "idle_agvs": fleet.make_way.idle_agvs,
        "no_parking": [wmap.node_ids[n] for n in sorted(fleet.make_way.no_parking)],
        "make_way_depth": fleet.make_way.depth,
        "make_way_timeout": fleet.make_way.timeout,
        "agv_count": fleet.counts()[0],
        "route_count": fleet.counts()[1],
    }
    if geometry:
        ids = wmap.node_ids
        body["nodes"] = [NodePublic(id=ids[i], x=wmap.xs[i], y=wmap.ys[i])
                         for i in range(wmap.node_count)]
        lanes: dict[int, list[Any]] = {}
        for arc in wmap.arcs:
            lanes.setdefault(arc.lane, []).append(arc)
        arcs = []
        for lane in sorted(lanes):
            group = lanes[lane]
            first = group[0]
            arcs.append(ArcPublic(from_=ids[first.tail], to=ids[first.head],
                                  length=first.length, two_way=len(group) > 1))
        body["arcs"] = arcs
        if wmap.kind == "grid":
            body["blocked_nodes"] = sorted(i + 1 for i in wmap.blocked_nodes)
    return MapPublic(**body)


def route_public(fleet: Fleet, route: Route) -> RoutePublic:
    wmap = fleet.map
    ids = wmap.node_ids
    fmt = wmap.format_heading
    s = route.stats
    return RoutePublic(
        agv_id=route.agv_id,
        map_id=fleet.map_id,
        start=ids[route.start],
        goal=ids[route.goal],
        start_time=route.start_time,
        start_heading=fmt(route.start_heading),
        arrival_time=route.arrival_time,
        steps=[StepPublic(node=ids[st.node], atime=st.atime, dtime=st.dtime, tNode=st.tnode,
                          heading_in=fmt(st.heading_in),
                          heading_out=fmt(st.heading_out))
               for st in route.steps],
        stats=PlanStatsPublic(algorithm=s.algorithm,
                              heuristic=s.heuristic,
                              heuristic_used=s.heuristic_used, expanded=s.expanded,
                              generated=s.generated, reopened=s.reopened,
                              planning_ms=round(s.planning_ms, 3),
                              heuristic_warm=s.heuristic_warm),
        released_until=route.released_until,
        waiting_for=[wait_public(fleet, w) for w in route.waiting_for],
        blocked=None if route.blocked is None else BlockedPublic(
            step=route.blocked,
            by=wait_public(fleet, route.blocked_by[0]) if route.blocked_by else None),
        reported=route.reported,
        cancelled=route.cancelled,
        stop_now=getattr(route, "stop_now", False),
        reason=route.reason,
        for_agv=route.for_agv,
    )


def wait_public(fleet: Fleet, wait: Wait) -> WaitPublic:
    return WaitPublic.model_validate(wait.public(fleet.map))


def vehicle_profile(body: VehicleCreate | None) -> VehicleProfile | None:
    """An AGV's own profile (mixed fleets) from a request; None if it gives none."""
    if body is None:
        return None
    fields = body.model_dump()
    if fields.pop("length") is not None:
        raise ApiProblem("invalid-vehicle", "vehicle.length: an AGV's profile takes no "
                         "length (a confirmed map's is the map's, or 2·speed·clearance)")
    return VehicleProfile(**fields)


def closure_public(fleet: Fleet, closure: Closure) -> ClosurePublic:
    ids = fleet.map.node_ids
    return ClosurePublic(
        id=closure.id, nodes=[ids[n] for n in closure.nodes],
        lanes=[[ids[p.ends[0]], ids[p.ends[1]]] for p in closure.lanes],
        start=closure.start, end=_time(closure.end), reason=closure.reason,
        state="pending" if closure.state == "pending" else "active",
        waiting_for=[wait_public(fleet, w) for w in closure.waiting_for],
        affected=closure.affected, replanned=closure.replanned)


def reservation_public(fleet: Fleet, window: NodeWindow) -> ReservationPublic:
    hold = window.kind == "hold"
    waits = fleet.hold_waits(window) if hold else []
    return ReservationPublic(
        state=("pending" if waits else "active") if hold else None,
        waiting_for=[wait_public(fleet, w) for w in waits] if hold else None,
        id=window.id,
        kind=window.kind,
        node=fleet.map.node_ids[window.node],
        agv_id=window.holder,
        atime=window.atime,
        dtime=window.dtime,
        tNode=window.tnode,
        start=_time(window.start),
        end=_time(window.end),
    )


def agv_public(fleet: Fleet, idle: IdleAgv) -> AgvPublic:
    return AgvPublic(
        agv_id=idle.agv_id,
        map_id=fleet.map_id,
        state="idle",
        node=fleet.map.node_ids[idle.node],
        heading=fleet.map.format_heading(idle.heading),
        since=idle.since,
        reservation_id=idle.window_id,
        movable=idle.agv_id in fleet.movable,
        **_link_fields(fleet, idle.agv_id),
    )


def routed_agv_public(fleet: Fleet, route: Route) -> AgvPublic:
    goal = route.steps[-1]
    parking = route.window_ids[len(route.steps) - 1] if route.window_ids else None
    return AgvPublic(
        agv_id=route.agv_id,
        map_id=fleet.map_id,
        state="routed",
        node=fleet.map.node_ids[goal.node],
        heading=fleet.map.format_heading(goal.heading_in),
        since=goal.atime,
        reservation_id=parking,
        movable=route.agv_id in fleet.movable,
        **_link_fields(fleet, route.agv_id),
    )


def _link_fields(fleet: Fleet, agv_id: str) -> dict[str, Any]:
    """The AGV resource's VDA 5050 fields: its binding, connection and last error."""
    link = fleet.links.get(agv_id)
    if link is None:
        return {}
    return {"vda5050": Vda5050Binding(manufacturer=link.manufacturer,
                                      serial_number=link.serial_number),
            "connection": link.connection, "last_error": link.last_error}
