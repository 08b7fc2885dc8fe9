"""Route batches: plan a wave of AGVs so that every route is conflict-free with the others
and with what the table holds, all or nothing (the fleet commits; nothing here does).

The batch is planned one AGV after another on a *scratch* copy of the table, in a priority
order the service chooses; a route planned later plans around every route planned before
it. Every AGV of the batch stands at its start until it leaves: an AGV not yet planned
holds its start with no end (its idle or parked window if it has one, else a scratch
window from its start time), so the ones planned before it plan around it; once it is
planned, its route's start window (which ends when it leaves) replaces that window.

The first order: the shortest empty-table travel first. The aim is the smallest sum of
arrival times, and an agent planned early delays every later one it meets: a short trip
leaves its start soon and parks soon (little to plan around), a long one claims windows
across the map for long (on warehouse-10-20-10-2-1 with 100 agents, shortest first gave
sums of arrival times 11-18 % below longest first and 5-14 % below orders by how many
others' routes cross an agent's start or goal; docs/benchmarks.md). Ties go to the agent
whose start lies on more of the others' routes (until planned it walls its start off),
then to the one whose goal lies on fewer (parked, it walls its goal off for good).

When an agent fails, the order changes as priority-based search (PBS, Ma et al., AAAI
2019) does it, depth first over total orders: the agent's route planned on the table
without any batch window tells which batch agents block it (their windows meet that
route); for each blocker there is one new order — the failed agent raised just above a
blocker planned before it, or an unplanned blocker (its start window in the way) raised
just above the failed agent. Orders already tried are skipped; a new order re-plans only
from its first position that differs from what is planned (the prefix is kept, undone
window by window otherwise). The search ends with the first order in which every agent
fits, when no order is left (the agents it failed on could not be fitted), or when the
batch's own time budget runs out.

Holding an unplanned agent's start with no end cannot fit agents whose starts and goals
form a cycle (A drives to B's start, B to A's): whichever is planned first finds its goal
walled off. So when no order fits, the search runs once more with the starts of the
AGVs new to the map no longer held for the unplanned: each still stands at its start until
it leaves, as its own search sees to (it must leave before anyone planned earlier comes
there, or it fails and is raised), as one-by-one requests would have it. A swap in a
corridor without room to pass fits in neither round and is refused (409).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

from app.core.dispatch import Dispatcher
from app.core.environment import PlanRequest
from app.core.errors import (
    CoreError,
    InvalidRequest,
    NoRoute,
    PlanningBudgetExceeded,
    RouteRejected,
)
from app.core.events import EventLog
from app.core.graph import NodeId
from app.core.heuristics import HeuristicCache
from app.core.kinematics import VehicleProfile
from app.core.planner import PlannedRoute, plan_route
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.search_stats import PlanningBudget
from app.core.validation import conflicting

__all__ = ["Ask", "BatchFailed", "BatchItem", "BatchOutOfTime", "BatchPlan",
           "BatchRequestFailed", "check_items", "naming", "new_dispatcher", "place_copy",
           "plan_batch"]

#: What makes one agent fail in one order (the order may change; another error ends all).
_NOT_FITTED = (NoRoute, RouteRejected, PlanningBudgetExceeded)


@dataclass(frozen=True, slots=True)
class BatchItem:
    """One request of a batch, with the arguments `Fleet.plan` takes for it."""

    agv_id: str
    start: NodeId
    goal: NodeId
    start_time: float | None
    start_heading: Any  # str | float | None, or fleet.UNSET: as Fleet.plan takes it
    algorithm: str = "sipp"
    heuristic: str = "exact"
    #: The AGV's own vehicle profile from now on (mixed fleets), or None.
    vehicle: VehicleProfile | None = None


@dataclass(frozen=True, slots=True)
class Ask:
    """One agent's planning request (against the fleet's table: replaced by the scratch
    one) and the id of the window it stands in at its start (None: it holds nothing)."""

    request: PlanRequest
    standing_id: str | None


@dataclass(slots=True)
class BatchPlan:
    """A batch that fits: the routes in planning order (to be committed in that order)."""

    planned: list[PlannedRoute]
    orders_tried: int
    searches: int
    elapsed_ms: float

    @property
    def sum_of_arrivals(self) -> float:
        return sum(p.route.arrival_time for p in self.planned)


class BatchRequestFailed(CoreError):
    """One request of the batch is refused on its own (as the single-route endpoint would
    refuse it): `index` says which, `cause` is that error."""

    def __init__(self, index: int, agv_id: str, cause: CoreError) -> None:
        super().__init__(f"requests[{index}] (AGV {agv_id!r}): {cause.detail}", cause.remedy)
        self.index = index
        self.agv_id = agv_id
        self.cause = cause


class BatchFailed(NoRoute):
    """No order fits every agent: `agv_ids` are the agents it could not fit."""

    def __init__(self, detail: str, agv_ids: list[str], orders_tried: int) -> None:
        super().__init__(detail)
        self.agv_ids = agv_ids
        self.orders_tried = orders_tried


class BatchOutOfTime(PlanningBudgetExceeded):
    """The batch's time budget ran out: how far it got."""

    def __init__(self, detail: str, planned: int, orders_tried: int, elapsed_ms: float,
                 expanded: int = 0) -> None:
        super().__init__(detail, expanded, elapsed_ms)
        self.planned = planned
        self.orders_tried = orders_tried


