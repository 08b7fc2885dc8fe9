"""The compiled planning engine (native/, app.core.native_search) against the Python SIPP,
its reference, each a fleet of its own (the same state, another PlanningEngine): on random
instances (the property generators of test_properties: random grids,
blocked nodes, one-way and cut arcs, corridors with sidings, idle AGVs, holds, committed
routes; both profiles; every heuristic) both give the same arrival, both routes pass the
independent checker, and both refuse the same requests. Also: the extension is really
built by the install, its window arrays stay in step with the table through random
operation sequences, and it lets other Python threads run while it searches.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections import Counter
from dataclasses import replace

import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

from app.core import (
    HEURISTICS,
    CoreError,
    Fleet,
    HeuristicCache,
    NoRoute,
    PlanningBudget,
    PlanningBudgetExceeded,
    PlanningEngine,
    Route,
    VehicleProfile,
    engine,
    grid_map,
    native_search,
    replay,
)
from app.core.environment import PlanRequest
from app.core.execution import ExecutionModel
from app.core.heuristics import ExactTable, build_table
from app.core.planner import plan_route
from app.core.reservations import LaneWindow, NodeWindow, ReservationTable
from app.core.search import NoPath
from app.core.search_stats import SearchStats
from app.core.validation import conflicting
from tests.core.test_properties import PLANNED, Instance, apply, build, instances, scenarios
from tests.support.checker import check_route_kinematics
from tests.support.core_helpers import independent_check, plain_map, plain_profile, plain_route
from tests.support.properties import COMMON, EPS, PROFILES, MapSpec, fleet, map_specs

pytestmark = pytest.mark.skipif(not engine.native_built(), reason="native engine not built")

#: What the comparison saw, for the report.
STATS: Counter[str] = Counter()


def test_the_install_built_the_extension() -> None:
    from app.core import _engine

    assert _engine.__file__ is not None and _engine.__file__.endswith(".so")
    assert engine.native_built()
    assert engine.ENGINES == ("native", "python")
    assert PlanningEngine.default() == PlanningEngine.native()


def test_an_engine_is_named_by_the_setting() -> None:
    assert PlanningEngine.named(None) == PlanningEngine.named("") == PlanningEngine.default()
    assert PlanningEngine.named(" Python ").name == "python"
    assert not PlanningEngine.python().native_search
    assert not PlanningEngine.python().plans_outside_lock
    assert PlanningEngine.native().native_search and PlanningEngine.native().native_heuristics
    with pytest.raises(ValueError, match="must be one of"):
        PlanningEngine.named("cuda")


def _twin(fl: Fleet, engine: PlanningEngine) -> Fleet:
    """A fleet in the same state (snapshot and restore) planning with another engine; the
    same heuristic cache, as one fleet asked with each engine in turn would have."""
    return replay.restore(replay.capture(fl), fl.cache, fl.budget, fl.max_agvs, fl.clock,
                          engine=engine)


def _outcome(fl_plan: object) -> Route | str:
    try:
        route = fl_plan()  # type: ignore[operator]
    except NoRoute:
        return "NoRoute"
    except PlanningBudgetExceeded:
        return "PlanningBudgetExceeded"
    assert isinstance(route, Route)
    return route


def _turns_and_stops(route: Route) -> int:
    stops = sum(1 for s in route.steps[1:] if s.tnode)
    turns = sum(1 for s in route.steps
                if s.heading_in is not None and s.heading_out is not None
                and abs(s.heading_in - s.heading_out) > 1e-9)
    return stops + turns


@settings(max_examples=1200, **COMMON)  # type: ignore[arg-type]
@given(inst=instances(), heuristic=st.sampled_from(["exact"] * 5 + list(HEURISTICS[1:])))
def test_native_and_python_engines_agree(inst: Instance, heuristic: str) -> None:
    note(repr(inst))
    b = build(inst)
    fl = b.fl
    assert fl.engine == PlanningEngine.native()
    fleets = {"native": fl, "python": _twin(fl, PlanningEngine.python())}
    outcome: dict[str, Route | str] = {}
    for name, one in fleets.items():
        outcome[name] = _outcome(lambda one=one: one.plan(PLANNED, b.start, b.goal,
                                                          b.start_time, b.heading,
                                                          heuristic=heuristic, dry_run=True))
    native, python = outcome["native"], outcome["python"]
    STATS["instances compared"] += 1
    if isinstance(python, str) or isinstance(native, str):
        assert native == python, f"native: {native}, python: {python}"
        STATS[f"both refused ({python})"] += 1
        return
    assert abs(native.arrival_time - python.arrival_time) <= EPS, (
        native.steps, python.steps)
    STATS["same arrival"] += 1
    STATS["same steps" if native.steps == python.steps else "other steps, same arrival"] += 1
    # The second cost: among equally early routes both pick one as calm.
    assert _turns_and_stops(native) == _turns_and_stops(python), (native.steps, python.steps)
    graph, prof = plain_map(fl.map), plain_profile(fl.profile)
    deg = None if b.heading is None else {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}[
        b.heading]
    for route in (native, python):
        assert check_route_kinematics(graph, prof, plain_route(fl.map, route), deg) == []
        assert independent_check(fl, [*b.history, route]) == []


@settings(max_examples=60, **COMMON)  # type: ignore[arg-type]
@given(scenario=scenarios())
def test_window_arrays_stay_in_step_with_the_table(
    scenario: tuple[MapSpec, str, list[tuple[object, ...]]],
) -> None:
    spec, profile, ops = scenario
    fl = fleet(spec.build(), PROFILES[profile])
    for op in ops:
        with contextlib.suppress(CoreError):
            apply(fl, op)
        table = fl.table
        assert table.native is not None
        holders = {w.holder for w in table.node_windows()} | {"nobody"}
        for node in range(fl.map.node_count):
            for holder in holders:
                safe = table.safe_intervals(node, exclude=holder)
                los, his = table.native.native.safe_intervals(
                    node, table.native.holder_index(holder))
                assert (los, his) == (safe.los, safe.his), (node, holder)
        assert table.native.native.node_window_count == sum(1 for _ in table.node_windows())
        assert table.native.native.lane_window_count == sum(1 for _ in table.lane_windows())


def _placed(w: NodeWindow | LaneWindow, how: str, shift: float, stretch: float
            ) -> tuple[float, float]:
    """A span made from a window's: moved (by shift, stretched), or against it."""
    tenth = 0.1 * min(w.end - w.start, 10.0)
    if how == "moved" or not math.isfinite(w.end - w.start):
        return w.start + shift, max(w.start, w.end + stretch) + shift
    return {"inside": (w.start + tenth, w.end - tenth),
            "around": (w.start - tenth, w.end + tenth),
            "before": (w.start - 1.0, w.start + tenth),
            "after": (w.end - tenth, w.end + 1.0)}[how]


