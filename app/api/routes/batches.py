"""`/v1/maps/{map_id}/route-batches`: plan a wave of AGVs together, all or nothing.

A plain `def` endpoint (planning is CPU-bound: it runs in the thread pool). Each request of
the batch is read as `POST …/routes` reads one (`routes.plan_arguments`); the fleet plans
them in an order of its choosing (app/core/batch.py) and commits them as one change.
"""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from app.api.convert import route_public
from app.api.deps import FleetDep, StateDep
from app.api.openapi import problems
from app.api.routes.routes import plan_arguments
from app.core import InvalidRequest
from app.core.batch import BatchItem, naming
from app.schemas import BatchStatsPublic, RouteBatchCreate, RouteBatchPublic, RouteCreate

router = APIRouter(prefix="/v1/maps/{map_id}/route-batches", tags=["routes"])


def _item(fleet: FleetDep, index: int, body: RouteCreate) -> BatchItem:
    with naming(index, body.agv_id):
        if body.dry_run or body.replan:
            field = "dry_run" if body.dry_run else "replan"
            raise InvalidRequest(f"'{field}' is not taken per request in a batch: the "
                                 "batch's own `dry_run` decides, and a batch plans new "
                                 "routes (re-plan one with POST …/routes)")
        return BatchItem(**plan_arguments(fleet, body))


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    operation_id="plan_route_batch",
    response_description="Committed: every route of the batch, in the order of the requests.",
    summary="Plan and commit a batch of routes",
    description="Plans one route per request so that all are conflict-free with each "
    "other and with every window already held, and commits them all or none: `201` with "
    "`items` (in the order of the requests) and `stats`. Every AGV of the batch stands at "
    "its start until it leaves. The order of planning is the service's, aiming at the "
    "smallest sum of arrival times: the shortest travel first, changed when one does not "
    "fit (priority-based search: the AGV that failed is raised above one that blocks it); "
    "`stats.order` says which order fitted. Each request is checked as `POST "
    "…/routes` checks one (its problem names it: `index`). `dry_run: true` plans without "
    "committing and answers `200`. The batch has its own time budget "
    "(AGV_BATCH_MAX_SECONDS). Nothing is committed on any error.",
    responses={
        200: {"model": RouteBatchPublic, "description": "Dry run: the routes, not committed."},
        **problems(404, 409, 422, 503,
                   d409="`/problems/no-route`: no order fits every AGV; `agv_ids` names "
                   "those it could not fit. Or one request's own refusal "
                   "(`/problems/agv-bound`, `/problems/limit-reached`, …) with its "
                   "`index`. Nothing committed.",
                   d422="Validation failed (`/problems/validation-error`: an empty batch, "
                   "a bad field), an AGV named twice or a request's `dry_run`/`replan` "
                   "(`/problems/invalid-request`), an unknown node (`/problems/"
                   "unknown-node`, with the request's `index`).",
                   d503="`/problems/planning-budget-exceeded`: the batch ran out of its "
                   "budget (AGV_BATCH_MAX_SECONDS): `planned` (the most AGVs that fitted "
                   "in one order), `orders_tried`; nothing committed."),
    },
)
def plan_route_batch(body: RouteBatchCreate, fleet: FleetDep, state: StateDep,
                     response: Response) -> RouteBatchPublic:
    items = [_item(fleet, i, request) for i, request in enumerate(body.requests)]
    routes, found = fleet.plan_batch(items, body.dry_run, state.settings.batch_max_seconds)
    for route in routes:
        state.metrics.planned(route.stats)
    if body.dry_run:
        response.status_code = status.HTTP_200_OK
    stats = BatchStatsPublic(
        planned=len(found.planned), order=[p.route.agv_id for p in found.planned],
        orders_tried=found.orders_tried, searches=found.searches,
        sum_of_arrivals=found.sum_of_arrivals,
        latest_arrival=max(p.route.arrival_time for p in found.planned),
        planning_ms=round(found.elapsed_ms, 3))
    return RouteBatchPublic(items=[route_public(fleet, r) for r in routes], stats=stats)
