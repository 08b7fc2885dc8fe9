"""Route batches: a wave of planning requests planned together, and what they got."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from app.schemas.routes import ROUTE_EXAMPLE, RouteCreate, RoutePublic

__all__ = ["BatchStatsPublic", "RouteBatchCreate", "RouteBatchPublic"]

_SECOND: dict[str, Any] = {"agv_id": "AGV3", "start": 57, "goal": 4, "start_time": 0.0}

STATS_EXAMPLE: dict[str, Any] = {"planned": 2, "order": ["AGV2", "AGV3"], "orders_tried": 1,
                                 "searches": 4, "sum_of_arrivals": 19.75,
                                 "latest_arrival": 12.25, "planning_ms": 3.1}


class RouteBatchCreate(BaseModel):
    """Plan routes for several AGVs at once, all conflict-free with each other and with
    what is held (and commit them all, unless `dry_run`)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"requests": [{k: v for k, v in ROUTE_EXAMPLE.items() if k != "dry_run"}, _SECOND],
         "dry_run": False}]})

    requests: list[RouteCreate] = Field(
        min_length=1, description="One request per AGV (each AGV at most once), as `POST "
        "…/routes` takes it; each AGV stands at its start until it leaves. A request's own "
        "`dry_run` and `replan` must be false: the batch's `dry_run` decides, and a batch "
        "plans new routes.")
    dry_run: bool = Field(False, description="Plan without committing (answers 200).")


class BatchStatsPublic(BaseModel):
    """How the batch was planned."""

    model_config = ConfigDict(json_schema_extra={"examples": [STATS_EXAMPLE]})

    planned: int = Field(description="Routes planned (every request's).")
    order: list[str] = Field(description="The AGVs in the order they were planned (and "
                             "committed): each plans around those before it.")
    orders_tried: int = Field(description="Priority orders tried until every AGV fitted.")
    searches: int = Field(description="Route searches run (one per AGV for its "
                          "empty-map route, then one per AGV per order tried, from the "
                          "first position that changed).")
    sum_of_arrivals: float = Field(description="Sum of the routes' arrival times, s.")
    latest_arrival: float = Field(description="The latest arrival time, s (makespan).")
    planning_ms: float = Field(description="Time the batch's search took.")


class RouteBatchPublic(BaseModel):
    """The batch's routes, in the order of the requests."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"items": RoutePublic.model_config["json_schema_extra"]["examples"],  # type: ignore[index]
         "stats": STATS_EXAMPLE}]})

    items: list[RoutePublic]
    stats: BatchStatsPublic
