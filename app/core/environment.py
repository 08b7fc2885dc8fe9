"""What one planning request asks, and what every planner's search environment is built
from (the request and the heuristic table of its goal)."""

from __future__ import annotations

from dataclasses import dataclass, field

from app.core.engine import PlanningEngine
from app.core.execution import ExecutionModel
from app.core.graph import WarehouseMap
from app.core.heuristics import HeuristicTable
from app.core.kinematics import VehicleProfile
from app.core.reservations import ReservationTable

__all__ = ["PlanRequest", "RequestEnvironment"]


@dataclass(frozen=True, slots=True)
class PlanRequest:
    """A vehicle `agv_id` stopped at `start` from `start_time`, heading `start_heading`
    (None: any), to park at `goal`, against the windows of `table` (its own excepted),
    with windows timed by `execution`, searched by `engine` (the fleet's; keyword-only,
    and always given: nothing else says which engine plans). `held_from`: where the AGV's
    window at its start already begins (it stands there), None if it holds nothing
    there."""

    map: WarehouseMap
    profile: VehicleProfile
    table: ReservationTable
    execution: ExecutionModel
    agv_id: str
    start: int
    goal: int
    start_time: float
    start_heading: float | None = None
    algorithm: str = "sipp"
    heuristic: str = "exact"
    held_from: float | None = None
    #: Its vehicle profile's lane class (mixed fleets): a lane window `direction · class`
    #: is one this vehicle may follow; any other overlapping traversal conflicts.
    lane_class: int = 1
    #: The profile again when it is the AGV's own rather than the map's (the route
    #: carries it), else None.
    vehicle: VehicleProfile | None = None
    engine: PlanningEngine = field(kw_only=True)


class RequestEnvironment:
    """The request's fields as plain attributes of an environment (read in hot loops)."""

    def __init__(self, request: PlanRequest, heuristic: HeuristicTable) -> None:
        self.map = request.map
        self.arcs = request.map.arcs
        self.profile = request.profile
        self.table = request.table
        self.h = heuristic
        self.agv = request.agv_id
        self.start = request.start
        self.goal = request.goal
        self.start_time = request.start_time
        self.start_heading = request.start_heading
        self.lane_class = request.lane_class
