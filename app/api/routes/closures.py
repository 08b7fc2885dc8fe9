"""`/v1/maps/{map_id}/closures`: close nodes and lanes (a spill, maintenance), reopen them.

Adding a closure may re-plan routes (`replan`): a plain `def` endpoint, run in the thread
pool like planning.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response, status

from app.api.convert import closure_public
from app.api.deps import FleetDep, resolve_node
from app.api.errors import ApiProblem
from app.api.openapi import problems
from app.schemas import ClosureCreate, ClosureList, ClosurePublic

router = APIRouter(prefix="/v1/maps/{map_id}/closures", tags=["closures"])

ClosureIdPath = Annotated[str, Path(description="A closure id (`c-1`).", min_length=1,
                                    max_length=64)]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    operation_id="create_closure",
    response_description="Closed: the closure (`Location` names it).",
    summary="Close nodes and lanes",
    description="Closes nodes and lanes (both directions) from `start` (default: now) until "
    "`end` (`null`: until `DELETE`). Each part takes its place in its node's (lane's) "
    "passing order on its own, like a hold: it waits (`pending`) for the steps there that "
    "are released and not yet passed — a vehicle may be on its way — and for a vehicle "
    "standing there, then holds; the closure is `active` (`closure.active`) once every part "
    "is. Unreleased steps that meet it are re-timed after its end, or `blocked` by an "
    "open-ended one; nothing plans through it afterwards. `affected` names the AGVs whose "
    "windows met it. With `replan: true` the affected routes are re-planned around it, "
    "each from its `released_until` step to its goal, all in one step — or the closure is "
    "refused with `409 /problems/closure-refused` naming them (`agv_ids`), and nothing "
    "changes. Events `closure.added`, `closure.active`.",
    responses=problems(404, 409, 422, 503,
                       d409="`/problems/closure-refused`: some affected routes cannot be "
                       "re-planned around it (`agv_ids`); nothing changed.",
                       d503="`/problems/planning-budget-exceeded` (a re-plan) or the state "
                       "store; nothing changed."),
)
def create_closure(body: ClosureCreate, fleet: FleetDep, response: Response) -> ClosurePublic:
    nodes = [resolve_node(fleet, n) for n in body.nodes]
    lanes = []
    for i, ends in enumerate(body.lanes):
        if len(ends) != 2:
            raise ApiProblem("invalid-request",
                             f"lanes[{i}]: a lane is named by its two end nodes, [a, b]")
        lanes.append((resolve_node(fleet, ends[0]), resolve_node(fleet, ends[1])))
    start = fleet.clock() if body.start is None else body.start
    closure = fleet.add_closure(nodes, lanes, start, body.end, body.reason, body.replan)
    response.headers["Location"] = f"/v1/maps/{fleet.map_id}/closures/{closure.id}"
    return closure_public(fleet, closure)


@router.get(
    "",
    operation_id="list_closures",
    response_description="The closures, by id.",
    summary="List the closures",
    description="Every closure on the map, pending or active (a closure stays until it is "
    "reopened, also once its `end` has passed).",
    responses=problems(404, 422),
)
def list_closures(fleet: FleetDep) -> ClosureList:
    return ClosureList(items=[closure_public(fleet, c) for c in fleet.all_closures()])


@router.get(
    "/{closure_id}",
    operation_id="get_closure",
    response_description="The closure.",
    summary="Read a closure",
    description="One closure: its parts, state and what it waits for.",
    responses=problems(404, 422),
)
def get_closure(closure_id: ClosureIdPath, fleet: FleetDep) -> ClosurePublic:
    return closure_public(fleet, fleet.closure(closure_id))


@router.delete(
    "/{closure_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    operation_id="delete_closure",
    response_description="Reopened.",
    summary="Reopen (remove a closure)",
    description="Reopens the closure's nodes and lanes: routes blocked by it go on, routes "
    "waiting for it are released as the order allows. Event `closure.removed`.",
    responses=problems(404, 422),
)
def delete_closure(closure_id: ClosureIdPath, fleet: FleetDep) -> Response:
    fleet.remove_closure(closure_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