@contextmanager
def naming(index: int, agv_id: str) -> Iterator[None]:
    """A request's own refusal, raised as BatchRequestFailed naming the request."""
    try:
        yield
    except BatchOutOfTime:
        raise  # the batch's, not the request's
    except CoreError as exc:
        raise BatchRequestFailed(index, agv_id, exc) from exc


def check_items(items: Sequence[BatchItem]) -> None:
    """A batch names each AGV once, and at least one."""
    if not items:
        raise InvalidRequest("a batch needs at least one request")
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        if item.agv_id in seen:
            raise InvalidRequest(
                f"requests[{i}]: AGV {item.agv_id!r} is already requests[{seen[item.agv_id]}]: "
                "a batch plans one route per AGV")
        seen[item.agv_id] = i


# -- the scratch table ------------------------------------------------------------------------
@dataclass(slots=True)
class _Scratch:
    """The batch's copy of the table: placing a route and taking it back again."""

    table: ReservationTable
    dispatch: Dispatcher
    #: Each agent's window at its start while it is not planned (restored on undo).
    standing: dict[str, NodeWindow]
    #: The agents whose start window is the scratch's own (they hold nothing yet).
    held_here: set[str]
    placed: dict[str, list[str]] = field(default_factory=dict)  # agent -> its window ids

    def place(self, agent: str, planned: PlannedRoute) -> None:
        if agent in self.standing:
            self.table.remove(self.standing[agent].id)
        self.placed[agent] = place_copy(self.table, self.dispatch, planned)

    def undo(self, agent: str) -> None:
        for window_id in self.placed.pop(agent):
            self.table.remove(window_id)
        if agent in self.standing:
            self.table.add(self.standing[agent])  # keeps its place in the order (`order`)

    def undo_all(self, planned: list[str]) -> None:
        for agent in reversed(planned):
            self.undo(agent)
        planned.clear()

    def drop_start_holds(self) -> None:
        """The scratch's own start windows go (nothing placed): see `plan_batch`."""
        for agent in self.held_here:
            self.table.remove(self.standing.pop(agent).id)
        self.held_here.clear()


def place_copy(table: ReservationTable, dispatch: Dispatcher, planned: PlannedRoute
               ) -> list[str]:
    """A planned route's windows added to a scratch table (copies: the planned windows stay
    as the fleet will commit them) and released there as the fleet's commit will release
    it (confirmed maps reserve a new route's released steps: nothing may be placed before
    them). Returns the ids the windows got."""
    windows: list[NodeWindow | LaneWindow] = [replace(w) for w in planned.nodes]
    windows += [replace(w) for w in planned.lanes]
    for w in windows:
        w.id = table.next_id()
        table.add(w)
    route = replace(planned.route, window_ids=[w.id for w in windows])
    dispatch.release(route)
    return route.window_ids


