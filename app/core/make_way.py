"""Idle AGVs make way (api-contract, third wave): a route request and the movable idle
AGVs in its way planned as one small batch, all or nothing (the fleet commits; nothing
here does).

An idle AGV holds its node with no end, so a parked AGV on a request's goal, or in a
one-lane aisle, refuses or delays everyone else for good. On a map with
`idle_agvs: make_way`, a request is planned twice: as it is (around every idle AGV), and on
a scratch table without the movable idle AGVs' windows (the *free* route). If the free
route meets movable idle AGVs and the direct one fails or arrives later, those AGVs are
given *make-way routes* to a parking node nearby and the request is planned around them:

- The AGVs the free route meets move first, in the order the route meets them, each to
  the nearest node (by hops) that is not on the free route, not in `no_parking`, and that
  nothing holds with no end; its own search sees that nothing needs that node from its
  arrival on (a goal must be free for good). A few candidates are tried and the earliest
  arrival kept.
- If an AGV cannot reach any candidate because other movable idle AGVs stand in *its* way,
  they inherit its need (PIBT's priority inheritance along a chain): the nodes of its own
  free route are added to what they must leave clear, they move first, and it is planned
  again. At most `depth` AGVs move for one request.
- The request is planned last, on the scratch table holding the make-way routes: it waits
  for them where it must. The plan is kept only if the request then arrives no later than
  it would around the AGVs (or could not be routed around them at all).

Make-way routes start at the latest of the map's clock, the AGV's `since` and the
request's start time. On confirmed maps they are released like any route: the request
waits, in the passing order, for the moved AGV's reports.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace

from app.core.batch import new_dispatcher, place_copy
from app.core.conflicts import TIME_EPS
from app.core.dispatch import Dispatcher
from app.core.environment import PlanRequest
from app.core.errors import InvalidRequest, NoRoute, PlanningBudgetExceeded, RouteRejected
from app.core.graph import WarehouseMap
from app.core.heuristics import HeuristicCache
from app.core.planner import PlannedRoute, plan_route
from app.core.reservations import NodeWindow, ReservationTable
from app.core.search_stats import PlanningBudget
from app.core.validation import conflicting

__all__ = ["IDLE_AGVS", "MakeWayPlan", "MakeWayPolicy", "Standing", "plan_make_way"]

#: The map field's values: idle AGVs hold their node for good, or make way.
IDLE_AGVS = ("hold", "make_way")

#: Parking candidates searched for one moved AGV (nearest first; the earliest arrival kept).
CANDIDATES = 3

#: What makes one search fail without ending the whole plan.
_NOT_FOUND = (NoRoute, RouteRejected, PlanningBudgetExceeded)


@dataclass(frozen=True, slots=True)
class MakeWayPolicy:
    """A map's rules for idle AGVs (the map fields `idle_agvs`, `no_parking`,
    `make_way_depth`, `make_way_timeout`)."""

    idle_agvs: str = "hold"
    #: Node indices no make-way route may end at.
    no_parking: frozenset[int] = frozenset()
    #: AGVs moved at most for one request.
    depth: int = 3
    #: Confirmed maps: seconds of the map's clock a make-way route may go unreported after
    #: its step 1 is released before it is cut back.
    timeout: float = 30.0

    def __post_init__(self) -> None:
        if self.idle_agvs not in IDLE_AGVS:
            raise InvalidRequest(f"idle_agvs must be one of {', '.join(IDLE_AGVS)}")
        if self.depth < 0:
            raise InvalidRequest(f"make_way_depth must be ≥ 0, got {self.depth}")
        if not (self.timeout > 0 and math.isfinite(self.timeout)):
            raise InvalidRequest(f"make_way_timeout must be a positive number of seconds, "
                                 f"got {self.timeout}")

    @property
    def on(self) -> bool:
        return self.idle_agvs == "make_way" and self.depth > 0


@dataclass(frozen=True, slots=True)
class Standing:
    """A movable idle AGV: where it stands, since when (-inf: all along), the window that
    holds its node."""

    agv_id: str
    node: int
    since: float
    window_id: str


#: Builds the search request of a make-way route: (the AGV, its goal, its start time).
AskFor = Callable[[Standing, int, float], PlanRequest]


@dataclass(slots=True)
class MakeWayPlan:
    """The make-way routes in commit order (each with the AGV it made way for), then the
    request's route."""

    moves: list[PlannedRoute]
    request: PlannedRoute
    searches: int = 0


@dataclass(slots=True)
class _Scratch:
    """A copy of the table; the standing windows of the movable AGVs can be taken out (for
    free routes) and make-way routes placed."""

    table: ReservationTable
    dispatch: Dispatcher
    standing: dict[str, Standing]
    hidden: list[NodeWindow] = field(default_factory=list)

    def hide(self, agents: Iterable[str]) -> None:
        """Take the agents' standing windows out (put back by `show`)."""
        for agent in agents:
            window = self.table.get(self.standing[agent].window_id)
            if isinstance(window, NodeWindow):
                self.table.remove(window.id)
                self.hidden.append(window)

    def show(self) -> None:
        for window in self.hidden:
            self.table.add(window)  # keeps its place in the order
        self.hidden.clear()

    def place(self, planned: PlannedRoute) -> None:
        """The make-way route in the table, its AGV's standing window replaced by it."""
        self.table.remove(self.standing[planned.route.agv_id].window_id)
        place_copy(self.table, self.dispatch, planned)


