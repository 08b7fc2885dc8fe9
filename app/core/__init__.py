"""The planner core: pure Python (no web framework), see docs/planning-model.md.

    maps        grids.grid_map, grids.load_movingai, graph.WarehouseMap.from_specs,
                lif.parse_lif (VDA LIF layouts)
    kinematics  kinematics.VehicleProfile (arc and turn times)
    rules       conflicts: each §4 rule once, as a test between windows and as what a
                search avoids (free intervals, forbidden departures), TIME_EPS
    table       reservations.ReservationTable (node and lane windows, safe intervals,
                each window's place in the passing order); windows (the window records
                themselves, plain data)
    intervals   intervals: sets of departure times (intersect, subtract, union)
    planning    planner.plan_route (sipp or paper, any heuristic; the route and its
                validated windows), environment.PlanRequest (what one request asks),
                search.astar (the generic A*, hooks), search_stats (its statistics and
                budget), sipp.SippEnvironment, paper.PaperEnvironment, heuristics
                (HeuristicCache; ExactTable, CoordinateTable); engine.PlanningEngine:
                which SIPP runs, the compiled one (native_search, the glue of native/;
                native_arrays) or sipp.py — a value the registry hands each fleet and
                the fleet puts in each PlanRequest, never a process-wide switch
    batches     batch.plan_batch (a wave of requests planned together on a scratch table,
                the order changed priority-based-search style; Fleet.plan_batch commits)
    make way    make_way.plan_make_way (a request and the movable idle AGVs in its way,
                moved to parking nodes first, priority inherited along a chain),
                make_way.MakeWayPolicy (the map's idle_agvs rules); Fleet.request_route
    checking    validation.find_conflicts (a route's windows against the table, in words;
                with the compiled engine its twin, native_arrays.WindowArrays
                .first_conflict_of, checks first)
    routes      route.Route, route.Step, route.PlanStats
    execution   execution.ExecutionModel (the windows a route holds, timetable or
                confirmed, as objects or columns; re-timing one route, back-filling the
                past),
                dispatch.Dispatcher (passing order, release — remembered per route until
                what it read changes —, holds pending or active, propagation)
    state       fleet.Fleet (one map: plan+commit under its own lock, snapshots for
                readers), registry.MapRegistry, events.EventLog; checkpoint (every
                change all or nothing: what a failed one touched is put back)
    durability  journal (what each change records, the Store protocol, map specs),
                replay (apply a recorded change, capture and restore a fleet),
                snapshot (a captured state as a versioned JSON document, and the
                upgrades of older formats: the pickles before format 4)
    errors      errors: the exception tree, format_span for messages
"""

from app.core import engine
from app.core.engine import ENGINES, PlanningEngine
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
from app.core.fleet import UNSET, Fleet, IdleAgv, Planned
from app.core.graph import GRID_HEADINGS, ArcSpec, NodeSpec, WarehouseMap
from app.core.grids import grid_map, load_movingai, parse_movingai
from app.core.heuristics import HEURISTICS, HeuristicCache
from app.core.kinematics import VehicleProfile
from app.core.make_way import IDLE_AGVS, MakeWayPolicy
from app.core.planner import ALGORITHMS, plan_route
from app.core.registry import MapRegistry
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import PlanStats, Route, Step
from app.core.search_stats import PlanningBudget

__all__ = [
    "ALGORITHMS",
    "ENGINES",
    "GRID_HEADINGS",
    "HEURISTICS",
    "IDLE_AGVS",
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
    "MakeWayPolicy",
    "MapRegistry",
    "NoRoute",
    "NodeSpec",
    "NodeWindow",
    "NotFound",
    "PlanStats",
    "Planned",
    "PlanningBudget",
    "PlanningBudgetExceeded",
    "PlanningEngine",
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
