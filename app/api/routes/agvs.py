"""`/v1/maps/{map_id}/agvs`: idle AGVs, progress along routes, removal."""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from app.api.convert import agv_public, routed_agv_public
from app.api.deps import AgvIdPath, FleetDep, resolve_node
from app.api.errors import ApiProblem
from app.api.openapi import problems
from app.schemas import AgvCreate, AgvList, AgvPublic, ProgressCreate, ProgressPublic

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
    with fleet.lock:
        idle = list(fleet.idle.values())
        routes = list(fleet.routes.values())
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
    with fleet.lock:
        idle = fleet.idle.get(agv_id)
        route = fleet.routes.get(agv_id)
    if idle is not None:
        return agv_public(fleet, idle)
    if route is not None:
        return routed_agv_public(fleet, route)
    raise ApiProblem("not-found", f"AGV {agv_id!r} is not on map {fleet.map_id!r}")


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
    idle = fleet.set_idle(agv_id, node, body.heading, body.since)
    return agv_public(fleet, idle)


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
    response_description="What was released.",
    summary="Report progress along a route",
    description="The AGV has reached `node` on its route (or the time `time`): the windows "
    "of the steps and lanes before it (or that end by then) are released; the window of "
    "the node it stands on, and all after, stay. `404` when the AGV has no route, `422` "
    "when the node is not on (the rest of) its route.",
    response_model_exclude_none=True,
    responses=problems(404, 422),
)
def report_progress(agv_id: AgvIdPath, body: ProgressCreate,
                    fleet: FleetDep) -> ProgressPublic:
    if body.node is not None:
        node = resolve_node(fleet, body.node)
        released = fleet.progress(agv_id, node=node)
        return ProgressPublic(agv_id=agv_id, node=node, released=released)
    released = fleet.progress(agv_id, at_time=body.time)
    return ProgressPublic(agv_id=agv_id, time=body.time, released=released)