@settings(max_examples=120, **COMMON)  # type: ignore[arg-type]
@given(scenario=scenarios(), shift=st.floats(-3.0, 3.0), stretch=st.floats(-2.0, 2.0),
       data=st.data())
def test_the_compiled_conflict_check_finds_what_validation_finds(
    scenario: tuple[MapSpec, str, list[tuple[object, ...]]], shift: float, stretch: float,
    data: st.DataObject,
) -> None:
    """Windows made from the table's own (moved by `shift` and `stretch`, or placed just
    against one: so some meet others', at a node, head-on or overtaking, and some do not),
    checked against the table: the compiled check names the first window
    validation.conflicting finds a clash for, or none when it finds none."""
    spec, profile, ops = scenario
    fl = fleet(spec.build(), PROFILES[profile])
    for op in ops:
        with contextlib.suppress(CoreError):
            apply(fl, op)
    table = fl.table
    assert table.native is not None
    holders = sorted({w.holder for w in table.node_windows()} |
                     {w.holder for w in table.lane_windows()})
    for holder in holders:
        # Everyone else's windows as this holder's, moved at random, or just inside, just
        # around, ending just after or starting just before the other one's (overtaking
        # either way round on a lane, when they go the same way; a touch at either end).
        way = data.draw(st.sampled_from([1, -1]))
        how = data.draw(st.sampled_from(["moved", "inside", "around", "before", "after"]))

        def span(w: NodeWindow | LaneWindow, how: str = how) -> tuple[float, float]:
            return _placed(w, how, shift, stretch)

        moved_nodes = [replace(w, holder=holder, start=span(w)[0], end=span(w)[1],
                               released=False)
                       for w in table.node_windows() if w.holder != holder]
        moved_lanes = [replace(w, holder=holder, start=span(w)[0], end=span(w)[1],
                               direction=way * w.direction)
                       for w in table.lane_windows() if w.holder != holder]
        exclude = data.draw(st.sampled_from([holder, holder, "nobody"]))
        # The node windows alone, the lane windows alone (else a node clash, found first,
        # would hide every lane rule), and both.
        for nodes, lanes in ((moved_nodes, []), ([], moved_lanes), (moved_nodes, moved_lanes)):
            clash = next(conflicting(table, nodes, lanes, exclude), None)
            first = table.native.first_conflict(nodes, lanes, exclude)
            STATS[f"conflict check: {clash[2] if clash else 'none'}"] += 1
            if clash is None:
                assert first == -1, (holder, exclude)
            else:
                mine = clash[0]
                expected = (nodes.index(mine) if isinstance(mine, NodeWindow)
                            else len(nodes) + lanes.index(mine))
                assert first == expected, (holder, exclude)