def _scratch(asks: Sequence[Ask], table: ReservationTable, dispatch: Dispatcher
             ) -> _Scratch:
    standing: dict[str, NodeWindow] = {}
    held_here: set[str] = set()
    for ask in asks:
        r = ask.request
        window = None if ask.standing_id is None else table.get(ask.standing_id)
        if not isinstance(window, NodeWindow):
            window = NodeWindow(table.next_id(), "idle", r.agv_id, r.start, r.start_time,
                                math.inf)
            table.add(window)
            held_here.add(r.agv_id)
        standing[r.agv_id] = window
    return _Scratch(table, dispatch, standing, held_here)


# -- the order --------------------------------------------------------------------------------
def _first_order(asks: Sequence[Ask], free: dict[str, PlannedRoute]) -> list[str]:
    nodes_of = {a: {s.node for s in p.route.steps} for a, p in free.items()}

    def crossing(node: int, agent: str) -> int:
        return sum(1 for b, nodes in nodes_of.items() if b != agent and node in nodes)

    def key(ask: Ask) -> tuple[float, int, int]:
        r = ask.request
        travel = free[r.agv_id].route.arrival_time - r.start_time
        return travel, -crossing(r.start, r.agv_id), crossing(r.goal, r.agv_id)

    return [ask.request.agv_id for ask in sorted(asks, key=key)]


def _blockers(table: ReservationTable, route: PlannedRoute, agent: str,
              batch: set[str]) -> list[str]:
    """The batch agents whose windows meet the route's (planned without them)."""
    found: dict[str, None] = {}  # in the order met, without repeats
    for _, other, _ in conflicting(table, route.nodes, route.lanes, agent):
        if other.holder in batch:
            found[other.holder] = None
    return list(found)


def _children(order: list[str], failed: int, blockers: list[str]) -> list[list[str]]:
    """The new orders, most promising last (the depth-first stack pops it first): the
    failed agent raised above a blocker planned before it, or an unplanned blocker raised
    above the failed agent; those changing the order latest come last (least re-planned)."""
    agent = order[failed]
    out: list[tuple[int, list[str]]] = []
    for b in blockers:
        q = order.index(b)
        rest = [a for a in order if a not in (agent, b)]
        if q < failed:
            child = [*rest[:q], agent, b, *rest[q:]]
        else:
            child = [*rest[:failed], b, agent, *rest[failed:]]
        out.append((min(q, failed), child))
    out.sort(key=lambda c: c[0])
    return [child for _, child in out]


def _common_prefix(a: Sequence[str], b: Sequence[str]) -> int:
    n = 0
    while n < len(a) and n < len(b) and a[n] == b[n]:
        n += 1
    return n


# -- the search -------------------------------------------------------------------------------
class _Search:
    def __init__(self, asks: Sequence[Ask], cache: HeuristicCache, budget: PlanningBudget,
                 deadline: float) -> None:
        self.asks = {a.request.agv_id: a for a in asks}
        self.cache = cache
        self.budget = budget
        self.deadline = deadline
        self.started = time.perf_counter()
        self.searches = 0
        self.orders_tried = 0
        self.most_planned = 0

    def route(self, agent: str, table: ReservationTable) -> PlannedRoute:
        left = self.deadline - time.perf_counter()
        if left <= 0:
            raise self.out_of_time()
        budget = PlanningBudget(self.budget.max_expansions, min(self.budget.max_seconds, left))
        self.searches += 1
        try:
            return plan_route(replace(self.asks[agent].request, table=table), self.cache,
                              budget)
        except PlanningBudgetExceeded:
            if time.perf_counter() >= self.deadline:
                raise self.out_of_time() from None
            raise

    def elapsed_ms(self) -> float:
        return (time.perf_counter() - self.started) * 1000.0

    def out_of_time(self) -> BatchOutOfTime:
        seconds = self.deadline - self.started
        return BatchOutOfTime(
            f"the batch ran out of its {seconds:.3g} s (AGV_BATCH_MAX_SECONDS) after "
            f"{self.orders_tried} orders; at most {self.most_planned} of {len(self.asks)} "
            "AGVs fitted in one; nothing was committed: send a smaller batch, or later",
            self.most_planned, self.orders_tried, self.elapsed_ms())


