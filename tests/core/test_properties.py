"""Property tests of the planner core (issue 2, "Proof"; docs/planning-model.md §4, §5).

1. ``sipp`` agrees with the brute-force reference planner (tests/support/reference_planner.py) on
   the earliest arrival, on random small grids with blocked nodes, one-way and blocked
   arcs, 1-wide corridors with sidings, idle AGVs, direct holds and committed routes of
   other AGVs; every committed result passes the independent checker.
2. Random sequences of plan / hold / unhold / set_idle / progress / release_route /
   remove_agv never leave two conflicting windows in the table (checked pairwise here with
   the §4 rules, not with the core's code), and every failed operation leaves the table
   exactly as it was. The same on maps whose idle AGVs make way (all movable, timetable
   and confirmed, depth 1–3), with sequences that stand AGVs idle first and then ask for
   routes to or through their nodes: about half of them commit make-way routes (placing
   a make-way route's windows nowhere in the scratch table makes it fail).
3. Every heuristic gives the same arrival.
4. The heuristic cache is not fooled by a map that reuses a freed map's ``id()`` (it once
   keyed tables by ``id()``; maps now carry a process-unique ``uid``).

All times are multiples of 0.25 s (the reference's grid step) under both profiles.
"""

from __future__ import annotations

import contextlib
import copy
import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

from app.core import (
    HEURISTICS,
    CoreError,
    Fleet,
    HeuristicCache,
    MakeWayPolicy,
    NoRoute,
    PlanningEngine,
    Route,
    WarehouseMap,
    grid_map,
)
from app.core.execution import ExecutionModel
from tests.support.checker import check_route_kinematics
from tests.support.core_helpers import (
    PAPER_PROFILE,
    independent_check,
    plain_map,
    plain_profile,
    plain_route,
)
from tests.support.properties import (
    COMMON,
    DT,
    EPS,
    PROFILES,
    MapSpec,
    fleet,
    map_specs,
    quarters,
    snapshot,
    table_conflicts,
)
from tests.support.reference_planner import earliest_arrival

INF = math.inf
HEADING_DEG: dict[str | None, float | None] = {
    None: None, "E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0,
}
HEADINGS = st.sampled_from([None, "N", "E", "S", "W"])
PLANNED = "X"

#: What the tests saw, for the report (``python -c`` can print it after calling a test).
STATS: Counter[str] = Counter()

@dataclass(frozen=True)
class Instance:
    map: MapSpec
    profile: str
    setup: tuple[tuple[Any, ...], ...]
    """("idle", agv, node, heading, since) | ("hold", holder, node, start, end) |
    ("route", agv, start, goal, start_time, heading); X's own prior route uses agv "X"."""
    start: int
    goal: int
    start_time: float
    heading: str | None
    x_mode: str  # "new", "idle" (X stands at its start), "routed" (X parks at its start)


