"""Routes: the planning request and the committed (or dry-run) route."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.schemas.common import AgvId, Heading, NodeId, Time, absent
from app.schemas.maps import VehicleCreate

__all__ = ["BlockedPublic", "PlanStatsPublic", "RouteCommitted", "RouteCreate", "RouteList",
           "RoutePublic", "StepPublic", "WaitPublic"]

ROUTE_EXAMPLE: dict[str, Any] = {"agv_id": "AGV2", "start": 1, "goal": 8, "start_time": 0.0,
                 "start_heading": "E", "algorithm": "sipp", "heuristic": "exact",
                 "dry_run": False}

Algorithm = Literal["sipp", "paper"]
HeuristicName = Literal["exact", "paper", "manhattan", "euclidean"]


class RouteCreate(BaseModel):
    """Plan a route for one AGV (and commit it, unless `dry_run`)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [ROUTE_EXAMPLE]})

    agv_id: AgvId
    start: NodeId | None = Field(
        None, description="Absent: where the AGV stands (its idle node, or its route's "
        "goal): the AGV must be known to the map.")
    goal: NodeId
    start_time: Time | None = Field(
        None, description="Default: now on the server's clock (Unix seconds).")
    start_heading: Heading | None = Field(
        None, description="Absent or null: any heading, no rotation needed; for an AGV "
        "that already holds a route, absent means the heading it arrived with.")
    algorithm: Algorithm = Field(
        "sipp", description="`sipp`: complete and optimal; `paper`: the paper's greedy "
        "rules, for comparison (its routes are validated before commit).")
    heuristic: HeuristicName = "exact"
    dry_run: bool = Field(False, description="Plan without committing (answers 200).")
    replan: bool = Field(
        False, description="Re-plan the AGV's route in progress: the new route starts at "
        "its `released_until` step (`start` must be that node; `start_time` is its planned "
        "arrival there, whatever is given), keeps the released steps and replaces the rest.")
    vehicle: VehicleCreate | None = Field(
        None, description="Mixed fleets: this AGV's own vehicle profile from now on (it "
        "keeps it until changed); absent: the one it has, or the map's. Its planning "
        "clearance may not exceed the map's. `length` is the map's business: leave it out.")


class WaitPublic(BaseModel):
    """What a step waits for: the window of another holder before it at a node (or lane).
    Only the keys that apply are sent (`{"node", "agv_id"}` as the contract writes it, not
    five keys with nulls)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"node": 14, "agv_id": "AGV1"}]})

    node: NodeId | None = Field(None, exclude_if=absent)
    lane: list[NodeId] | None = Field(None, exclude_if=absent,
                                      description="`[from, to]` of the other's "
                                      "traversal (timetable maps).")
    agv_id: str | None = Field(None, exclude_if=absent)
    hold_id: str | None = Field(None, exclude_if=absent)
    closure_id: str | None = Field(None, exclude_if=absent)


class BlockedPublic(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"step": 4, "by": {"node": 14, "agv_id": "AGV1"}}]})

    step: int = Field(description="The first step with no finite time.")
    by: WaitPublic | None = Field(description="What holds it with no end.")


class StepPublic(BaseModel):
    """One node visited: the paper's {atime, dtime, tNode}, plus the headings."""

    node: NodeId
    atime: float = Field(description="Arrival time, s.")
    dtime: float | None = Field(description="Departure time, s; null at the goal (parked).")
    tNode: bool = Field(description="Stopped at this node (start, goal, turn or wait).")
    heading_in: Heading | None
    heading_out: Heading | None


class PlanStatsPublic(BaseModel):
    algorithm: Algorithm
    heuristic: HeuristicName
    heuristic_used: str = Field(description="The form that ran (a fallback says so).")
    expanded: int
    generated: int
    reopened: int
    planning_ms: float
    heuristic_warm: bool = Field(description="The heuristic table was cached already.")


class RoutePublic(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"agv_id": "AGV2", "map_id": "paper-8x8", "start": 1, "goal": 8,
                 "start_time": 0.0, "start_heading": "E", "arrival_time": 7.5,
                 "steps": [
                     {"node": 1, "atime": 0.0, "dtime": 0.0, "tNode": True,
                      "heading_in": None, "heading_out": "E"},
                     {"node": 2, "atime": 1.25, "dtime": 1.25, "tNode": False,
                      "heading_in": "E", "heading_out": "E"},
                     {"node": 8, "atime": 7.5, "dtime": None, "tNode": True,
                      "heading_in": "E", "heading_out": None},
                 ],
                 "stats": {"algorithm": "sipp", "heuristic": "exact",
                           "heuristic_used": "exact", "expanded": 2, "generated": 16,
                           "reopened": 0, "planning_ms": 0.4, "heuristic_warm": True},
                 "released_until": 2, "waiting_for": [], "blocked": None, "reported": 0,
                 "cancelled": False}
            ]
        }
    )

    agv_id: str
    map_id: str
    start: NodeId
    goal: NodeId
    start_time: float
    start_heading: Heading | None = Field(
        None, description="The heading it starts with: the request's, or for an AGV that "
        "held a route the one it arrived with; null: any heading (no rotation at the start).")
    arrival_time: float
    steps: list[StepPublic]
    stats: PlanStatsPublic
    released_until: int = Field(0, description="Index into `steps` of the last step the "
                                "AGV may enter (step 0 always).")
    waiting_for: list[WaitPublic] = Field(
        default_factory=list, description="What the first unreleased step waits for; empty "
        "when released to the goal (or when only the release horizon holds it).")
    blocked: BlockedPublic | None = Field(
        None, description="Null, or the step from which the route has no finite timetable "
        "(behind a breakdown or an open-ended hold) and what blocks it.")
    reported: int = Field(0, description="Index of the last step its AGV reported.")
    cancelled: bool = Field(False, description="Cancelled on a confirmed map: cut at its "
                            "stop point; the AGV drives there and then stands idle.")
    stop_now: bool = Field(False, description="Cancelled with `?stop=now` (an AGV bound "
                           "to a VDA 5050 vehicle): the vehicle is sent `cancelOrder`; "
                           "what was released stays held until it reports or an operator "
                           "puts it where it stands (`PUT …/agvs/{agv_id}`).")
    reason: Literal["request", "replan", "make_way"] = Field(
        "request", description="Why it was planned: a route request, a re-plan, or "
        "`make_way`: an idle AGV moved out of the way of `for_agv`'s request.")
    for_agv: str | None = Field(None, description="Make-way routes: whom the AGV made "
                                "way for (the request that moved it first).")


class RouteCommitted(RoutePublic):
    """A route request's answer: the route, and the make-way routes committed with it."""

    made_way: list[RoutePublic] = Field(
        default_factory=list, description="Maps with `idle_agvs: make_way`: the routes of "
        "the idle AGVs moved out of this route's way, committed with it (a dry run: those "
        "it would commit). Each is a route like any other (`reason: make_way`).")


class RouteList(BaseModel):
    items: list[RoutePublic]
