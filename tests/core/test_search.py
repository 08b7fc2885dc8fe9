"""The generic A* (app/core/search.py) on environments of its own, knowing nothing of maps:
optimal costs, the count as the second cost, reopening under an inconsistent heuristic,
cursors told apart from states in the hooks, NoPath, and no state shared between calls."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from app.core.planner import plan_route
from app.core.search import NoPath, Successor, astar
from tests.support.core_helpers import PAPER_PROFILE, fleet

#: A small weighted digraph: node -> [(next, time, stops and turns)].
Graph = dict[str, list[tuple[str, float, int]]]


@dataclass
class GraphEnvironment:
    graph: Graph
    start: str
    goal: str
    h: dict[str, float] = field(default_factory=dict)
    cursors: frozenset[str] = frozenset()

    def start_states(self) -> Iterator[Successor[str, str]]:
        yield self.start, 0.0, 0, self.h.get(self.start, 0.0), None

    def is_goal(self, key: str) -> bool:
        return key == self.goal

    def successors(self, key: str, g: float, count: int) -> Iterator[Successor[str, str]]:
        for nxt, t, c in self.graph.get(key, []):
            yield nxt, g + t, count + c, self.h.get(nxt, 0.0), f"{key}->{nxt}"

    def count_to_go(self, key: str) -> float:
        return 0.0

    def is_cursor(self, key: str) -> bool:
        return key in self.cursors


@dataclass
class Recorder:
    expanded: list[tuple[str, bool]] = field(default_factory=list)
    advanced: list[str] = field(default_factory=list)
    generated: int = 0

    def on_expand(self, key: object, g: float, reopened: bool) -> None:
        self.expanded.append((str(key), reopened))

    def on_advance(self, key: object, g: float) -> None:
        self.advanced.append(str(key))

    def on_generate(self, key: object, g: float) -> None:
        self.generated += 1


DIAMOND: Graph = {"s": [("a", 1.0, 0), ("b", 2.0, 0)], "a": [("t", 5.0, 0)],
                  "b": [("t", 1.0, 0)]}


def test_the_cheapest_path_with_its_costs_and_moves() -> None:
    path = astar(GraphEnvironment(DIAMOND, "s", "t"), Recorder())
    assert [(k, g, m) for k, g, m in path] == [("s", 0.0, None), ("b", 2.0, "s->b"),
                                               ("t", 3.0, "b->t")]


def test_among_equal_times_the_fewer_stops_and_turns_win() -> None:
    graph: Graph = {"s": [("a", 1.0, 2), ("b", 1.0, 0)], "a": [("t", 1.0, 0)],
                    "b": [("t", 1.0, 1)]}
    path = astar(GraphEnvironment(graph, "s", "t"), Recorder())
    assert [k for k, _, _ in path] == ["s", "b", "t"]


def test_times_within_the_tolerance_are_equal() -> None:
    # Via a: 1e-7 s later but calmer: within 1e-6 s it is as early, so it wins.
    graph: Graph = {"s": [("a", 1.0 + 1e-7, 0), ("b", 1.0, 3)], "a": [("t", 1.0, 0)],
                    "b": [("t", 1.0, 0)]}
    assert [k for k, _, _ in astar(GraphEnvironment(graph, "s", "t"), Recorder())] == \
        ["s", "a", "t"]


def test_an_inconsistent_heuristic_still_gives_the_optimum_by_reopening() -> None:
    # Admissible (h ≤ the true rest) but inconsistent from b to c: a is first reached
    # directly, expanded, then reached cheaper through b and c and expanded again.
    graph: Graph = {"s": [("a", 3.5, 0), ("b", 1.0, 0)], "b": [("c", 1.0, 0)],
                    "c": [("a", 1.0, 0)], "a": [("t", 1.0, 0)]}
    h = {"b": 3.0}
    hooks = Recorder()
    path = astar(GraphEnvironment(graph, "s", "t", h), hooks)
    assert path[-1][1] == 4.0 and [k for k, _, _ in path] == ["s", "b", "c", "a", "t"]
    assert ("a", True) in hooks.expanded


def test_cursors_are_advanced_not_expanded() -> None:
    hooks = Recorder()
    astar(GraphEnvironment(DIAMOND, "s", "t", cursors=frozenset({"a", "b"})), hooks)
    assert {k for k, _ in hooks.expanded} == {"s", "t"}
    assert set(hooks.advanced) == {"a", "b"}
    assert hooks.generated == 5  # s, a, b, t via a, t via b


def test_no_path_raises() -> None:
    with pytest.raises(NoPath):
        astar(GraphEnvironment({"s": [("a", 1.0, 0)]}, "s", "t"), Recorder())


def test_a_hook_may_end_the_search() -> None:
    class Stop(Exception):
        pass

    class Budget(Recorder):
        def on_expand(self, key: object, g: float, reopened: bool) -> None:
            raise Stop

    with pytest.raises(Stop):
        astar(GraphEnvironment(DIAMOND, "s", "t"), Budget())


def test_searches_in_threads_share_nothing() -> None:
    # A long chain per thread, with different lengths: each must find its own end.
    def chain(n: int) -> Graph:
        return {f"n{i}": [(f"n{i + 1}", 1.0, 0)] for i in range(n)}

    results: dict[int, float] = {}

    def run(n: int) -> None:
        results[n] = astar(GraphEnvironment(chain(n), "n0", f"n{n}"), Recorder())[-1][1]

    threads = [threading.Thread(target=run, args=(n,)) for n in (300, 500, 700, 900)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == {300: 300.0, 500: 500.0, 700: 700.0, 900: 900.0}


def test_the_paper_algorithm_reports_its_expansions() -> None:
    """Its states are nodes (ints): they used to be counted as cursors, so 0."""
    from app.core.environment import PlanRequest
    from app.core.execution import ExecutionModel
    from app.core.heuristics import HeuristicCache
    from app.core.search_stats import PlanningBudget

    fl = fleet()
    request = PlanRequest(fl.map, PAPER_PROFILE, fl.table,
                          ExecutionModel.build("timetable", PAPER_PROFILE), "A",
                          fl.map.index(1), fl.map.index(64), 0.0, algorithm="paper",
                          heuristic="paper", engine=fl.engine)
    stats = plan_route(request, HeuristicCache(), PlanningBudget()).route.stats
    assert stats is not None and stats.expanded > 0 and stats.generated >= stats.expanded
