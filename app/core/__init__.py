"""The planner core: pure Python (no web framework), see docs/planning-model.md.

    maps        grids.grid_map, grids.load_movingai, graph.WarehouseMap.from_specs
    kinematics  kinematics.VehicleProfile (arc and turn times), format_span
    table       reservations.ReservationTable (node and lane windows, safe intervals,
                each window's place in the passing order)
    intervals   intervals: the interval and lane-window checks the search makes
    planning    planner.plan_route (sipp or paper, any heuristic), validated:
                request.PlanRequest (what one search is asked), search.astar (the generic
                A*), sipp.SippEnvironment, paper.PaperEnvironment, heuristics
                (HeuristicCache, the exact tables), budget (limits and statistics hooks);
                engine: which SIPP runs, the compiled one (native/) or sipp.py
    checking    validation.route_windows and find_conflicts (the §4 rules on a route)
    routes      route.Route, route.Step, route.PlanStats
    execution   execution.ExecutionModel (timetable or confirmed windows, re-timing one
                route, back-filling the past), dispatch.Dispatcher (passing order,
                release, holds pending or active, propagation)
    state       fleet.Fleet (one map: plan+commit under its own lock, snapshots for
                readers), registry.MapRegistry, events.EventLog
    errors      errors: the exception tree
"""

from app.core import engine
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
    "engine",
    "grid_map",
    "load_movingai",
    "parse_movingai",
    "plan_route",
]
