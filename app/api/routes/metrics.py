"""`/metrics`: the service's metrics in Prometheus' text format (app/api/metrics.py)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from app.api.deps import StateDep

router = APIRouter(tags=["operations"])


@router.get(
    "/metrics",
    operation_id="get_metrics",
    summary="Metrics for Prometheus",
    description="Prometheus text format: HTTP requests by route template and status "
    "(`agv_http_requests_total`), their latency (`agv_http_request_duration_seconds`), "
    "problem answers by type (`agv_problems_total`), planning time and expanded states per "
    "route request by algorithm and heuristic (`agv_planning_seconds`, "
    "`agv_planning_expanded_states`), and per map the windows, AGVs and routes held and "
    "the routes re-timed (`agv_windows`, `agv_agvs`, `agv_routes`, `agv_retimings_total`). "
    "Behind `AGV_API_KEYS` like `/v1` (scrape with a bearer token).",
    response_class=Response,
    responses={200: {"description": "The metrics.", "content": {CONTENT_TYPE_LATEST: {
        "example": "agv_routes{map=\"paper-8x8\"} 3.0\n"}}}},
)
async def get_metrics(state: StateDep) -> Response:
    return Response(generate_latest(state.metrics.registry), media_type=CONTENT_TYPE_LATEST)
