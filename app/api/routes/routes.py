"""`/v1/maps/{map_id}/routes`: plan (and commit) routes, read them, release them.

Planning is CPU-bound: these are plain `def` endpoints, run in the thread pool, so the
event loop never waits for a search. The map's own lock makes plan-validate-commit one
step; nothing here locks more than that one map.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Annotated, Any, Literal
from urllib.parse import quote

from fastapi import APIRouter, Query, Response, status

from app.api.convert import route_public, vehicle_profile
from app.api.deps import AgvIdPath, FleetDep, StateDep, resolve_node
from app.api.openapi import problems
from app.core import UNSET, Fleet
from app.core.route import Route
from app.schemas import (
    NodePositionPublic,
    OrderEdgePublic,
    OrderNodePublic,
    OrderPublic,
    RouteCommitted,
    RouteCreate,
    RouteList,
    RoutePublic,
)

router = APIRouter(prefix="/v1/maps/{map_id}/routes", tags=["routes"])


def plan_arguments(fleet: Fleet, body: RouteCreate) -> dict[str, Any]:
    """What `Fleet.plan` is asked for a request (a route batch builds each of its requests
    here too, so a field of RouteCreate reaches both)."""
    heading = body.start_heading if "start_heading" in body.model_fields_set else UNSET
    if body.start is not None:
        start = resolve_node(fleet, body.start)
    elif body.replan:  # where a re-plan starts: the route's last released step
        route = fleet.route(body.agv_id)
        start = fleet.map.node_ids[route.steps[route.released_until].node]
    else:
        start = fleet.standing_node(body.agv_id)
    return {"agv_id": body.agv_id, "start": start,
            "goal": resolve_node(fleet, body.goal), "start_time": body.start_time,
            "start_heading": heading, "algorithm": body.algorithm,
            "heuristic": body.heuristic, "vehicle": vehicle_profile(body.vehicle)}


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    operation_id="plan_route",
    response_description="Committed: the route (`Location` names it).",
    summary="Plan and commit a route",
    description="Plans the earliest-arriving conflict-free route for one AGV against every "
    "window already held (`sipp`, complete and optimal; or the paper's rules, `paper`) and "
    "commits it: `201`, `Location: /v1/maps/{map_id}/routes/{agv_id}`. `dry_run: true` "
    "plans without committing and answers `200` with the same body. An AGV that already "
    "holds a route must start at its goal, no earlier than its arrival (its heading "
    "defaults to the one it arrived with); an idle AGV at its idle node. On a `confirmed` "
    "map an AGV on its way gets its next route after its goal is reported, or re-plans "
    "this one with `replan: true` (from its `released_until` step). The route carries "
    "its release: `released_until`, `waiting_for`, `blocked`. Without `start` a known AGV "
    "starts where it stands. On a map with `idle_agvs: make_way`, movable idle AGVs on the "
    "goal or in the way are moved with the request when that makes it arrive earlier: "
    "`made_way` lists their routes (`reason: make_way`, `for_agv`), committed with it. "
    "Nothing is committed on any error.",
    responses={
        200: {"model": RouteCommitted, "description": "Dry run: the route, not committed."},
        **problems(404, 409, 422, 503,
                   d409="`/problems/no-route` (no conflict-free route, or the goal can "
                   "never be reached), `/problems/agv-bound` (the AGV must start where "
                   "and when it is bound), `/problems/route-rejected` (the `paper` "
                   "algorithm's route failed validation), `/problems/limit-reached` (AGVs "
                   "per map). Nothing committed.",
                   d503="`/problems/planning-budget-exceeded`: the search ran out of its "
                   "budget (`expanded`, `elapsed_ms`); nothing committed."),
    },
)
def plan_route(body: RouteCreate, fleet: FleetDep, state: StateDep,
               response: Response) -> RouteCommitted:
    answer = fleet.request_route(**plan_arguments(fleet, body), dry_run=body.dry_run,
                                 replan=body.replan)
    route = answer.route
    state.metrics.planned(route.stats)
    for moved in answer.made_way:
        state.metrics.planned(moved.stats)
    if body.dry_run:
        response.status_code = status.HTTP_200_OK
    else:
        response.headers["Location"] = (
            f"/v1/maps/{fleet.map_id}/routes/{quote(body.agv_id, safe='')}")
    return RouteCommitted(**dict(route_public(fleet, route)),
                          made_way=[route_public(fleet, r) for r in answer.made_way])


@router.get(
    "",
    operation_id="list_routes",
    response_description="The committed routes.",
    summary="List the committed routes",
    description="Every route committed on the map and not yet released, as "
    "`{\"items\": [...]}`.",
    responses=problems(404, 422),
)
def list_routes(fleet: FleetDep) -> RouteList:
    return RouteList(items=[route_public(fleet, r) for r in fleet.all_routes()])


@router.get(
    "/{agv_id}",
    operation_id="get_route",
    response_description="The route.",
    summary="Read an AGV's route",
    description="The AGV's committed route (`404` if it has none).",
    responses=problems(404, 422),
)
def get_route(agv_id: AgvIdPath, fleet: FleetDep) -> RoutePublic:
    return route_public(fleet, fleet.route(agv_id))


@router.delete(
    "/{agv_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    operation_id="release_route",
    response_description="Released: the AGV holds nothing.",
    summary="Release an AGV's route",
    description="Cancels the order. Timetable maps: every window of the route is released "
    "and the AGV holds nothing. Confirmed maps (positive confirmation): the route is cut at "
    "its stop point — its breakdown node, else its `released_until` step — and everything "
    "beyond is freed; the AGV goes on reporting up to that step and then stands idle there "
    "(an AGV bound to a VDA 5050 vehicle: always at its `released_until` step, and the "
    "bridge sends the update without a horizon). `?stop=now` (a bound AGV only, `422` "
    "otherwise): the bridge sends the vehicle `cancelOrder` instead; it stops where it is, "
    "and what was released stays held until it reports or an operator puts it where it "
    "stands (`PUT …/agvs/{agv_id}`). (A vehicle found standing somewhere is `PUT` idle at "
    "that node instead.)",
    responses=problems(404, 422),
)
def release_route(agv_id: AgvIdPath, fleet: FleetDep,
                  stop: Annotated[Literal["now"] | None, Query(
                      description="`now`: send the bound VDA 5050 vehicle `cancelOrder`."
                  )] = None) -> Response:
    fleet.release_route(agv_id, stop_now=stop == "now")
    return Response(status_code=status.HTTP_204_NO_CONTENT)


def _theta(heading_in: float | None, heading_out: float | None) -> float | None:
    """Our heading (degrees CCW from +x) as VDA 5050 theta: radians in (-pi, pi]."""
    degrees = heading_out if heading_out is not None else heading_in
    if degrees is None:
        return None
    radians = math.radians(degrees % 360.0)
    return radians - 2 * math.pi if radians > math.pi else radians


def _order(fleet: Fleet, route: Route, update: int, first: int, released_until: int,
           manufacturer: str, serial_number: str) -> OrderPublic:
    """Update `update` of the route's order: nodes and edges from step `first`, released up
    to step `released_until`. sequenceId 2k for step k, 2k + 1 for the edge leaving it."""
    wmap = fleet.map
    ids = wmap.node_ids
    steps = route.steps
    nodes = [
        OrderNodePublic(
            nodeId=str(ids[st.node]), sequenceId=2 * k, released=k <= released_until,
            nodePosition=NodePositionPublic(x=wmap.xs[st.node], y=wmap.ys[st.node],
                                            theta=_theta(st.heading_in, st.heading_out),
                                            mapId=fleet.map_id))
        for k, st in enumerate(steps) if k >= first
    ]
    if first == 0 and route.agv_id in fleet.links:
        # A VDA 5050 vehicle refuses an order whose first theta is not its own: the
        # heading it last reported, else none (the route's may be the one it leaves with).
        position = nodes[0].nodePosition
        position.theta = fleet.reported_heading.get(route.agv_id)
    edges = []
    for k in range(first, len(steps) - 1):
        tail, head = steps[k].node, steps[k + 1].node
        arc = wmap.arc_between(tail, head)
        length = arc.length if arc is not None else math.hypot(
            wmap.xs[head] - wmap.xs[tail], wmap.ys[head] - wmap.ys[tail])
        edges.append(OrderEdgePublic(
            edgeId=f"{ids[tail]}-{ids[head]}", sequenceId=2 * k + 1,
            released=k + 1 <= released_until, startNodeId=str(ids[tail]),
            endNodeId=str(ids[head]), maxSpeed=fleet.profile.speed, length=length))
    timestamp = datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")
    return OrderPublic(headerId=update, timestamp=timestamp, version="2.0.0",
                       manufacturer=manufacturer, serialNumber=serial_number,
                       orderId=route.order_id or f"{route.agv_id}-0", orderUpdateId=update,
                       nodes=nodes, edges=edges)


@router.get(
    "/{agv_id}/order",
    operation_id="get_route_order",
    response_model=OrderPublic,
    # A node whose heading is unknown carries no theta: the 2.0 schema wants a number.
    response_model_exclude_none=True,
    response_description="The VDA 5050 order (update 0), or update N + 1 with `after_update`.",
    summary="Read an AGV's route as a VDA 5050 order",
    description="The AGV's route as the VDA 5050 2.x order first sent for it: "
    "`orderUpdateId` 0, every node (`sequenceId` 0, 2, 4, …) and edge (1, 3, …) from step "
    "0, `released` up to the route's `released_until` step now. One `orderId` per route: a "
    "new route is a new order. `?after_update=N` answers update N + 1 once the base has "
    "grown since update N: it starts at update N's last released node (the stitching "
    "node) and lists the nodes and edges from there; `204` if nothing changed. The service "
    "remembers what each update released; asking again after N answers the same update "
    "N + 1. `404` if the AGV has no route or update N was never sent.",
    responses={
        204: {"description": "Nothing released since update N: no new update."},
        **problems(404, 422),
    },
)
def get_route_order(
    agv_id: AgvIdPath,
    fleet: FleetDep,
    state: StateDep,
    after_update: Annotated[int | None, Query(
        ge=0, description="The last `orderUpdateId` the vehicle has: answer the next one."
    )] = None,
    manufacturer: Annotated[str | None, Query(
        max_length=128, description="VDA 5050 `manufacturer` (default: the service's "
        "`AGV_VDA_MANUFACTURER`).")] = None,
    serial_number: Annotated[str | None, Query(
        alias="serialNumber", max_length=128,
        description="VDA 5050 `serialNumber` (default: the AGV id).")] = None,
) -> OrderPublic | Response:
    maker = state.settings.vda_manufacturer if manufacturer is None else manufacturer
    serial = agv_id if serial_number is None else serial_number
    found = fleet.order_update(agv_id, after_update)
    if found is None:
        return Response(status_code=status.HTTP_204_NO_CONTENT)
    return _order(fleet, found.route, found.update_id, found.first, found.released, maker,
                  serial)
