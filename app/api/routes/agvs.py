"""`/v1/maps/{map_id}/agvs`: idle AGVs, progress along routes, removal."""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from app.api.convert import agv_public, route_public, routed_agv_public, vehicle_profile
from app.api.deps import AgvIdPath, FleetDep, resolve_node
from app.api.openapi import problems
from app.core import Fleet, IdleAgv
from app.core.fleet import UNSET, Report
from app.core.graph import NodeId
from app.schemas import (
    AgvCreate,
    AgvList,
    AgvPublic,
    AgvUpdate,
    DelayCreate,
    ProgressCreate,
    ProgressPublic,
)

router = APIRouter(prefix="/v1/maps/{map_id}/agvs", tags=["agvs"])


@router.get(
    "",
    operation_id="list_agvs",
    response_description="The AGVs.",
    summary="List the AGVs",
    description="Every AGV on the map: `idle` at a node, or `routed` (bound to the goal of "
    "its route from its arrival).",
    responses=problems(404, 422),
)
def list_agvs(fleet: FleetDep) -> AgvList:
    idle, routes = fleet.agvs()
    items = [agv_public(fleet, i) for i in idle] + [routed_agv_public(fleet, r) for r in routes]
    items.sort(key=lambda a: a.agv_id)
    return AgvList(items=items)


@router.get(
    "/{agv_id}",
    operation_id="get_agv",
    response_description="The AGV.",
    summary="Read an AGV",
    description="Where the AGV stands idle, or where its route binds it.",
    responses=problems(404, 422),
)
def get_agv(agv_id: AgvIdPath, fleet: FleetDep) -> AgvPublic:
    agv = fleet.agv(agv_id)
    if isinstance(agv, IdleAgv):
        return agv_public(fleet, agv)
    return routed_agv_public(fleet, agv)


@router.put(
    "/{agv_id}",
    operation_id="set_agv_idle",
    response_description="The AGV, idle at the node.",
    summary="Set an AGV idle at a node",
    description="The AGV stands idle at `node` and holds it with no end until it gets a "
    "route (which must start there) or is removed. `since` absent: it has stood there all "
    "along and holds the node at every time. A route it held is cancelled first (its "
    "windows released). `409` if the node is held by someone else in that span.",
    responses=problems(404, 409, 422),
)
def set_agv_idle(agv_id: AgvIdPath, body: AgvCreate, fleet: FleetDep) -> AgvPublic:
    node = resolve_node(fleet, body.node)
    idle = fleet.set_idle(agv_id, node, body.heading, body.since,
                          vehicle_profile(body.vehicle), body.movable)
    return agv_public(fleet, idle)


@router.patch(
    "/{agv_id}",
    operation_id="update_agv",
    response_description="The AGV, changed.",
    summary="Change an AGV's attributes",
    description="Changes an AGV's attributes without touching its route or its windows: "
    "`movable` (whether the service may move it out of the way while it stands idle, on "
    "maps with `idle_agvs: make_way`); `vda5050` (the VDA 5050 vehicle it is, driven by "
    "the bridge `agv-planner vda5050`; `confirmed` maps only, `422` elsewhere; null "
    "unbinds); and, for a bound AGV, `connection` and `last_error`, which the bridge "
    "writes (event `agv.connection`). Absent fields stay as they are. `404` for an AGV "
    "the map does not know.",
    responses=problems(404, 422),
)
def update_agv(agv_id: AgvIdPath, body: AgvUpdate, fleet: FleetDep) -> AgvPublic:
    given = body.model_fields_set
    vda = body.vda5050
    agv = fleet.patch_agv(
        agv_id, body.movable,
        ((vda.manufacturer, vda.serial_number) if vda is not None else None)
        if "vda5050" in given else UNSET,
        body.connection if "connection" in given else UNSET,
        body.last_error if "last_error" in given else UNSET)
    if isinstance(agv, IdleAgv):
        return agv_public(fleet, agv)
    return routed_agv_public(fleet, agv)


@router.delete(
    "/{agv_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    operation_id="remove_agv",
    response_description="Removed, with everything it held.",
    summary="Remove an AGV",
    description="Removes the AGV and releases everything it holds (route, idle node, "
    "holds under its id).",
    responses=problems(404, 422),
)
def remove_agv(agv_id: AgvIdPath, fleet: FleetDep) -> Response:
    fleet.remove_agv(agv_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post(
    "/{agv_id}/progress",
    operation_id="report_progress",
    response_description="What the report did.",
    summary="Report progress along a route",
    description="The AGV reached `node` at `time` (`step`: which visit, where the rest of "
    "the route passes the node twice; the last reported node again is a repeat and changes "
    "nothing). The windows it has left are freed (`released`); a late report re-times its "
    "remaining steps and every window ordered after them (`retimed`), an early one moves "
    "only that step; releases go on (`route.released_until`). Confirmed maps need `time` "
    "and refuse a step beyond `released_until` (`409`). `{\"time\"}` alone moves the map's "
    "clock (timetable maps: frees the windows that ended by then, v1). `404` when the AGV "
    "has no route, `422` when the node is not on the rest of its route.",
    responses=problems(404, 409, 422),
)
def report_progress(agv_id: AgvIdPath, body: ProgressCreate,
                    fleet: FleetDep) -> ProgressPublic:
    if body.node is None:
        assert body.time is not None  # ProgressCreate asks for one of them
        return _report_public(fleet, fleet.report_time(agv_id, body.time), None)
    node = resolve_node(fleet, body.node)
    return _report_public(fleet, fleet.report(agv_id, node, body.time, body.step,
                                              heading=body.heading), node)


@router.post(
    "/{agv_id}/delay",
    operation_id="report_delay",
    response_description="What the delay did.",
    summary="Report a delay or a breakdown",
    description="The AGV stands at `node` (its last reported one by default, or a later "
    "released step it stopped at) and cannot leave before `until`: its timetable and every "
    "one ordered after it are re-timed (`retimed`), the wait at the latest node where each "
    "can stop. `until: null` is a breakdown: it holds the node with no end, and routes "
    "behind it there are `blocked` until a delay with a finite `until` or a progress "
    "report beyond that node ends it.",
    responses=problems(404, 422),
)
def report_delay(agv_id: AgvIdPath, body: DelayCreate, fleet: FleetDep) -> ProgressPublic:
    node = None if body.node is None else resolve_node(fleet, body.node)
    report = fleet.delay(agv_id, node, body.until)
    return _report_public(fleet, report, fleet.map.node_ids[report.node]
                          if report.node is not None else None)


def _report_public(fleet: Fleet, report: Report, node: NodeId | None) -> ProgressPublic:
    return ProgressPublic(agv_id=report.agv_id, node=node, time=report.time,
                          late=round(report.late, 9), released=report.released,
                          retimed=report.retimed, route=route_public(fleet, report.route))
