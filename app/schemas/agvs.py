"""AGVs: idle at a node, or bound to the goal of their route; progress along a route."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.schemas.common import Heading, NodeId, Time
from app.schemas.maps import VehicleCreate
from app.schemas.routes import RoutePublic

__all__ = [
    "AgvCreate",
    "AgvList",
    "AgvPublic",
    "AgvUpdate",
    "ClockCreate",
    "ClockPublic",
    "DelayCreate",
    "ProgressCreate",
    "ProgressPublic",
    "Vda5050Binding",
]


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
    vehicle: VehicleCreate | None = Field(
        None, description="Mixed fleets: this AGV's own vehicle profile from now on (it "
        "keeps it until changed); absent: the one it has, or the map's.")
    movable: bool | None = Field(
        None, description="Whether the service may move it out of the way while it stands "
        "idle (maps with `idle_agvs: make_way`); absent: as it was (a new AGV: false).")


class Vda5050Binding(BaseModel):
    """The VDA 5050 vehicle an AGV is: its topics are
    `{interface_name}/v2/{manufacturer}/{serial_number}/...`."""

    model_config = ConfigDict(extra="forbid")

    manufacturer: str = Field(min_length=1, max_length=128, pattern=r"^[^/#+]+$")
    serial_number: str = Field(min_length=1, max_length=128, pattern=r"^[^/#+]+$")


class AgvUpdate(BaseModel):
    """Change an AGV's attributes, not its route or windows."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [
            {"movable": True},
            {"vda5050": {"manufacturer": "acme", "serial_number": "A1"}},
            {"connection": "ONLINE", "last_error": None}]})

    movable: bool | None = Field(
        None, description="Whether the service may move it out of the way while it stands "
        "idle (maps with `idle_agvs: make_way`). Absent: unchanged.")
    vda5050: Vda5050Binding | None = Field(
        None, description="Binds the AGV to a VDA 5050 vehicle, driven by the bridge "
        "(`agv-planner vda5050`); `confirmed` maps only (`422` elsewhere). Null unbinds; "
        "absent: unchanged.")
    connection: Literal["ONLINE", "OFFLINE", "CONNECTIONBROKEN"] | None = Field(
        None, description="The bound vehicle's last VDA 5050 connection state (written by "
        "the bridge; event `agv.connection`). Absent: unchanged.")
    last_error: str | None = Field(
        None, max_length=2000, description="The last order rejection the bound vehicle "
        "reported (written by the bridge; null clears it). Absent: unchanged.")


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
    movable: bool = Field(False, description="The service may move it out of the way while "
                          "it stands idle (maps with `idle_agvs: make_way`).")
    vda5050: Vda5050Binding | None = Field(
        None, description="The VDA 5050 vehicle it is bound to (null: none).")
    connection: Literal["ONLINE", "OFFLINE", "CONNECTIONBROKEN"] | None = Field(
        None, description="The bound vehicle's last VDA 5050 connection state (null: none "
        "seen, or not bound).")
    last_error: str | None = Field(
        None, description="The last order rejection the bound vehicle reported.")


class AgvList(BaseModel):
    items: list[AgvPublic]


class ProgressCreate(BaseModel):
    """The AGV reached `node` (step `step` of its route) at `time`; or, with `time` alone,
    the clock moved (timetable maps: the windows that ended by then are freed, v1)."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"node": 14, "time": 7.2, "step": 5},
                                                        {"node": 5}, {"time": 12.0}]}
    )

    node: NodeId | None = None
    time: Time | None = Field(None, description="When it got there (required with `node` on "
                              "confirmed maps; timetable maps: unknown, nothing re-timed).")
    step: int | None = Field(None, ge=0, description="Index into the route's `steps`; "
                             "needed where the rest of the route visits the node twice.")
    heading: float | None = Field(
        None, ge=-10.0, le=10.0, allow_inf_nan=False, description="The vehicle's heading "
        "there as it reports it (VDA 5050 `agvPosition.theta`, radians): the first node's "
        "`theta` of its next order. Absent: unknown.")

    @model_validator(mode="after")
    def _one(self) -> ProgressCreate:
        if self.node is None and self.time is None:
            raise ValueError("give 'node' (with 'time') or 'time'")
        if self.node is None and self.step is not None:
            raise ValueError("'step' goes with 'node'")
        return self


class DelayCreate(BaseModel):
    """The AGV stands at `node` and cannot leave before `until` (null: broken down)."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"node": 14, "until": 12.0},
                                                        {"until": None}]}
    )

    node: NodeId | None = Field(None, description="Its last reported node by default, or a "
                                "later released step it stopped at.")
    until: Time | None = Field(description="Null: a breakdown, it holds the node with no end "
                               "until a delay with a finite `until` or a report beyond it.")


class ClockCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"time": 42.0}]})

    time: Time


class ClockPublic(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"map_id": "hall-a",
                                                               "time": 42.0}]})

    map_id: str
    time: float | None = Field(description="The map's clock; null before any report.")


class ProgressPublic(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"agv_id": "AGV2", "node": 5, "time": 7.2,
                                         "late": 0.7, "released": 2, "retimed": ["AGV3"],
                                         "route": None}]}
    )

    agv_id: str
    node: NodeId | None = Field(None, description="Where it stands (absent for `time` alone).")
    time: float | None = Field(None, description="The report's time (delay: the map's clock).")
    late: float = Field(0.0, description="Seconds behind the timetable at that node (0 if on "
                        "time or early).")
    released: int = Field(description="Windows freed (v1's name).")
    retimed: list[str] = Field(default_factory=list, description="AGVs whose timetables "
                               "changed.")
    route: RoutePublic | None = Field(None, description="The AGV's route now.")
