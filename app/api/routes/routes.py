"""`/v1/maps/{map_id}/routes`: plan (and commit) routes, read them, release them.

Planning is CPU-bound: these are plain `def` endpoints, run in the thread pool, so the
event loop never waits for a search. The map's own lock makes plan-validate-commit one
step; nothing here locks more than that one map.
"""

from __future__ import annotations

from urllib.parse import quote

from fastapi import APIRouter, Response, status

from app.api.convert import route_public
from app.api.deps import AgvIdPath, FleetDep, resolve_node
from app.api.errors import ApiProblem
from app.api.openapi import problems
from app.core import UNSET
from app.schemas import RouteCreate, RouteList, RoutePublic

router = APIRouter(prefix="/v1/maps/{map_id}/routes", tags=["routes"])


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
    "its release: `released_until`, `waiting_for`, `blocked`. Nothing is committed on any "
    "error.",
    responses={
        200: {"model": RoutePublic, "description": "Dry run: the route, not committed."},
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
def plan_route(body: RouteCreate, fleet: FleetDep, response: Response) -> RoutePublic:
    start = resolve_node(fleet, body.start)
    goal = resolve_node(fleet, body.goal)
    heading = body.start_heading if "start_heading" in body.model_fields_set else UNSET
    route = fleet.plan(body.agv_id, start, goal, body.start_time, heading, body.algorithm,
                       body.heuristic, body.dry_run, replan=body.replan)
    if body.dry_run:
        response.status_code = status.HTTP_200_OK
    else:
        response.headers["Location"] = (
            f"/v1/maps/{fleet.map_id}/routes/{quote(body.agv_id, safe='')}")
    return route_public(fleet, route)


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
    with fleet.lock:  # re-timing changes routes in place
        return RouteList(items=[route_public(fleet, r) for r in fleet.routes.values()])


@router.get(
    "/{agv_id}",
    operation_id="get_route",
    response_description="The route.",
    summary="Read an AGV's route",
    description="The AGV's committed route (`404` if it has none).",
    responses=problems(404, 422),
)
def get_route(agv_id: AgvIdPath, fleet: FleetDep) -> RoutePublic:
    with fleet.lock:
        route = fleet.routes.get(agv_id)
        if route is None:
            raise ApiProblem("not-found",
                             f"AGV {agv_id!r} has no route on map {fleet.map_id!r}")
        return route_public(fleet, route)


@router.delete(
    "/{agv_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    operation_id="release_route",
    response_description="Released: the AGV holds nothing.",
    summary="Release an AGV's route",
    description="Cancels the order. Timetable maps: every window of the route is released "
    "and the AGV holds nothing. Confirmed maps (positive confirmation): the route is cut at "
    "its stop point — its breakdown node, else its `released_until` step — and everything "
    "beyond is freed; the AGV goes on reporting up to that step and then stands idle there. "
    "(A vehicle found standing somewhere is `PUT` idle at that node instead.)",
    responses=problems(404, 422),
)
def release_route(agv_id: AgvIdPath, fleet: FleetDep) -> Response:
    fleet.release_route(agv_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