class _Planner:
    def __init__(self, request: PlanRequest, standing: dict[str, Standing],
                 policy: MakeWayPolicy, dispatch: Dispatcher, ask: AskFor,
                 cache: HeuristicCache, budget: PlanningBudget, earliest: float) -> None:
        self.request = request
        self.map: WarehouseMap = request.map
        self.policy = policy
        windows, next_id = request.table.export()
        table = ReservationTable.restored(request.table.clearance, windows, next_id)
        self.scratch = _Scratch(table, new_dispatcher(dispatch, table), standing)
        self.ask = ask
        self.cache = cache
        self.budget = budget
        self.earliest = earliest
        self.moved: list[PlannedRoute] = []
        self.searches = 0

    def search(self, request: PlanRequest) -> PlannedRoute:
        self.searches += 1
        return plan_route(replace(request, table=self.scratch.table), self.cache, self.budget)

    def unmoved(self) -> list[str]:
        done = {p.route.agv_id for p in self.moved}
        return [a for a in self.scratch.standing if a not in done]

    def free_route(self, request: PlanRequest) -> PlannedRoute | None:
        """The request's route with no unmoved movable AGV on the map, or None."""
        self.scratch.hide(self.unmoved())
        try:
            return self.search(request)
        except _NOT_FOUND:
            return None
        finally:
            self.scratch.show()

    def in_the_way(self, planned: PlannedRoute, agent: str) -> list[str]:
        """The unmoved movable AGVs whose standing windows meet the route, in the order the
        route meets them."""
        unmoved = set(self.unmoved()) - {agent}
        found: dict[str, None] = {}
        for _, other, _ in conflicting(self.scratch.table, planned.nodes, planned.lanes,
                                       agent):
            if other.holder in unmoved and isinstance(other, NodeWindow) \
                    and other.kind in ("idle", "route"):
                found[other.holder] = None
        return list(found)

    def candidates(self, start: int, keep_clear: set[int]) -> list[int]:
        """Parking nodes nearest `start` first (hops over the map's lanes): not kept clear,
        not `no_parking`, held with no end by nobody."""
        held = {w.node for w in self.scratch.table.endless_windows()}
        out: list[int] = []
        seen = {start}
        queue = deque([start])
        while queue and len(out) < CANDIDATES:
            node = queue.popleft()
            for a in self.map.out_arcs[node]:
                head = self.map.arcs[a].head
                if head in seen:
                    continue
                seen.add(head)
                queue.append(head)
                if head not in keep_clear and head not in self.policy.no_parking \
                        and head not in held:
                    out.append(head)
        return out

    def move(self, agent: str, keep_clear: set[int], chain: tuple[str, ...]) -> bool:
        """Give `agent` a make-way route off `keep_clear` (placed in the scratch table),
        moving the AGVs in its own way first where it must; False if it cannot be moved
        within the depth."""
        if agent in {p.route.agv_id for p in self.moved}:
            return True  # moved already, for another AGV of the chain
        if len(self.moved) >= self.policy.depth:
            return False
        standing = self.scratch.standing[agent]
        t0 = max(self.earliest, standing.since)
        best: PlannedRoute | None = None
        targets = self.candidates(standing.node, keep_clear)
        for goal in targets:
            try:
                planned = self.search(self.ask(standing, goal, t0))
            except _NOT_FOUND:
                continue
            if best is None or planned.route.arrival_time < best.route.arrival_time:
                best = planned
        if best is None:
            # Others in its way: they inherit its need (and keep its free path clear too).
            for goal in targets:
                free = self.free_route(self.ask(standing, goal, t0))
                if free is None:
                    continue
                ahead = [b for b in self.in_the_way(free, agent) if b not in chain]
                if not ahead:
                    continue
                clear = keep_clear | {s.node for s in free.route.steps}
                if all(self.move(b, clear, (*chain, agent)) for b in ahead):
                    try:
                        best = self.search(self.ask(standing, goal, t0))
                    except _NOT_FOUND:
                        best = None
                break
        if best is None or len(self.moved) >= self.policy.depth:
            return False
        self.scratch.place(best)
        self.moved.append(best)
        return True


def plan_make_way(request: PlanRequest, direct: PlannedRoute | None,
                  standing: Sequence[Standing], policy: MakeWayPolicy, dispatch: Dispatcher,
                  ask: AskFor, cache: HeuristicCache, budget: PlanningBudget,
                  earliest: float) -> MakeWayPlan | None:
    """The request with the movable idle AGVs in its way moved (see the module's
    docstring), or None when moving them would not make it arrive earlier than `direct`
    (its route around them; None: it has none). `earliest`: when make-way routes may start
    (the map's clock or the request's start time, whichever is later). Plans on a copy of
    the request's table: nothing in it changes."""
    others = {s.agv_id: s for s in standing if s.agv_id != request.agv_id}
    if not policy.on or not others:
        return None
    planner = _Planner(request, others, policy, dispatch, ask, cache, budget, earliest)
    free = planner.free_route(request)
    if free is None:
        return None
    if direct is not None and free.route.arrival_time >= direct.route.arrival_time - TIME_EPS:
        return None  # nobody in the way costs it anything
    blockers = planner.in_the_way(free, request.agv_id)
    if not blockers:
        return None
    keep_clear = {s.node for s in free.route.steps}
    for agent in blockers:
        if not planner.move(agent, keep_clear, (request.agv_id,)):
            return None
    try:
        planned = planner.search(request)
    except _NOT_FOUND:
        return None
    if direct is not None and \
            planned.route.arrival_time > direct.route.arrival_time - TIME_EPS:
        return None
    return MakeWayPlan(planner.moved, planned, planner.searches)
