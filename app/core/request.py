"""What one planning request brings to a planner's search environment."""

from __future__ import annotations

from dataclasses import dataclass

from app.core.graph import WarehouseMap
from app.core.heuristics import HeuristicTable
from app.core.kinematics import VehicleProfile
from app.core.reservations import ReservationTable

__all__ = ["PlanRequest", "RequestEnvironment"]


@dataclass(frozen=True, slots=True)
class PlanRequest:
    """A vehicle stopped at `start` from `start_time`, heading `start_heading` (None: any),
    to park at `goal`, against the windows of `table` (its own, `agv_id`'s, excepted)."""

    map: WarehouseMap
    profile: VehicleProfile
    table: ReservationTable
    heuristic: HeuristicTable
    agv_id: str
    start: int
    goal: int
    start_time: float
    start_heading: float | None


class RequestEnvironment:
    """The request's fields as plain attributes of an environment (read in hot loops)."""

    def __init__(self, request: PlanRequest) -> None:
        self.map = request.map
        self.arcs = request.map.arcs
        self.profile = request.profile
        self.table = request.table
        self.h = request.heuristic
        self.agv = request.agv_id
        self.start = request.start
        self.goal = request.goal
        self.start_time = request.start_time
        self.start_heading = request.start_heading