@st.composite
def instances(draw: st.DrawFn) -> Instance:
    spec = draw(map_specs())
    free = spec.free
    start = draw(st.sampled_from(free))
    away = [n for n in free if n != start]
    same = not away or draw(st.sampled_from([False] * 9 + [True]))
    goal = start if same else draw(st.sampled_from(away))
    # Mostly keep other vehicles' starts, parking and idle spots off X's start and goal
    # (else most instances are trivially blocked); sometimes let them fall anywhere.
    others = [n for n in free if n not in (start, goal)]
    anywhere = not others or draw(st.sampled_from([False] * 4 + [True]))
    spot = st.sampled_from(free if anywhere else others)
    node = st.sampled_from(free)
    profile = draw(st.sampled_from(sorted(PROFILES)))
    setup: list[tuple[Any, ...]] = []
    # Oncoming traffic: routes from near X's goal to near X's start meet X head-on.
    cols = spec.cols

    def near(n: int) -> list[int]:
        r, c = divmod(n - 1, cols)
        return [m for m in others if abs((m - 1) // cols - r) + abs((m - 1) % cols - c) <= 1]

    near_start, near_goal = near(start) or others or free, near(goal) or others or free
    for i in range(draw(st.sampled_from([1, 2, 2, 3, 3, 0]))):
        if not anywhere and draw(st.booleans()):
            a, b = draw(st.sampled_from(near_goal)), draw(st.sampled_from(near_start))
            if draw(st.booleans()):
                a, b = b, a  # or following / crossing in X's direction
        else:
            a, b = draw(spot), draw(spot)
        setup.append(("route", f"O{i}", a, b, draw(quarters(0, 6)), draw(HEADINGS)))
    for i in range(draw(st.integers(0, 2))):
        since = draw(st.one_of(st.none(), quarters(0, 10)))
        setup.append(("idle", f"I{i}", draw(spot), draw(HEADINGS), since))
    for i in range(draw(st.integers(0, 3))):
        at = draw(node)
        begin = draw(quarters(0, 12))
        length = draw(st.one_of(quarters(0.25, 6), st.none()))
        if length is None and at in (start, goal) and not anywhere:
            length = 3.0  # a hold with no end there would block X for good
        setup.append(("hold", f"H{i}", at, begin, None if length is None else begin + length))
    x_mode = draw(st.sampled_from(["new", "new", "new", "idle", "routed"]))
    if x_mode == "routed":
        setup.append(("route", PLANNED, draw(node), start, draw(quarters(0, 4)),
                      draw(HEADINGS)))
    order = draw(st.permutations(setup))
    return Instance(spec, profile, tuple(order), start, goal, draw(quarters(0, 5)),
                    draw(HEADINGS), x_mode)


@dataclass
class Built:
    fl: Fleet
    history: list[Route]
    start: int
    goal: int
    start_time: float
    heading: str | None


def build(inst: Instance) -> Built:
    """The fleet of an instance (setup operations that conflict are skipped) and X's
    request, adjusted to X's mode."""
    fl = fleet(inst.map.build(), PROFILES[inst.profile])
    history: list[Route] = []
    for op in inst.setup:
        try:
            if op[0] == "route":
                _, agv, s, g, t, h = op
                history.append(fl.plan(agv, s, g, t, h))
            elif op[0] == "idle":
                _, agv, n, h, since = op
                fl.set_idle(agv, n, h, since)
            else:
                _, holder, n, s, e = op
                fl.add_hold(holder, n, s, e)
        except CoreError:
            pass
    start, t0 = inst.start, inst.start_time
    if inst.x_mode == "routed" and PLANNED in fl.routes:
        prior = fl.routes[PLANNED]
        start = fl.map.node_ids[prior.goal]
        t0 = prior.arrival_time + inst.start_time
    elif inst.x_mode == "idle":
        with contextlib.suppress(CoreError):
            fl.set_idle(PLANNED, start, inst.heading, t0)
    return Built(fl, history, start, inst.goal, t0, inst.heading)


def reference_windows(fl: Fleet, agv: str) -> tuple[list[tuple[Any, float, float]],
                                                     list[tuple[Any, Any, float, float]]]:
    """Every window of another holder, as the reference planner takes them."""
    ids = fl.map.node_ids
    nodes = [(ids[w.node], w.start, w.end) for w in fl.table.node_windows() if w.holder != agv]
    lanes = []
    for w in fl.table.lane_windows():
        if w.holder != agv:
            arc = fl.map.arcs[w.arc]
            lanes.append((ids[arc.tail], ids[arc.head], w.start, w.end))
    return nodes, lanes


def on_grid(t: float) -> bool:
    return not math.isfinite(t) or abs(t / DT - round(t / DT)) < 1e-9


def horizon_for(b: Built, nodes: list[tuple[Any, float, float]]) -> float:
    """Past the last finite window bound, the windows are static: leave room to get there."""
    last = max([b.start_time] + [t for _, s, e in nodes for t in (s, e) if math.isfinite(t)])
    return last - b.start_time + 20.0


def describe(b: Built, nodes: Any, lanes: Any) -> str:
    return (f"start={b.start} goal={b.goal} t0={b.start_time} heading={b.heading} "
            f"profile={b.fl.profile} node windows={nodes} lane windows={lanes}")


@settings(max_examples=500, **COMMON)  # type: ignore[arg-type]
@given(inst=instances())
def test_sipp_matches_the_reference_planner(inst: Instance) -> None:
    note(repr(inst))
    b = build(inst)
    fl = b.fl
    nodes, lanes = reference_windows(fl, PLANNED)
    assert all(on_grid(s) and on_grid(e) for _, s, e in nodes), nodes
    assert all(on_grid(s) and on_grid(e) for _, _, s, e in lanes), lanes
    graph, prof = plain_map(fl.map), plain_profile(fl.profile)
    deg = HEADING_DEG[b.heading]
    try:
        route: Route | None = fl.plan(PLANNED, b.start, b.goal, b.start_time, b.heading)
    except NoRoute:
        route = None
    horizon = horizon_for(b, nodes)
    ref = earliest_arrival(graph, prof, b.start, b.goal, b.start_time, deg, nodes, lanes,
                           dt=DT, horizon=horizon)
    STATS["reference comparisons"] += 1
    if route is None:
        STATS["both: no route" if ref is None else "DISAGREE"] += 1
        assert ref is None, (
            f"sipp says NoRoute, the reference arrives at {ref}: " + describe(b, nodes, lanes))
        return
    if ref is None and route.arrival_time - b.start_time > horizon - EPS:
        STATS["reference re-run with a longer horizon"] += 1
        ref = earliest_arrival(graph, prof, b.start, b.goal, b.start_time, deg, nodes,
                               lanes, dt=DT, horizon=route.arrival_time - b.start_time + 1.0)
    assert ref is not None and abs(ref - route.arrival_time) <= EPS, (
        f"sipp arrives at {route.arrival_time}, the reference at {ref}: "
        + describe(b, nodes, lanes))
    STATS["both: same arrival"] += 1
    free_run = fleet(fl.map, fl.profile, fl.cache).plan(PLANNED, b.start, b.goal, b.start_time,
                                              b.heading, dry_run=True)
    if route.arrival_time > free_run.arrival_time + EPS:
        STATS["same arrival, later than on an empty map (waits or detours)"] += 1
        if len(inst.map.blocked) and inst.map.rows == 3 and not inst.map.one_way:
            STATS["  of which on a corridor-like map"] += 1
    if any(s.tnode and s.dtime is not None and i > 0 for i, s in enumerate(route.steps)):
        STATS["same arrival, route stops on the way"] += 1
    assert check_route_kinematics(graph, prof, plain_route(fl.map, route), deg) == []
    assert independent_check(fl, [*b.history, route]) == []


@settings(max_examples=150, **COMMON)  # type: ignore[arg-type]
@given(inst=instances())
def test_every_heuristic_gives_the_same_arrival(inst: Instance) -> None:
    note(repr(inst))
    b = build(inst)
    results: dict[str, float | None] = {}
    for h in HEURISTICS:
        try:
            r = b.fl.plan(PLANNED, b.start, b.goal, b.start_time, b.heading, heuristic=h,
                          dry_run=True)
            results[h] = r.arrival_time
        except NoRoute:
            results[h] = None
    STATS["heuristic comparisons"] += 1
    values = list(results.values())
    if values[0] is None:
        assert all(v is None for v in values), results
    else:
        assert all(v is not None and abs(v - values[0]) <= EPS for v in values), (
            results, describe(b, *reference_windows(b.fl, PLANNED)))


# ------------------------------------------------------------------ operation sequences

AGVS = ("A", "B", "C", "D")
HOLDERS = ("H1", "H2")


@st.composite
def operations(draw: st.DrawFn, spec: MapSpec) -> tuple[Any, ...]:
    # Mostly free nodes; sometimes any id of the grid (a blocked one: UnknownNode).
    node = st.one_of(st.sampled_from(spec.free), st.sampled_from(spec.free),
                     st.sampled_from(spec.free), st.integers(1, spec.rows * spec.cols))
    kind = draw(st.sampled_from(
        ["plan"] * 6 + ["hold", "hold", "unhold", "idle", "progress", "progress", "release",
                        "remove", "close", "reopen"]))
    agv = draw(st.sampled_from(AGVS))
    # "pick": act on an AGV that has a route (or is idle, for remove) if there is one.
    pick = draw(st.sampled_from([True] * 3 + [False]))
    if kind == "plan":
        return ("plan", agv, draw(node), draw(node), draw(quarters(0, 12)), draw(HEADINGS),
                draw(st.sampled_from([True] * 3 + [False])),  # start where the AGV is bound
                draw(st.sampled_from([False] * 4 + [True])),  # dry run
                draw(st.sampled_from(["sipp"] * 4 + ["paper"])),
                draw(st.sampled_from(HEURISTICS)))
    if kind == "hold":
        length = draw(st.one_of(quarters(0.25, 8), quarters(0.25, 8), st.none()))
        return ("hold", draw(st.sampled_from(HOLDERS)), draw(node), draw(quarters(0, 15)),
                length)
    if kind == "unhold":
        return ("unhold", draw(st.integers(0, 3)))
    if kind == "close":
        # Nodes and lanes (any two neighbours: maybe no lane, InvalidRequest), for a span
        # or open-ended, maybe re-planning what it meets.
        lanes = [(n, n + 1) for n in spec.free] + [(n, n + spec.cols) for n in spec.free]
        return ("close", draw(st.lists(node, max_size=2)),
                draw(st.lists(st.sampled_from(lanes), max_size=2)), draw(quarters(0, 15)),
                draw(st.one_of(quarters(0.25, 8), st.none())), draw(st.booleans()))
    if kind == "reopen":
        return ("reopen", draw(st.integers(0, 2)))
    if kind == "idle":
        return ("idle", agv, draw(node), draw(HEADINGS),
                draw(st.one_of(st.none(), quarters(0, 12))))
    if kind == "progress":
        # by a node of its route, by any node (maybe not on the rest of it), or by time
        how = draw(st.sampled_from(["route node", "route node", "node", "time", "time"]))
        return ("progress", agv, pick, how, draw(st.integers(0, 8)), draw(node),
                draw(quarters(0, 12)))
    return (kind, agv, pick)


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[MapSpec, str, list[tuple[Any, ...]]]:
    spec = draw(map_specs(3, 5))
    ops = draw(st.lists(operations(spec), min_size=1, max_size=16))
    return spec, draw(st.sampled_from(sorted(PROFILES))), ops


def _pick(fl: Fleet, agv: str, pick: bool, idle_too: bool = False) -> str:
    pool = sorted(set(fl.routes) | (set(fl.idle) if idle_too else set()))
    if not pick or not pool:
        return agv
    return pool[AGVS.index(agv) % len(pool)]


def apply(fl: Fleet, op: tuple[Any, ...]) -> list[Route]:
    """Apply one operation; the routes it planned (a route request's, and the make-way
    routes planned with it)."""
    kind = op[0]
    if kind == "plan":
        _, agv, s, g, t, h, bound, dry, algorithm, heuristic = op
        if bound and agv in fl.routes:
            old = fl.routes[agv]
            s, t = fl.map.node_ids[old.goal], old.arrival_time + t
        elif bound and agv in fl.idle:
            idle = fl.idle[agv]
            s = fl.map.node_ids[idle.node]
            t = (idle.since or 0.0) + t
        answer = fl.request_route(agv, s, g, t, h, algorithm=algorithm, heuristic=heuristic,
                                  dry_run=dry)
        return [answer.route, *answer.made_way]
    if kind == "hold":
        _, holder, n, start, length = op
        fl.add_hold(holder, n, start, None if length is None else start + length)
    elif kind == "unhold":
        holds = sorted((w.id for w in fl.table.node_windows() if w.kind == "hold"),
                       key=lambda i: int(i.split("-")[1]))
        fl.remove_hold(holds[op[1]] if op[1] < len(holds) else "r-999999")
    elif kind == "close":
        _, nodes, lanes, start, length, replan = op
        fl.add_closure(nodes, lanes, start, None if length is None else start + length,
                       "test", replan)
    elif kind == "reopen":
        ids = sorted(fl.closures, key=lambda i: int(i.split("-")[1]))
        fl.remove_closure(ids[op[1] % len(ids)] if ids and op[1] else "c-999")
    elif kind == "idle":
        _, agv, n, h, since = op
        if fl.confirmed and n in fl.map.index_of and any(
                w.holder != agv for w in fl.table.node_windows(node=fl.map.index(n))):
            # A confirmed map takes an AGV found standing as a fact, blocking the routes
            # after it there (their windows then overlap its own by design): not a fact
            # these sequences can make up.
            return []
        # On a make-way map every idle AGV may be moved.
        fl.set_idle(agv, n, h, since, movable=fl.make_way.on or None)
    elif kind == "progress":
        _, agv, pick, how, k, n, t = op
        agv = _pick(fl, agv, pick)
        route = fl.routes.get(agv)
        if how == "route node" and route is not None:
            fl.report(agv, fl.map.node_ids[route.steps[k % len(route.steps)].node])
        elif how != "time":
            fl.report(agv, n)
        else:
            fl.report_time(agv, t + (route.start_time if route else 0.0))
    elif kind == "release":
        fl.release_route(_pick(fl, op[1], op[2]))
    else:
        fl.remove_agv(_pick(fl, op[1], op[2], idle_too=True))
    return []


@settings(max_examples=200, **COMMON)  # type: ignore[arg-type]
@given(scenario=scenarios())
def test_operation_sequences_keep_the_table_conflict_free(
    scenario: tuple[MapSpec, str, list[tuple[Any, ...]]],
) -> None:
    spec, profile, ops = scenario
    note(repr(scenario))
    run_sequence(fleet(spec.build(), PROFILES[profile]), ops)


@st.composite
def make_way_scenarios(draw: st.DrawFn) -> tuple[MapSpec, str, list[tuple[Any, ...]]]:
    """Sequences that put AGVs idle first, then ask for routes whose goal or way is often
    where an idle AGV stands (the other operations mixed in)."""
    spec = draw(map_specs(3, 5))
    free = st.sampled_from(spec.free)
    standing = [("idle", agv, draw(free), draw(HEADINGS),
                 draw(st.one_of(st.none(), quarters(0, 4))))
                for agv in ("C", "D")[: draw(st.integers(1, 2))]]
    spots = [op[2] for op in standing]
    through = st.tuples(st.just("plan"), st.sampled_from(AGVS), free,
                        st.one_of(st.sampled_from(spots), free), quarters(0, 12), HEADINGS,
                        st.sampled_from([True, True, False]),
                        st.sampled_from([False] * 4 + [True]), st.just("sipp"),
                        st.just("exact"))
    ops = draw(st.lists(st.one_of(through, through, operations(spec)), min_size=1,
                        max_size=12))
    return spec, draw(st.sampled_from(sorted(PROFILES))), [*standing, *ops]


@settings(max_examples=120, **COMMON)  # type: ignore[arg-type]
@given(scenario=make_way_scenarios(), mode=st.sampled_from(["timetable", "confirmed"]),
       depth=st.sampled_from([1, 2, 3]))
def test_operation_sequences_with_idle_agvs_making_way(
    scenario: tuple[MapSpec, str, list[tuple[Any, ...]]], mode: str, depth: int,
) -> None:
    """The same sequences on a map whose idle AGVs (all movable) make way: the make-way
    routes and the requests planned with them keep the table conflict-free, a failed
    request moves nobody, and a dry run commits nothing."""
    spec, profile, ops = scenario
    note(repr((scenario, mode, depth)))
    vehicle = PROFILES[profile]
    fl = Fleet("test", spec.build(), vehicle, HeuristicCache(),
               execution=ExecutionModel.build(mode, vehicle),
               make_way=MakeWayPolicy("make_way", depth=depth))
    moved = run_sequence(fl, ops)
    STATS[f"make-way routes ({mode})"] += moved


def run_sequence(fl: Fleet, ops: list[tuple[Any, ...]]) -> int:
    """Apply the operations, checking the table after each; the make-way routes planned."""
    graph, prof = plain_map(fl.map), plain_profile(fl.profile)
    moved = 0
    for i, op in enumerate(ops):
        before = snapshot(fl)
        try:
            routes = apply(fl, op)
        except CoreError as e:
            STATS[f"failed {op[0]} ({type(e).__name__})"] += 1
            assert snapshot(fl) == before, f"op {i} {op} failed ({e}) but changed the table"
        else:
            STATS[f"ok {op[0]}"] += 1
            moved += sum(1 for r in routes if r.reason == "make_way")
            for route in routes:
                assert check_route_kinematics(graph, prof, plain_route(fl.map, route)) == []
            if routes and op[7]:  # dry run
                assert snapshot(fl) == before, f"op {i} {op}: a dry run changed the table"
        conflicts = [c for c in table_conflicts(fl) if not _stale_lane(fl, c)]
        assert conflicts == [], f"after op {i} {op}: {conflicts}"
    STATS["operation sequences"] += 1
    return moved


def _stale_lane(fl: Fleet, conflict: str) -> bool:
    """A lane conflict of a closure with a traversal its route will not drive: the route
    is blocked before it by that very closure (open-ended), so it is not released there
    and its lane window keeps the times it had (stuck routes leave the way: issue 23)."""
    if not conflict.startswith("head-on") and not conflict.startswith("overtaking"):
        return False
    holders = [h for h in fl.routes if f"holder='{h}'" in conflict]
    return any(fl.routes[h].blocked is not None and "direction=0" in conflict
               and fl.routes[h].released_until <= (fl.routes[h].blocked_from or 0)
               for h in holders)


# ------------------------------------------------------------------ heuristic cache


def test_heuristic_cache_survives_a_reused_map_id() -> None:
    def arrival(wmap: WarehouseMap, cache: HeuristicCache) -> float:
        return fleet(wmap, PAPER_PROFILE, cache).plan(
            "X", 4, 1, 0.0, "E", dry_run=True).arrival_time

    b_map = grid_map(3, 3, one_way_arcs=[(4, 5)])
    # 4 → 1: rotate E → N (1 s), one arc stopped → stopped (1.5 s).
    assert arrival(b_map, HeuristicCache()) == 2.5
    cache = HeuristicCache()
    for _ in range(1000):
        a = grid_map(3, 3, one_way_arcs=[(1, 2)])
        freed = id(a)
        # Map a's table for target 1.
        cache.get(a, PAPER_PROFILE, "exact", a.index(1), PlanningEngine.default())
        del a  # freed at once (refcount): its id may be handed out again
        b = copy.copy(b_map)  # another map object with b_map's layout
        if id(b) == freed:
            assert arrival(b, cache) == 2.5  # got 6.5: map a's table, warm
            return
        del b
    pytest.skip("no map id was reused in 1000 tries")
