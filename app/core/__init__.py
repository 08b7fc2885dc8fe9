"""The planner core: pure Python (no web framework), see docs/planning-model.md.

    maps        grids.grid_map, grids.load_movingai, graph.WarehouseMap.from_specs
    kinematics  kinematics.VehicleProfile
    table       reservations.ReservationTable (node and lane windows, safe intervals)
    planning    planner.plan_route (sipp or paper, any heuristic), validated
    state       fleet.Fleet (one map: plan+commit under a lock), registry.MapRegistry
"""

from app.core.budget import PlanningBudget
from app.core.errors import (
    AgvBound,
    Conflict,
    CoreError,
    InvalidMap,
    InvalidProfile,
    InvalidRequest,
    LimitReached,
    NoRoute,
    NotFound,
    PlanningBudgetExceeded,
    RouteRejected,
    UnknownNode,
)
from app.core.fleet import UNSET, Fleet, IdleAgv
from app.core.graph import GRID_HEADINGS, ArcSpec, NodeSpec, WarehouseMap
from app.core.grids import grid_map, load_movingai, parse_movingai
from app.core.heuristics import HEURISTICS, HeuristicCache
from app.core.kinematics import VehicleProfile
from app.core.planner import ALGORITHMS, plan_route
from app.core.registry import MapRegistry
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import PlanStats, Route, Step

__all__ = [
    "ALGORITHMS",
    "GRID_HEADINGS",
    "HEURISTICS",
    "UNSET",
    "AgvBound",
    "ArcSpec",
    "Conflict",
    "CoreError",
    "Fleet",
    "HeuristicCache",
    "IdleAgv",
    "InvalidMap",
    "InvalidProfile",
    "InvalidRequest",
    "LaneWindow",
    "LimitReached",
    "MapRegistry",
    "NoRoute",
    "NodeSpec",
    "NodeWindow",
    "NotFound",
    "PlanStats",
    "PlanningBudget",
    "PlanningBudgetExceeded",
    "ReservationTable",
    "Route",
    "RouteRejected",
    "Step",
    "UnknownNode",
    "VehicleProfile",
    "WarehouseMap",
    "grid_map",
    "load_movingai",
    "parse_movingai",
    "plan_route",
]
