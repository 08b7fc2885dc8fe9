"""`/v1/maps/{map_id}/reservations`: the node windows, and direct holds."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response, status

from app.api.convert import reservation_public
from app.api.deps import FleetDep, resolve_node
from app.api.openapi import problems
from app.schemas import ReservationCreate, ReservationList, ReservationPublic
from app.schemas.common import MAX_ABS_TIME

router = APIRouter(prefix="/v1/maps/{map_id}/reservations", tags=["reservations"])

ReservationIdPath = Annotated[str, Path(description="A reservation id (`r-17`).",
                                        min_length=1, max_length=64)]
# Query strings are text: the lax float of `Time` (no Strict), same bounds.
QueryTime = Annotated[float | None, Query(ge=-MAX_ABS_TIME, le=MAX_ABS_TIME,
                                          allow_inf_nan=False,
                                          description="Seconds on the map's clock.")]


@router.get(
    "",
    operation_id="list_reservations",
    response_description="The node windows, sorted by start.",
    summary="List the node windows",
    description="Every node window held on the map — `route`, `idle` or `hold` — sorted by "
    "start. Filters combine: `node` (matched against the map's ids; on a grid, as the "
    "integer), `agv_id` (the holder), `start`/`end` (windows that overlap or touch that "
    "span). `start`/`end` in the answer are the held window (clearance included; `null`: "
    "since always / no end), `atime`/`dtime` the vehicle's own times (routes only).",
    responses=problems(404, 422),
)
def list_reservations(
    fleet: FleetDep,
    node: Annotated[str | None, Query(max_length=128, description="A node id.")] = None,
    agv_id: Annotated[str | None, Query(max_length=128, description="A holder.")] = None,
    start: QueryTime = None,
    end: QueryTime = None,
) -> ReservationList:
    node_id = None if node is None else resolve_node(fleet, node)
    windows = fleet.windows(node_id, agv_id, start, end)
    return ReservationList(items=[reservation_public(fleet, w) for w in windows])


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    operation_id="create_hold",
    response_description="Held: the reservation (`Location` names it).",
    summary="Hold a node directly",
    description="Reserves a node for exactly `[start, end]` (no clearance added; `end` "
    "`null`: no end) for a holder that is not planned here — a manually driven forklift, "
    "a maintenance stop. The planner treats it like any other window. `409` if it "
    "overlaps a window someone else holds.",
    responses=problems(404, 409, 422),
)
def create_hold(body: ReservationCreate, fleet: FleetDep,
                response: Response) -> ReservationPublic:
    node = resolve_node(fleet, body.node)
    start = fleet.clock() if body.start is None else body.start
    window = fleet.add_hold(body.agv_id, node, start, body.end)
    response.headers["Location"] = f"/v1/maps/{fleet.map_id}/reservations/{window.id}"
    return reservation_public(fleet, window)


@router.get(
    "/{reservation_id}",
    operation_id="get_reservation",
    response_description="The reservation.",
    summary="Read a node window",
    description="One node window by id, of any kind.",
    responses=problems(404, 422),
)
def get_reservation(reservation_id: ReservationIdPath, fleet: FleetDep) -> ReservationPublic:
    return reservation_public(fleet, fleet.reservation(reservation_id))


@router.delete(
    "/{reservation_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    operation_id="delete_hold",
    response_description="Removed.",
    summary="Remove a direct hold",
    description="Removes a direct hold. Route and idle windows go with their route or AGV "
    "(`DELETE` the route or the AGV): `409` if asked here.",
    responses=problems(404, 409, 422),
)
def delete_hold(reservation_id: ReservationIdPath, fleet: FleetDep) -> Response:
    fleet.remove_hold(reservation_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