def _free_routes(search: _Search, asks: Sequence[Ask], table: ReservationTable
                 ) -> dict[str, PlannedRoute]:
    """Each agent's route on the table without any batch window. An agent with none can
    never be fitted, whatever the order: the batch is refused at once, naming them."""
    free: dict[str, PlannedRoute] = {}
    failed: list[str] = []
    for index, ask in enumerate(asks):
        agent = ask.request.agv_id
        try:
            with naming(index, agent):  # e.g. its own search out of its budget
                free[agent] = search.route(agent, table)
        except BatchRequestFailed as exc:
            if not isinstance(exc.cause, NoRoute):
                raise
            failed.append(agent)
    if failed:
        raise BatchFailed(
            f"no conflict-free route for {', '.join(map(repr, failed))} even with no other "
            "AGV of the batch on the map: the windows already held leave none; nothing "
            "was committed", failed, 0)
    return free


def plan_batch(asks: Sequence[Ask], table: ReservationTable, dispatch: Dispatcher,
               cache: HeuristicCache, budget: PlanningBudget, deadline: float) -> BatchPlan:
    """Plan every ask on `table` (a scratch copy, changed here; `dispatch` over it) by the
    search of the module's docstring. Raises BatchFailed, BatchOutOfTime, or an ask's own
    error (anything but "does not fit")."""
    search = _Search(asks, cache, budget, deadline)
    standing = [w for a in asks if a.standing_id is not None
                and isinstance(w := table.get(a.standing_id), NodeWindow)]
    for w in standing:  # the empty-table routes plan without any batch window
        table.remove(w.id)
    free = _free_routes(search, asks, table)
    for w in standing:
        table.add(w)
    scratch = _scratch(asks, table, dispatch)
    try:
        return _search_orders(search, scratch, _first_order(asks, free), free)
    except BatchFailed:
        if not scratch.held_here:
            raise
    # Second round: AGVs new to the map no longer wall their starts off while unplanned.
    # Each still stands there until it leaves — its own search makes it leave before
    # anyone planned earlier comes (or refuses) — so agents whose starts and goals form a
    # cycle (A to B's start, B to A's) can fit, at the price of more failed searches.
    scratch.drop_start_holds()
    return _search_orders(search, scratch, _first_order(asks, free), free)


def _search_orders(search: _Search, scratch: _Scratch, order: list[str],
                   free: dict[str, PlannedRoute]) -> BatchPlan:
    """The depth-first search over orders from `order`; on failure the scratch table is
    as it was."""
    batch = set(free)
    stack: list[list[str]] = []
    visited = {tuple(order)}
    planned: list[str] = []
    routes: dict[str, PlannedRoute] = {}
    failures: dict[str, int] = {}
    while True:
        search.orders_tried += 1
        keep = _common_prefix(planned, order)
        for agent in reversed(planned[keep:]):
            scratch.undo(agent)
        del planned[keep:]
        failed = None
        for p in range(keep, len(order)):
            agent = order[p]
            try:
                routes[agent] = search.route(agent, scratch.table)
            except BatchOutOfTime:
                raise
            except _NOT_FITTED:
                failed = p
                break
            scratch.place(agent, routes[agent])
            planned.append(agent)
            search.most_planned = max(search.most_planned, len(planned))
        if failed is None:
            return BatchPlan([routes[a] for a in order], search.orders_tried,
                             search.searches, search.elapsed_ms())
        agent = order[failed]
        failures[agent] = failures.get(agent, 0) + 1
        blockers = _blockers(scratch.table, free[agent], agent, batch)
        for child in _children(order, failed, blockers):
            if tuple(child) not in visited:
                visited.add(tuple(child))
                stack.append(child)
        if not stack:
            scratch.undo_all(planned)
            names = sorted(failures, key=lambda a: (-failures[a], a))
            raise BatchFailed(
                f"no order of the batch fits every AGV ({search.orders_tried} tried): "
                f"{', '.join(map(repr, names))} could not be fitted around the others and "
                "the windows already held; nothing was committed", names,
                search.orders_tried)
        order = stack.pop()


def new_dispatcher(like: Dispatcher, table: ReservationTable) -> Dispatcher:
    """A dispatcher over the scratch table, with the fleet's map, mode, clock and closures
    (read only; its routes and events are the scratch's own: nothing reaches the fleet)."""
    dispatch = Dispatcher(like.map, like.model, table, {}, EventLog(1), like.clock)
    dispatch.closures = like.closures
    return dispatch
