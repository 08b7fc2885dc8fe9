"""Reservations: the node windows the planner works around, and direct holds."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from app.schemas.common import AgvId, NodeId, Time, absent
from app.schemas.routes import WaitPublic

__all__ = ["ReservationCreate", "ReservationList", "ReservationPublic"]


class ReservationCreate(BaseModel):
    """A direct hold of a node for exactly `[start, end]` (no clearance added)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"agv_id": "forklift-3", "node": 20, "start": 10.0,
                                         "end": 25.0}]},
    )

    agv_id: AgvId = Field(description="Who holds it (a vehicle, a forklift, a crew).")
    node: NodeId
    start: Time | None = Field(None, description="Default: now on the server's clock.")
    end: Time | None = Field(None, description="Null or absent: no end.")


class ReservationPublic(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"id": "r-17", "kind": "route", "node": 4, "agv_id": "AGV1", "atime": 3.0,
                 "dtime": 3.0, "tNode": False, "start": 2.5, "end": 3.5},
                {"id": "r-18", "kind": "hold", "node": 14, "agv_id": "maintenance",
                 "atime": None, "dtime": None, "tNode": None, "start": 30.0, "end": 90.0,
                 "state": "pending", "waiting_for": [{"node": 14, "agv_id": "AGV1"}]},
            ]
        }
    )

    id: str
    kind: Literal["route", "idle", "hold", "closure"] = Field(
        description="`closure`: a closed node (its holder, `agv_id`, is the closure's id).")
    node: NodeId
    agv_id: str = Field(description="The holder.")
    atime: float | None = Field(description="Routes only: the vehicle's arrival.")
    dtime: float | None = Field(description="Routes only: its departure (null at the goal).")
    tNode: bool | None = Field(description="Routes only: stopped there.")
    start: float | None = Field(description="Held from (clearance included); null: always.")
    end: float | None = Field(description="Held until; null: no end.")
    # Route and idle windows keep v1's shape: no `state`/`waiting_for` keys at all.
    state: Literal["pending", "active"] | None = Field(
        None, exclude_if=absent, description="Holds only: `pending` while windows ordered "
        "before it at its node are not yet passed (it then moves along with them, keeping "
        "its length), `active` once it is in force (`hold.active`). Absent on route and "
        "idle windows.")
    waiting_for: list[WaitPublic] | None = Field(
        None, exclude_if=absent,
        description="Holds only: what a pending hold waits for (empty when active).")


class ReservationList(BaseModel):
    items: list[ReservationPublic]