def test_budget_and_refusal_are_the_python_engines() -> None:
    wmap = grid_map(30, 30)
    profile = VehicleProfile()
    results = {}
    for name in engine.ENGINES:
        table = ReservationTable(profile.clearance)
        with pytest.raises(PlanningBudgetExceeded) as exc:
            plan_route(PlanRequest(wmap, profile, table,
                                   ExecutionModel.build("timetable", profile), "X", 0,
                                   899, 0.0, heuristic="euclidean",
                                   engine=PlanningEngine(name)),
                       HeuristicCache(), PlanningBudget(5, 5.0))
        results[name] = exc.value.args[0].split(" in ")[0]
    assert results["native"] == results["python"]


def test_the_search_releases_the_gil() -> None:
    """A long native search (a goal walled off on a big grid, every state looked at) and a
    Python thread counting meanwhile: the count goes on during the search."""
    side = 220
    wmap = grid_map(side, side)
    profile = VehicleProfile()
    table = ReservationTable(profile.clearance)
    goal = side * side - 1
    # Hold the goal's neighbours for good from the start: no route, after the whole grid.
    for node in (goal - 1, goal - side):
        table.add(NodeWindow(table.next_id(), "hold", "H", node, -math.inf, math.inf))
    h = build_table(wmap, profile, "euclidean", goal, PlanningEngine.native())
    assert h.stop
    counted: list[int] = []
    stop = threading.Event()

    def count() -> None:
        n = 0
        while not stop.is_set():
            n += 1
            if n % 1000 == 0:
                counted.append(n)
                time.sleep(0)

    worker = threading.Thread(target=count)
    worker.start()
    try:
        time.sleep(0.05)
        request = PlanRequest(wmap, profile, table, ExecutionModel.build("timetable", profile),
                              "X", 0, goal, 0.0, engine=PlanningEngine.native())
        before = len(counted)
        began = time.perf_counter()
        with pytest.raises(NoPath):
            native_search.search(request, h, math.inf,
                                      SearchStats(PlanningBudget(10**7, 60.0)))
        seconds = time.perf_counter() - began
        during = len(counted) - before
    finally:
        stop.set()
        worker.join()
    print(f"native search {seconds:.3f} s, {during} batches counted meanwhile")
    assert seconds > 0.05, "the search was too short to tell"
    # Held for the whole call, the GIL would let the counter add a batch or two at most.
    assert during >= 10, f"little Python progress in {seconds:.3f} s of native search"


@settings(max_examples=80, **COMMON)  # type: ignore[arg-type]
@given(spec=map_specs(), profile=st.sampled_from(sorted(PROFILES)), data=st.data())
def test_exact_tables_match_scipys(spec: MapSpec, profile: str, data: st.DataObject) -> None:
    """The compiled exact-heuristic Dijkstra gives scipy's tables (heuristics._ExactGraph)."""
    wmap = spec.build()
    prof = PROFILES[profile]
    target = data.draw(st.integers(0, wmap.node_count - 1))
    scipy_table = build_table(wmap, prof, "exact", target, PlanningEngine.python())
    native_table = build_table(wmap, prof, "exact", target, PlanningEngine.native())
    assert isinstance(native_table, ExactTable) and isinstance(scipy_table, ExactTable)
    for field in ("stop", "passing", "departure"):
        ours, theirs = getattr(native_table, field), getattr(scipy_table, field)
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs, strict=True):
            assert (a == b == math.inf) or abs(a - b) <= 1e-9, (field, a, b)
    assert list(native_table.stop_turns.flat) == list(scipy_table.stop_turns.flat)
