"""Closures: nodes and lanes nobody may use for a span (a spill, maintenance)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from app.schemas.common import AgvId, NodeId, Time
from app.schemas.routes import WaitPublic

__all__ = ["ClosureCreate", "ClosureList", "ClosurePublic"]

LaneEnds = list[NodeId]


class ClosureCreate(BaseModel):
    """Close nodes and lanes for `[start, end]` (`end` null or absent: until reopened)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [
            {"nodes": [20], "lanes": [[12, 13]], "start": 30.0, "end": None,
             "reason": "spill in aisle 3", "replan": True}]},
    )

    nodes: list[NodeId] = Field(default_factory=list, max_length=10_000,
                                description="Nodes closed.")
    lanes: list[LaneEnds] = Field(
        default_factory=list, max_length=10_000,
        description="Lanes closed, each as its two end nodes `[a, b]` (both directions).")
    start: Time | None = Field(None, description="Default: now on the server's clock.")
    end: Time | None = Field(None, description="Null or absent: until it is reopened "
                             "(`DELETE`).")
    reason: str = Field("", max_length=500, description="Why (shown to operators).")
    replan: bool = Field(
        False, description="Re-plan every affected route around the closure, each from its "
        "`released_until` step to its goal, all of them or the closure is refused (`409`).")


class ClosurePublic(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "c-1", "nodes": [20], "lanes": [[12, 13]], "start": 30.0, "end": None,
         "reason": "spill in aisle 3", "state": "pending",
         "waiting_for": [{"node": 20, "agv_id": "AGV1"}], "affected": ["AGV1", "AGV4"],
         "replanned": ["AGV4"]}]})

    id: str = Field(description="`c-1`, `c-2`, … per map.")
    nodes: list[NodeId]
    lanes: list[LaneEnds]
    start: float
    end: float | None = Field(description="Null: until it is reopened.")
    reason: str
    state: Literal["pending", "active"] = Field(
        description="`pending` while a part waits for windows before it there that are "
        "released (or standing) and not yet passed — a vehicle may be on its way —, "
        "`active` once every part is in force (`closure.active`).")
    waiting_for: list[WaitPublic] = Field(description="What its parts wait for (empty: "
                                          "active).")
    affected: list[AgvId] = Field(description="AGVs whose committed windows met it when it "
                                  "was placed.")
    replanned: list[AgvId] = Field(description="AGVs whose routes were re-planned around "
                                   "it (`replan`).")


class ClosureList(BaseModel):
    items: list[ClosurePublic]
