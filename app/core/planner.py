"""One planning request: pick the algorithm and heuristic, search, time the route, validate.

Pure function of the map, the profile and the table as they are: it commits nothing (the
fleet does, under its lock).
"""

from __future__ import annotations

import math

from app.core import native_search
from app.core.conflicts import TIME_EPS
from app.core.environment import PlanRequest
from app.core.errors import InvalidRequest, NoRoute, RouteRejected, format_time
from app.core.execution import WindowColumns
from app.core.graph import WarehouseMap
from app.core.heuristics import HEURISTICS, HeuristicCache
from app.core.paper import PaperEnvironment
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.route import PlanStats, Route
from app.core.search import NoPath, astar
from app.core.search_stats import PlanningBudget, SearchStats
from app.core.sipp import SippEnvironment
from app.core.validation import find_conflicts

__all__ = ["ALGORITHMS", "PlannedRoute", "plan_route"]

ALGORITHMS = ("sipp", "paper")


def _start_latest(
    wmap: WarehouseMap, table: ReservationTable, agv_id: str, start: int, start_time: float
) -> float:
    """How long the vehicle may stand at its start: its window begins at the start time
    itself, so only windows still open then matter."""
    c = table.clearance
    latest = math.inf
    for w in table.node_windows(node=start):
        if w.holder == agv_id or w.hi <= start_time + TIME_EPS:
            continue
        if w.lo < start_time + c - TIME_EPS:
            until = "with no end" if w.hi == math.inf else f"until {format_time(w.hi)}"
            raise NoRoute(
                f"the start node {wmap.node_ids[start]!r} is held by {w.holder!r} "
                f"({w.kind} window) at the start time {format_time(start_time)}, {until}: "
                "start later or elsewhere"
            )
        latest = min(latest, w.lo - c)
    return latest


class PlannedRoute:
    """A route and the windows it would hold, as columns (validated against the table;
    without ids until the fleet commits them). The window objects are made when first
    asked for: a dry run never needs them."""

    __slots__ = ("_made", "columns", "route")

    def __init__(self, route: Route, columns: WindowColumns) -> None:
        self.route = route
        self.columns = columns
        self._made: tuple[list[NodeWindow], list[LaneWindow]] | None = None

    def _windows(self) -> tuple[list[NodeWindow], list[LaneWindow]]:
        if self._made is None:
            self._made = self.columns.objects()
        return self._made

    @property
    def nodes(self) -> list[NodeWindow]:
        return self._windows()[0]

    @property
    def lanes(self) -> list[LaneWindow]:
        return self._windows()[1]


def plan_route(request: PlanRequest, cache: HeuristicCache, budget: PlanningBudget
               ) -> PlannedRoute:
    """The earliest conflict-free route (sipp), or the paper's (validated); raises NoRoute,
    RouteRejected or PlanningBudgetExceeded, never commits."""
    wmap, table, agv_id = request.map, request.table, request.agv_id
    start, goal, start_time = request.start, request.goal, request.start_time
    if request.algorithm not in ALGORITHMS:
        raise InvalidRequest(f"algorithm must be one of {', '.join(ALGORITHMS)}")
    if request.heuristic not in HEURISTICS:
        raise InvalidRequest(f"heuristic must be one of {', '.join(HEURISTICS)}")
    if not math.isfinite(start_time):
        raise InvalidRequest("start_time must be a finite number of seconds")
    latest = _start_latest(wmap, table, agv_id, start, start_time)

    def probe() -> None:
        if not _reachable(wmap, table, agv_id, start, goal, start_time):
            raise NoRoute(
                f"no conflict-free route from {wmap.node_ids[start]!r} to "
                f"{wmap.node_ids[goal]!r}: vehicles parked or idle for good (or holds with no "
                "end) wall the goal off; release or move one of them first"
            )

    if _held_for_good(table, goal, agv_id) is not None:
        # Parking at the goal (for good too) can never fit: say so at once instead of
        # searching every state first.
        raise NoRoute(_no_route_detail(request))
    counter = SearchStats(budget, probe)
    table_h, warm = cache.get(wmap, request.profile, request.heuristic, goal, request.engine)
    try:
        if request.algorithm == "sipp" and request.engine.native_search:
            steps = native_search.search(request, table_h, latest, counter)
        elif request.algorithm == "sipp":
            sipp = SippEnvironment(request, table_h, latest)
            steps = sipp.steps(astar(sipp, counter))
        else:
            paper = PaperEnvironment(request, table_h)
            steps = paper.steps(astar(paper, counter))
    except NoPath:
        raise NoRoute(_no_route_detail(request)) from None
    stats = PlanStats(request.algorithm, request.heuristic, table_h.used, counter.expanded,
                      counter.generated, counter.reopened, counter.elapsed_ms(), warm)
    route = Route(agv_id, steps, start_time, stats, start_heading=request.start_heading,
                  held_from=request.held_from, vehicle=request.vehicle)
    columns = request.execution.columns(wmap, route, request.lane_class)
    planned = PlannedRoute(route, columns)
    # The compiled twin of the check first (no Python objects, GIL released); the Python
    # walk only words what it finds, or checks alone with the Python engine.
    first = (table.native.first_conflict_of(columns, agv_id)
             if table.native is not None and request.engine.native_search else None)
    conflicts = [] if first == -1 else find_conflicts(wmap, table, planned.nodes,
                                                      planned.lanes, agv_id)
    if first is not None and first >= 0 and not conflicts:
        conflicts = [f"the compiled check found a conflict of window {first} that the "
                     "Python check does not (please report this)"]
    if conflicts:
        who = ("the paper's rules produced" if request.algorithm == "paper"
               else "the planner produced")
        raise RouteRejected(
            f"{who} a route that fails validation and was not committed: "
            + "; ".join(conflicts)
        )
    return planned


def _reachable(
    wmap: WarehouseMap, table: ReservationTable, agv_id: str, start: int, goal: int,
    start_time: float,
) -> bool:
    """Whether the goal can be reached at all once nodes held for good (from before the
    start time on, by someone else) are taken as walls."""
    walls = {
        w.node for w in table.endless_windows()
        if w.holder != agv_id
        and w.lo <= start_time + table.clearance + TIME_EPS
    }
    if goal in walls:
        return False
    seen = {start}
    frontier = [start]
    while frontier:
        node = frontier.pop()
        if node == goal:
            return True
        for a in wmap.out_arcs[node]:
            head = wmap.arcs[a].head
            if head not in seen and head not in walls:
                seen.add(head)
                frontier.append(head)
    return False


def _held_for_good(table: ReservationTable, node: int, agv_id: str) -> NodeWindow | None:
    """A window of someone else's at the node with no end, if there is one."""
    return next((w for w in table.node_windows(node=node)
                 if w.holder != agv_id and w.hi == math.inf), None)


def _no_route_detail(request: PlanRequest) -> str:
    wmap = request.map
    name_s, name_g = wmap.node_ids[request.start], wmap.node_ids[request.goal]
    forever = _held_for_good(request.table, request.goal, request.agv_id)
    if forever is not None:
        return (f"no conflict-free route from {name_s!r} to {name_g!r}: the goal is held with "
                f"no end by {forever.holder!r} ({forever.kind}); release it first")
    hint = "" if request.algorithm == "sipp" else " by the paper's rules (try algorithm 'sipp')"
    return (f"no conflict-free route from {name_s!r} to {name_g!r}{hint}: the goal cannot be "
            "reached, or not parked at for good, given the map and the windows already held")
