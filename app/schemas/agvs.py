"""AGVs: idle at a node, or bound to the goal of their route; progress along a route."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.schemas.common import Heading, NodeId, Time

__all__ = ["AgvCreate", "AgvList", "AgvPublic", "ProgressCreate", "ProgressPublic"]


class AgvCreate(BaseModel):
    """The AGV stands idle at `node` and holds it with no end."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"node": 12, "heading": "E", "since": 0.0}]},
    )

    node: NodeId
    heading: Heading | None = Field(None, description="Null: unknown (any, no rotation).")
    since: Time | None = Field(None, description="Absent or null: it has stood there all "
                               "along (holds the node at every time).")


class AgvPublic(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"agv_id": "AGV7", "map_id": "paper-8x8", "state": "idle", "node": 12,
                 "heading": "E", "since": 0.0, "reservation_id": "r-3"}
            ]
        }
    )

    agv_id: str
    map_id: str
    state: Literal["idle", "routed"] = Field(
        description="`idle`: stands at `node`; `routed`: holds a route and is bound to its "
        "goal `node` from `since` (its arrival).")
    node: NodeId
    heading: Heading | None
    since: float | None = Field(description="Idle: since when (null: all along); routed: "
                                "the arrival at the goal.")
    reservation_id: str | None = Field(description="The window that holds `node` with no end.")


class AgvList(BaseModel):
    items: list[AgvPublic]


class ProgressCreate(BaseModel):
    """Exactly one of `node` (reached on its route) and `time` (reached on its route)."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"node": 5}, {"time": 12.0}]}
    )

    node: NodeId | None = None
    time: Time | None = None

    @model_validator(mode="after")
    def _one(self) -> ProgressCreate:
        if (self.node is None) == (self.time is None):
            raise ValueError("give exactly one of 'node' and 'time'")
        return self


class ProgressPublic(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"agv_id": "AGV2", "node": 5, "released": 8}]}
    )

    agv_id: str
    node: NodeId | None = Field(None, description="As asked (absent when `time` was given).")
    time: float | None = Field(None, description="As asked (absent when `node` was given).")
    released: int = Field(description="Windows released.")
