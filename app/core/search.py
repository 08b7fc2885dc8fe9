"""A generic best-first search (A*) over an environment, in the style of networkx's
`astar_path` and libMultiRobotPlanning: all search state is local to one call (safe from
several threads), a counter breaks heap ties, statistics come from hooks.

Costs are lexicographic: time first (compared with the §4 tolerance), then a count (stops
and turns) so that among equally early routes the calmer one wins. States are reopened
when a better cost reaches them after expansion, so an admissible but inconsistent
heuristic still yields an optimal result.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Hashable, Iterable
from typing import Generic, Protocol, TypeVar

from app.core.conflicts import TIME_EPS

__all__ = ["NoPath", "SearchEnvironment", "SearchHooks", "Successor", "astar"]

K = TypeVar("K", bound=Hashable)
#: f is compared rounded to the §4 tolerance, so that float noise does not decide ties.
_F_DIGITS = round(-math.log10(TIME_EPS))
P = TypeVar("P")
P_co = TypeVar("P_co", covariant=True)

#: (state key, g in seconds, count of stops and turns, h in seconds, payload of the move)
Successor = tuple[K, float, int, float, P | None]


class NoPath(Exception):
    """The open list ran dry: no state satisfies the goal."""


class SearchEnvironment(Protocol, Generic[K, P_co]):
    """Supplies start states, the goal test and the successors of a state."""

    def start_states(self) -> Iterable[Successor[K, P_co]]: ...

    def is_goal(self, key: K) -> bool: ...

    def successors(self, key: K, g: float, count: int) -> Iterable[Successor[K, P_co]]: ...

    def count_to_go(self, key: K) -> float:
        """A lower bound on the stops and turns still to come after `key` (0 will do)."""
        ...

    def is_cursor(self, key: K) -> bool:
        """Whether `key` is a cursor rather than a state: an entry standing for successors
        not generated yet (partial expansion), whose own successors generate the next
        ones. The search treats both alike; only the statistics tell them apart."""
        ...


class SearchHooks(Protocol):
    """What the search reports, as it goes (statistics, budgets: they may raise to stop
    it)."""

    def on_expand(self, key: object, g: float, reopened: bool) -> None:
        """A state is expanded (`reopened`: again, reached by a better cost)."""
        ...

    def on_advance(self, key: object, g: float) -> None:
        """A cursor is advanced."""
        ...

    def on_generate(self, key: object, g: float) -> None:
        """An entry goes into the open list."""
        ...


def _better(g: float, count: int, old: tuple[float, int]) -> bool:
    return g < old[0] - TIME_EPS or (g <= old[0] + TIME_EPS and count < old[1])


def astar(
    env: SearchEnvironment[K, P], hooks: SearchHooks, tie_budget: int = 2000
) -> list[tuple[K, float, P | None]]:
    """The cheapest path of (state, g, move payload) triples from a start state to a goal.

    Entries go by f, then by the least count of stops and turns they can end with (their
    count plus `env.count_to_go`), then deeper first: the plateaus that waiting creates are
    searched for the calmest route first. Once a goal is reached, up to `tie_budget` more
    entries of the same f that could still end with a lower count are looked at (with an
    inconsistent count bound one may come late).
    """
    tie = itertools.count()
    best: dict[K, tuple[float, int]] = {}
    parent: dict[K, tuple[K | None, P | None]] = {}
    expanded: set[K] = set()
    heap: list[tuple[float, float, float, int, K, tuple[float, int]]] = []

    def push(key: K, g: float, count: int, h: float, came_from: K | None,
             payload: P | None) -> None:
        old = best.get(key)
        if old is not None and not _better(g, count, old):
            return
        cost = (g, count)
        best[key] = cost
        parent[key] = (came_from, payload)
        f = round(g + h, _F_DIGITS)
        heapq.heappush(heap, (f, count + env.count_to_go(key), -g, next(tie), key, cost))
        hooks.on_generate(key, g)

    for key, g, count, h, payload in env.start_states():
        push(key, g, count, h, None, payload)

    def path_to(key: K) -> list[tuple[K, float, P | None]]:
        path: list[tuple[K, float, P | None]] = []
        at: K | None = key
        while at is not None:
            came_from, payload = parent[at]
            path.append((at, best[at][0], payload))
            at = came_from
        path.reverse()
        return path

    goal: list[tuple[K, float, P | None]] | None = None
    goal_f, goal_count = math.inf, 0
    extra = 0
    while heap:
        f, least, _, _, key, cost = heapq.heappop(heap)
        if best[key] is not cost:
            continue  # superseded by a better entry
        if goal is not None:
            if f > goal_f or extra >= tie_budget:
                break
            if least >= goal_count:
                continue
            extra += 1
        g, count = cost
        if env.is_cursor(key):
            hooks.on_advance(key, g)
        else:
            hooks.on_expand(key, g, key in expanded)
            expanded.add(key)
        if env.is_goal(key):
            if goal is None or count < goal_count:
                # Copied now: a later improvement may rewrite the parents on its way.
                goal, goal_f, goal_count = path_to(key), f, count
            continue
        for nkey, ng, ncount, nh, payload in env.successors(key, g, count):
            push(nkey, ng, ncount, nh, key, payload)
    if goal is None:
        raise NoPath
    return goal
