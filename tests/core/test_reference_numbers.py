"""Every number of planning-model.md §6."""

from __future__ import annotations

import math

import pytest

from app.core import HeuristicCache, PlanningEngine, VehicleProfile
from app.core.heuristics import build_table
from tests.support.core_helpers import PAPER_PROFILE, fleet, paper_grid

GRID = paper_grid()
ENGINE = PlanningEngine.default()


def test_arc_times() -> None:
    p = PAPER_PROFILE
    assert p.arc_time(1.0, False, False) == pytest.approx(1.0)
    assert p.arc_time(1.0, True, False) == pytest.approx(1.25)
    assert p.arc_time(1.0, False, True) == pytest.approx(1.25)
    assert p.arc_time(1.0, True, True) == pytest.approx(1.5)
    assert p.arc_time(0.2, True, True) == pytest.approx(2 * math.sqrt(0.1), abs=1e-9)
    assert p.arc_time(0.2, True, True) == pytest.approx(0.632, abs=5e-4)


def test_short_arcs_force_stops() -> None:
    p = PAPER_PROFILE  # L_a = L_d = 0.25
    assert p.arc_time(0.2, True, False) is None  # cannot reach v from a stop
    assert p.arc_time(0.2, False, True) is None  # cannot brake from v in time
    assert p.arc_time(0.2, False, False) == pytest.approx(0.2)


def test_rotation() -> None:
    assert PAPER_PROFILE.rotation(90) == pytest.approx(1.0)
    assert PAPER_PROFILE.rotation(180) == pytest.approx(2.0)


@pytest.mark.parametrize(("heading", "expected"), [("E", 7.5), ("W", 9.5)])
def test_straight_run_1_to_8(heading: str, expected: float) -> None:
    route = fleet().plan("B", 1, 8, 0.0, heading, dry_run=True)
    assert route.arrival_time == pytest.approx(expected)
    turns = [s for s in route.steps[1:-1] if s.tnode]
    assert turns == []


def test_corner_to_corner_free_heading_one_turn() -> None:
    route = fleet().plan("B", 1, 64, 0.0, None, dry_run=True)
    assert route.arrival_time == pytest.approx(16.0)
    assert sum(1 for s in route.steps[1:-1] if s.tnode) == 1


def test_paper_heuristic_without_turn_terms() -> None:
    p0 = VehicleProfile(1.0, None, None, 0.0, 0.5)
    table = build_table(GRID, p0, "paper", GRID.index(8), ENGINE)
    assert [table.nodes[GRID.index(n)] for n in (1, 44, 30, 47)] == pytest.approx([7, 9, 5, 6])


def test_euclidean_heuristic() -> None:
    p0 = VehicleProfile(1.0, None, None, 0.0, 0.5)
    table = build_table(GRID, p0, "euclidean", GRID.index(8), ENGINE)
    values = [table.nodes[GRID.index(n)] for n in (1, 44, 30, 47)]
    assert values == pytest.approx([7, 6.40, 3.61, 5.10], abs=5e-3)


def test_paper_heuristic_with_profile() -> None:
    table = build_table(GRID, PAPER_PROFILE, "paper", GRID.index(8), ENGINE)
    values = [table.nodes[GRID.index(n)] for n in (1, 44, 30, 47)]
    assert values == pytest.approx([7, 10.5, 6.5, 7.5])


def test_exact_heuristic_from_44_by_heading() -> None:
    table = build_table(GRID, PAPER_PROFILE, "exact", GRID.index(8), ENGINE)
    by_heading = {}
    for a in GRID.in_arcs[GRID.index(44)]:
        by_heading[GRID.format_heading(GRID.arcs[a].heading)] = table.stop[a]
    assert by_heading == pytest.approx({"N": 11.0, "E": 11.0, "S": 12.0, "W": 12.0})
    # The start-state form agrees, and a free heading takes the best one.
    for name, value in (("N", 11.0), ("E", 11.0), ("S", 12.0), ("W", 12.0)):
        heading = GRID.parse_heading(name)
        assert table.at_start(GRID, PAPER_PROFILE, GRID.index(44), heading) == pytest.approx(value)
    assert table.at_start(GRID, PAPER_PROFILE, GRID.index(44), None) == pytest.approx(11.0)


def test_detour_around_idle_vehicle() -> None:
    fl = fleet()
    fl.set_idle("X", 5)
    route = fl.plan("B", 1, 8, 0.0, "E")
    assert route.arrival_time == pytest.approx(13.5)
    assert [GRID.node_ids[s.node] for s in route.steps] == [1, 9, 10, 11, 12, 13, 14, 15,
                                                           16, 8]


@pytest.mark.parametrize("heuristic", ["exact", "paper", "manhattan", "euclidean"])
def test_every_heuristic_gives_the_same_optimum(heuristic: str) -> None:
    fl = fleet()
    fl.set_idle("X", 5)
    route = fl.plan("B", 1, 8, 0.0, "E", heuristic=heuristic, dry_run=True)
    assert route.arrival_time == pytest.approx(13.5)


def test_heuristics_admissible_against_exact_everywhere() -> None:
    cache = HeuristicCache()
    for target in (0, 7, 27, 63):
        exact, _ = cache.get(GRID, PAPER_PROFILE, "exact", target, ENGINE)
        for name in ("paper", "manhattan", "euclidean"):
            table, _ = cache.get(GRID, PAPER_PROFILE, name, target, ENGINE)
            for a in range(GRID.arc_count):
                assert table.stop[a] <= exact.stop[a] + 1e-9


def _stops_and_turns(route, start_heading: float) -> int:  # type: ignore[no-untyped-def]
    """Runs (each ends in a stop) plus turns made standing, as the search counts them."""
    runs = sum(1 for s in route.steps[1:] if s.tnode)
    headings = [(start_heading, route.steps[0].heading_out)] + [
        (s.heading_in, s.heading_out) for s in route.steps[1:] if s.tnode]
    turns = sum(1 for h_in, h_out in headings
                if h_in is not None and h_out is not None and h_in != h_out)
    return runs + turns


@pytest.mark.parametrize("blocked", [(), (20, 28, 36, 46)])
def test_count_table_bounds_the_routes_stops_and_turns(blocked) -> None:  # type: ignore[no-untyped-def]
    # A lower bound on every route's stops and turns; on the open grid, where the calmest
    # route is also an earliest one, the empty map's earliest route makes exactly that many.
    from app.core import Fleet, grid_map

    wmap = grid_map(8, 8, blocked_nodes=blocked)
    cache = HeuristicCache()
    fl = Fleet("t", wmap, PAPER_PROFILE, cache)
    nodes = wmap.node_ids
    for start in nodes[::5]:
        for goal in nodes[::7]:
            if start == goal:
                continue
            for heading in ("N", "E"):
                route = fl.plan("A", start, goal, 0.0, heading, dry_run=True)
                table, _ = cache.get(wmap, PAPER_PROFILE, "exact", wmap.index(goal),
                                     fl.engine)
                assert table.counts is not None
                turned_onto = table.counts.turned_onto
                first = route.steps[1].arc_in
                assert first is not None
                s = wmap.index(start)
                # The start's bound: leave along some arc (turning if need be), then that run.
                bound = min(
                    1 + (wmap.parse_heading(heading) != wmap.arcs[b].heading) + turned_onto[b]
                    for b in wmap.out_arcs[s]
                )
                made = _stops_and_turns(route, wmap.parse_heading(heading))
                assert bound <= made if blocked else bound == made, (start, goal, heading)
