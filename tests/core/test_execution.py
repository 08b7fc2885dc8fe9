"""Execution: release, reports, delays and re-timing (planning-model.md §4, §7;
api-contract.md "Execution").

AGVs are driven by the event simulation of tests/support/execution.py (which imports
nothing from ``app``), wired to a core ``Fleet`` by :class:`Driver`. What they really did
is checked by the independent checker (tests/support/checker.py, clearance 0.5); after every
report and delay the driver checks the fleet's table and timetables.

1. The four corners of §7: on a ``timetable`` map the planner commits all four and their
   passing order is a cycle of waits: driven by the contract's release rule, nobody can
   move. On a ``confirmed`` map the planner does not commit that cycle; once one AGV steps
   aside the others wait for it in turn and all arrive.
2. Random fleets (2–5 AGVs registered where they stand, random starts and goals, 3×3 to
   6×6 grids of tests.support.properties.map_specs, unit and LoRR profiles) on confirmed maps,
   driven eagerly through random delays, unannounced hesitations (late reports), a
   breakdown that ends, direct holds (placed before or after the routes; pending ones wait
   and move) and next routes from where an AGV parks (lifelong): no conflict in what they
   did, nobody inside a hold, every AGV arrives, and after every
   report and delay the windows of different holders are disjoint, reported times and
   paths stay, the rest of every timetable is drivable and no two windows at a node
   change their order.
3. The same on timetable maps, by the core's release and by the contract's.
4. AGVs that keep exactly to their timetables never wait for a release and arrive on time.
5. Re-timing equals a reference propagation written apart from the service
   (tests.support.execution.reference_retime), after every report and delay of such runs.
6. Minimal repros of the bugs found.

Four bugs these tests found in app/ are fixed, and section 6 keeps their minimal
repros: the passing order was taken from the windows' current starts (a long delay moved a
window past the next one, which was not pushed: now each window keeps the place in the
order it took when added); timetable maps kept a release that a new window placed before
it had made untrue (now computed afresh there); the step where a blocked route waits
was not made a stop; a report left the past timetable undrivable (now set back from the
reported arrival: execution.backfill).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from app.core import (
    CoreError,
    Fleet,
    HeuristicCache,
    LaneWindow,
    NodeWindow,
    NoRoute,
    VehicleProfile,
    WarehouseMap,
)
from app.core import grid_map as core_grid_map
from app.core.execution import ExecutionModel
from app.core.journal import NO_JOURNAL, Journal
from tests.support.checker import (
    as_map,
    check_remaining_kinematics,
    check_route_kinematics,
    find_conflicts,
    overlaps,
)
from tests.support.core_helpers import UNIT_PROFILE, plain_map, plain_profile, plain_route
from tests.support.execution import (
    Disruptions,
    Execution,
    RefRoute,
    RouteView,
    drive,
    executed_routes,
    reference_retime,
)
from tests.support.properties import MapSpec, map_specs

EPS = 1e-6
INF = math.inf
#: v = 1, instantaneous a and d, 1 s per 90° of rotation: the LoRR competition's model.
LORR_PROFILE = VehicleProfile(speed=1.0, acceleration=None, deceleration=None,
                              rotation_time=1.0, clearance=0.5)
PROFILES = {"unit": UNIT_PROFILE, "lorr": LORR_PROFILE}

#: What the property tests saw (``python -c`` can print it after calling a test).
STATS: Counter[str] = Counter()

EXAMPLES = settings(deadline=None, derandomize=True, max_examples=1000,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])

def exec_fleet(wmap: WarehouseMap, profile: VehicleProfile, mode: str,
               journal: Journal = NO_JOURNAL) -> Fleet:
    return Fleet("exec", wmap, profile, HeuristicCache(),
                 execution=ExecutionModel.build(mode, profile), journal=journal)


# =========================================================================== the driver


class Driver:
    """Wires the simulation to a fleet and checks the fleet after every report and delay:

    * node windows of different holders are disjoint (blocked ones aside);
    * reported arrival times and every route's path stay as they were;
    * the rest of every timetable (from its last reported step, up to where it is blocked)
      is drivable;
    * no two windows at a node change their order (blocked ones aside);
    * with ``reference``: every route's times equal ``reference_retime``'s.

    ``strict_release``: release by the contract's rule computed here from the table (a
    step is released only when no window of another holder before its own at its node is
    still held), on top of the fleet's own ``released_until``. ``legs``: further goals per
    AGV, planned when it reports its goal."""

    def __init__(self, fl: Fleet, strict_release: bool = False, reference: bool = False,
                 legs: dict[str, list[Any]] | None = None, check: bool = True) -> None:
        self.fl = fl
        self.graph = as_map(plain_map(fl.map))
        self.profile = plain_profile(fl.profile)
        self.strict_release = strict_release
        self.reference = reference
        self.check = check
        self.legs = {a: list(g) for a, g in (legs or {}).items()}
        self.paths = {a: [s.node for s in r.steps] for a, r in fl.routes.items()}
        self.reported: dict[str, dict[int, float]] = {a: {} for a in fl.routes}
        self.delays: dict[str, tuple[int, float]] = {}
        #: The passing order at each node (window ids) and on each lane, as the test keeps
        #: it: fixed when a window is committed, by its start then; never changed after.
        self.order: dict[int, list[str]] = {}
        self.lane_order: dict[int, list[str]] = {}
        self._track(new=True)
        self.log: list[str] = []
        self.lates: list[float] = []
        self.retimed = 0

    # -- FleetPort ----------------------------------------------------------------------
    def heartbeat(self, after: float) -> float | None:
        ends = [w.end for w in self.fl.table.node_windows()
                if w.kind == "hold" and self.fl.map_time + EPS < w.end < INF]
        if not ends:
            return None
        # Now, or a little after the next hold's end, so that it lies behind the clock.
        t = max(after, min(ends) + 0.25)
        self.log.append(f"clock {t:g}")
        STATS["heartbeats"] += 1
        self.fl.advance_clock(t)
        self._check()
        return t

    def route(self, agv: str) -> RouteView:
        r = self.fl.routes[agv]
        released = r.released_until
        if self.strict_release:
            released = min(released, self._contract_release(agv))
        return RouteView(plain_route(self.fl.map, r)["steps"], released, r.reported,
                         r.start_heading)

    def report(self, agv: str, node: Any, time: float, step: int) -> None:
        self.log.append(f"report {agv} step {step} node {node} at {time:g}")
        before = self._reference_input() if self.reference else None
        if time < self.fl.routes[agv].steps[step].atime - EPS:
            STATS["early reports"] += 1
        result = self.fl.report(agv, node, time=time, step=step)
        self.lates.append(result.late)
        self.retimed += bool(result.retimed)
        self.reported[agv][step] = time
        if agv in self.delays and step > self.delays[agv][0]:
            del self.delays[agv]
        if before is not None:
            routes, nodes, lanes = before
            routes[agv].since = routes[agv].reported
            routes[agv].reported, routes[agv].reported_time = step, time
            if step > (routes[agv].delay or (step, 0.0))[0]:
                routes[agv].delay = None
            self._compare(routes, nodes, lanes)
        self._check()

    def delay(self, agv: str, node: Any, until: float | None) -> None:
        self.log.append(f"delay {agv} at {node} until {until}")
        STATS["breakdowns" if until is None else "delays"] += 1
        before = self._reference_input() if self.reference else None
        self.fl.delay(agv, node, until)
        k = self.fl.routes[agv].reported
        self.delays[agv] = (k, INF if until is None else until)
        if before is not None:
            routes, nodes, lanes = before
            routes[agv].delay = self.delays[agv]
            self._compare(routes, nodes, lanes)
        self._check()

    def goal_reached(self, agv: str, node: Any, time: float) -> bool:
        goals = self.legs.get(agv)
        if not goals:
            return False
        goal = goals.pop(0)
        try:
            route = self.fl.plan(agv, node, goal, time, None)
        except CoreError as exc:  # it stays parked where it is
            self.log.append(f"next route {agv} to {goal} refused: {exc}")
            STATS["next routes refused"] += 1
            return False
        STATS["next routes"] += 1
        self.log.append(f"next route {agv}: {[s.node for s in route.steps]}")
        self.paths[agv] = [s.node for s in route.steps]
        self.reported[agv] = {}
        self.delays.pop(agv, None)
        self._track(new=True)
        return True

    # -- release by the contract, computed here ----------------------------------------------
    def _contract_release(self, agv: str) -> int:
        """The last step k such that no step up to k has a window of another holder still
        held before its own in the passing order at its node (passed route windows leave
        the table; holds and idle windows do not occur here)."""
        r = self.fl.routes[agv]
        table = self.fl.table
        own = {w.step: w for w in table.node_windows(holder=agv) if w.kind == "route"}
        for k in range(r.reported + 1, len(r.steps)):
            w = own.get(k)
            if w is None:
                continue
            ids = self.order[w.node]
            before = ids[:ids.index(w.id)]
            if any((o := table.get(i)) is not None and o.holder != agv for i in before):
                return k - 1
        return len(r.steps) - 1

    # -- checks -------------------------------------------------------------------------
    def _track(self, new: bool) -> None:
        """Drop the windows no longer held from the passing orders; with `new`, place the
        windows not seen before (a route just committed) by their start."""
        table = self.fl.table
        for orders, windows in ((self.order, list(table.node_windows())),
                                (self.lane_order, list(table.lane_windows()))):
            held = {w.id: w for w in windows}
            for ids in orders.values():
                ids[:] = [i for i in ids if i in held]
            known = {i for ids in orders.values() for i in ids}
            fresh = [w for w in windows if w.id not in known]
            if fresh and not new:
                self._fail(f"windows appeared: {fresh}")
            for w in sorted(fresh, key=lambda w: (w.start, w.id)):
                where = w.node if isinstance(w, NodeWindow) else w.lane
                ids = orders.setdefault(where, [])
                pos = len(ids)
                while pos and held[ids[pos - 1]].start > w.start + EPS:
                    pos -= 1
                ids.insert(pos, w.id)

    def _fail(self, what: str) -> None:
        raise AssertionError(f"{what}\nafter: {self.log[-1]}\nlog: {self.log}")

    def _check(self) -> None:
        if not self.check:
            return
        fl, ids = self.fl, self.fl.map.node_ids
        windows = [w for w in fl.table.node_windows() if not w.blocked]
        for i, w in enumerate(windows):
            for o in windows[i + 1:]:
                if w.node == o.node and w.holder != o.holder and overlaps(
                        w.start, w.end, o.start, o.end):
                    self._fail(f"windows overlap at node {ids[w.node]}: {w.holder} "
                               f"[{w.start}, {w.end}] and {o.holder} [{o.start}, {o.end}]")
        for agv, r in fl.routes.items():
            if [s.node for s in r.steps] != self.paths[agv]:
                self._fail(f"{agv}'s path changed")
            for k, t in self.reported[agv].items():
                if abs(r.steps[k].atime - t) > EPS:
                    self._fail(f"{agv}'s reported arrival at step {k} ({t}) moved to "
                               f"{r.steps[k].atime}")
            problems = check_remaining_kinematics(self.graph, self.profile,
                                                  plain_route(fl.map, r), r.reported,
                                                  r.blocked_from)
            if problems:
                self._fail(f"{agv}'s timetable is not drivable: {problems}")
        self._track(new=False)
        for node, order in self.order.items():
            windows = [w for i in order if not (w := self._node_window(i)).blocked]
            starts = [w.start for w in windows]
            if starts != sorted(starts):
                self._fail(f"the order at node {fl.map.node_ids[node]} changed: "
                           f"{[(w.holder, w.step, w.start) for w in windows]}")
        STATS["checks"] += 1

    def _node_window(self, window_id: str) -> NodeWindow:
        w = self.fl.table.get(window_id)
        assert isinstance(w, NodeWindow)
        return w

    # -- the reference ------------------------------------------------------------------
    def _reference_input(self) -> tuple[dict[str, RefRoute], dict[Any, list[tuple[str, int]]],
                                        dict[frozenset[Any], list[tuple[str, int]]]]:
        fl, ids = self.fl, self.fl.map.node_ids
        routes = {a: RefRoute(a, plain_route(fl.map, r)["steps"], r.reported,
                              r.steps[r.reported].atime, r.start_heading,
                              self.delays.get(a))
                  for a, r in fl.routes.items()}
        nodes: dict[Any, list[tuple[str, int]]] = {}
        for node, node_ids in self.order.items():
            for i in node_ids:
                w = self._node_window(i)
                assert w.kind == "route" and w.step is not None, w
                nodes.setdefault(ids[node], []).append((w.holder, w.step))
        lanes: dict[frozenset[Any], list[tuple[str, int]]] = {}
        for lane_ids in self.lane_order.values():
            for i in lane_ids:
                lw = fl.table.get(i)
                assert isinstance(lw, LaneWindow)
                arc = fl.map.arcs[lw.arc]
                lanes.setdefault(frozenset((ids[arc.tail], ids[arc.head])), []).append(
                    (lw.holder, lw.step))
        return routes, nodes, lanes

    def _compare(self, routes: dict[str, RefRoute], nodes: dict[Any, list[tuple[str, int]]],
                 lanes: dict[frozenset[Any], list[tuple[str, int]]]) -> None:
        fl = self.fl
        ref = reference_retime(self.graph, self.profile, fl.execution.mode,
                               list(routes.values()), nodes, lanes, fl.execution.length)
        for agv, r in fl.routes.items():
            blocked = ref.blocked_from(agv)
            if r.blocked_from != blocked:
                self._fail(f"{agv} blocked from {r.blocked_from}, the reference says {blocked}")
            for k, s in enumerate(r.steps):
                if blocked is not None and k > blocked:
                    break
                a, d = ref.atimes[agv][k], ref.dtimes[agv][k]
                if d is not None and d > a + EPS and k != blocked and not s.tnode:
                    self._fail(f"{agv} waits at step {k} but passes it at speed")
                if abs(s.atime - a) > EPS or (k != blocked and (
                        (s.dtime is None) != (d is None)
                        or (s.dtime is not None and d is not None and abs(s.dtime - d) > EPS))):
                    self._fail(
                        f"{agv} step {k}: core ({s.atime}, {s.dtime}), reference ({a}, {d})\n"
                        f"core: {[(x.atime, x.dtime) for x in r.steps]}\n"
                        f"reference: {list(zip(ref.atimes[agv], ref.dtimes[agv], strict=True))}")
        STATS["reference compared"] += 1


# =========================================================================== helpers


def conflicts(fl: Fleet, execution: Execution, clearance: float = 0.5,
              standing: float | None = None) -> list[str]:
    """Conflicts among the executed trajectories (and problems with their kinematics).
    ``standing``: since when every AGV stood at its first start (None: from its start)."""
    graph = plain_map(fl.map)
    prof = {**plain_profile(fl.profile), "clearance": clearance}
    routes = executed_routes(
        execution, None if standing is None else dict.fromkeys(execution.legs, standing))
    out = find_conflicts(graph, prof, routes)
    for r in routes:
        out += check_route_kinematics(graph, plain_profile(fl.profile), r)
    return out


def steps_of(fl: Fleet, agv: str) -> list[tuple[Any, float, float | None]]:
    return [(fl.map.node_ids[s.node], s.atime, s.dtime) for s in fl.routes[agv].steps]


# ======================================================================= 1. four corners

#: A 2×2 square in the middle of a 4×4 grid, clockwise on the map: 6 → 7 → 11 → 10 → 6.
CORNERS = [6, 7, 11, 10]
AGVS = ["A0", "A1", "A2", "A3"]


def four_corners(mode: str) -> tuple[Fleet, list[str], dict[str, CoreError]]:
    """Each AGV at a corner planned to the next one at t = 0, in order."""
    fl = exec_fleet(core_grid_map(4, 4), UNIT_PROFILE, mode)
    planned, refused = [], {}
    for i, agv in enumerate(AGVS):
        try:
            fl.plan(agv, CORNERS[i], CORNERS[(i + 1) % 4], 0.0, None)
            planned.append(agv)
        except CoreError as exc:
            refused[agv] = exc
    return fl, planned, refused


def waits_under_confirmation(fl: Fleet) -> dict[str, set[str]]:
    """Who waits for whom before its next step under positive confirmation: the holders
    of windows ordered before its own at its next step's node, still held."""
    out: dict[str, set[str]] = {}
    for agv, r in fl.routes.items():
        k = r.reported + 1
        if k >= len(r.steps):
            continue
        own = next(w for w in fl.table.node_windows(holder=agv) if w.step == k)
        out[agv] = {o.holder for o in fl.table.node_windows(node=own.node)
                    if o.holder != agv and o.start < own.start - EPS}
    return out


def test_four_corners_deadlock_on_a_timetable_map() -> None:
    fl, planned, refused = four_corners("timetable")
    assert planned == AGVS and not refused
    # Each one's goal window touches the start window of the AGV standing there.
    for i, agv in enumerate(AGVS):
        there = fl.map.index(CORNERS[(i + 1) % 4])
        spans = sorted((w.start, w.end, w.holder) for w in fl.table.node_windows(node=there))
        assert spans == [(0.0, 0.5, AGVS[(i + 1) % 4]), (0.5, INF, agv)]
    # The passing order is a cycle: A0 waits for A1, A1 for A2, A2 for A3, A3 for A0.
    waits = waits_under_confirmation(fl)
    assert waits == {agv: {AGVS[(i + 1) % 4]} for i, agv in enumerate(AGVS)}
    # Driven eagerly by the contract's release, nobody can move.
    driver = Driver(fl, strict_release=True)
    run = drive(driver, plain_map(fl.map), plain_profile(UNIT_PROFILE), AGVS)
    assert run.deadlocked and sorted(run.stuck) == AGVS
    assert all(legs[0][-1].leave is None and len(legs[0]) == 1 for legs in run.legs.values())
    assert all(r.reported == 0 for r in fl.routes.values())


def test_four_corners_timetable_release_follows_the_order() -> None:
    """api-contract.md "Release": step k is released only when every window ordered before
    the route's own at its node is passed. After the four commits, each one's next step
    has the next AGV's unpassed start window before it, so nobody is released beyond its
    start (or the later routes are refused: "nothing new may be placed before" a released
    step). A0, A1 and A2 are released to their goals at their own commits; on this
    timetable map that release is taken back when the next AGV's start window is put
    before them (a confirmed map would refuse that window instead)."""
    fl, planned, _ = four_corners("timetable")
    assert planned == AGVS
    assert {a: r.released_until for a, r in fl.routes.items()} == dict.fromkeys(AGVS, 0)


def test_four_corners_on_a_confirmed_map() -> None:
    # Planned as on the timetable map, the cycle is not committed: the first AGV commits
    # to its goal from t = 0, where the next one stands, so that one is refused.
    fl, planned, refused = four_corners("confirmed")
    assert planned != AGVS and refused
    assert all(isinstance(e, NoRoute) for e in refused.values())
    # With the AGVs registered where they stand, no route to the next corner exists (each
    # goal is held with no end) ...
    fl = exec_fleet(core_grid_map(4, 4), UNIT_PROFILE, "confirmed")
    for agv, node in zip(AGVS, CORNERS, strict=True):
        fl.set_idle(agv, node, None, 0.0)
    for i, agv in enumerate(AGVS):
        with pytest.raises(NoRoute):
            fl.plan(agv, CORNERS[i], CORNERS[(i + 1) % 4], 0.0, None)
    # ... until one steps aside: A1 goes to 8, then A0, A3 and A2 follow one another,
    # each waiting at its start until the one ahead has confirmed leaving its goal; A1
    # goes on to 11 once it is at 8.
    fl.plan("A1", 7, 8, 0.0, None)
    for agv, start, goal in [("A0", 6, 7), ("A3", 10, 6), ("A2", 11, 10)]:
        fl.plan(agv, start, goal, 0.0, None)
    assert steps_of(fl, "A0") == [(6, 0.0, 1.0), (7, 2.0, None)]
    assert steps_of(fl, "A3") == [(10, 0.0, 2.0), (6, 3.0, None)]
    assert steps_of(fl, "A2") == [(11, 0.0, 3.0), (10, 4.0, None)]
    driver = Driver(fl, legs={"A1": [11]})
    run = drive(driver, plain_map(fl.map), plain_profile(UNIT_PROFILE), AGVS)
    assert not run.deadlocked and all(run.arrived.values())
    assert conflicts(fl, run, standing=0.0) == []
    assert {a: fl.map.node_ids[r.goal] for a, r in fl.routes.items()} == {
        "A0": 7, "A1": 11, "A2": 10, "A3": 6}
    # Eager: each leaves its start the moment the report that releases it comes.
    leaves = {a: run.legs[a][0][0].leave for a in AGVS}
    assert leaves == {"A1": 0.0, "A0": 1.0, "A3": 2.0, "A2": 3.0}
    assert [v.node for v in run.legs["A1"][1]][-1] == 11
    assert run.legs["A1"][1][-1].arrive >= 5.0  # 11 is A2's until it reports 10 at 4


# ===================================================================== 2. random fleets


@dataclass(frozen=True)
class Case:
    spec: MapSpec
    profile: str
    requests: tuple[tuple[int, int, float], ...]
    """(start, goal, start_time) per AGV, planned in this order."""
    delays: tuple[tuple[int, int, float], ...]
    """(AGV, step, seconds): announced stops (AGV and step taken modulo)."""
    hesitations: tuple[tuple[int, int, float], ...]
    """(AGV, step, seconds): unannounced extra stops, so later reports come late."""
    breakdown: tuple[int, int, float] | None
    holds: tuple[tuple[int, float, float, bool], ...] = ()
    """(node, start, length, first): direct holds placed before the routes are planned
    (first) or after them, where they fit."""
    legs: tuple[tuple[int, int], ...] = ()
    """(AGV, goal): a next route, asked for when the AGV reports its goal (lifelong)."""


@st.composite
def cases(draw: st.DrawFn, longest: float, holds: bool = False,
          lifelong: bool = False) -> Case:
    spec = draw(map_specs(min_side=3, max_side=6))
    free = spec.free
    n = min(draw(st.sampled_from([2, 3, 3, 4, 4, 5, 5, 5])), len(free) // 2)
    nodes = draw(st.lists(st.sampled_from(free), min_size=2 * n, max_size=2 * n,
                          unique=True)) if n else []
    times = draw(st.lists(st.sampled_from([0.0, 0.0, 0.0, 0.5, 1.0, 2.0]),
                          min_size=n, max_size=n))
    seconds = st.integers(1, round(longest / 0.25)).map(lambda k: k * 0.25)
    stop = st.tuples(st.integers(0, 4), st.integers(0, 12), seconds)
    return Case(
        spec, draw(st.sampled_from(sorted(PROFILES))),
        tuple(zip(nodes[:n], nodes[n:], times, strict=True)),
        tuple(draw(st.lists(stop, max_size=4))),
        tuple(draw(st.lists(stop, max_size=3))),
        draw(st.none() | stop),
        tuple(draw(st.lists(st.tuples(st.sampled_from(free), st.sampled_from(
            [0.0, 1.0, 2.0, 3.0, 4.5, 6.0]), st.sampled_from([1.0, 2.5]), st.booleans()),
            max_size=3)))
        if holds else (),
        tuple(draw(st.lists(st.tuples(st.integers(0, 4), st.sampled_from(free)), max_size=4)))
        if lifelong else (),
    )


def build(case: Case, mode: str, journal: Journal = NO_JOURNAL
          ) -> tuple[Fleet, list[str], Disruptions]:
    """Register every AGV standing at its start (all along), plan the case's routes in
    order (an AGV the planner refuses leaves the floor) and map the disruptions onto the
    steps the routes have (never the goal)."""
    profile = PROFILES[case.profile]
    fl = exec_fleet(case.spec.build(), profile, mode, journal)
    for i, (start, _, _) in enumerate(case.requests):
        fl.set_idle(f"V{i}", start)
    place_holds(fl, [h for h in case.holds if h[3]])
    agvs: list[str] = []
    for i, (start, goal, t) in enumerate(case.requests):
        try:
            fl.plan(f"V{i}", start, goal, t, None)
            agvs.append(f"V{i}")
        except CoreError:
            STATS["refused"] += 1
    for i in range(len(case.requests)):
        if f"V{i}" not in agvs:
            fl.remove_agv(f"V{i}")
    place_holds(fl, [h for h in case.holds if not h[3]])
    plan = Disruptions()
    if agvs:
        def key(stop: tuple[int, int, float]) -> tuple[str, int, int]:
            agv = agvs[stop[0] % len(agvs)]
            return agv, 0, stop[1] % (len(fl.routes[agv].steps) - 1)

        plan.delays = {key(s): s[2] for s in case.delays}
        plan.hesitations = {key(s): s[2] for s in case.hesitations}
        if case.breakdown is not None:
            plan.breakdowns = {key(case.breakdown): case.breakdown[2]}
            plan.delays.pop(key(case.breakdown), None)
    STATS["AGVs"] += len(agvs)
    return fl, agvs, plan


def place_holds(fl: Fleet, holds: list[tuple[int, float, float, bool]]) -> None:
    """Holds before the routes: they plan around them (and wait for their end); after
    them: one that falls behind a route's window there is pending until it is passed."""
    for node, start, length, _ in holds:
        try:
            hold = fl.add_hold("crew", node, start, start + length)
            STATS["holds pending" if fl.hold_waits(hold) else "holds"] += 1
        except CoreError:
            STATS["holds refused"] += 1


def eager_run(case: Case, mode: str, reference: bool = False,
              strict_release: bool = False, journal: Journal = NO_JOURNAL
              ) -> tuple[Fleet, Execution]:
    note(f"case: {case!r}")
    fl, agvs, plan = build(case, mode, journal)
    note(f"routes: { {a: steps_of(fl, a) for a in agvs} }")
    note(f"disruptions: {plan}")
    legs: dict[str, list[int]] = {}
    for i, goal in case.legs if agvs else ():
        legs.setdefault(agvs[i % len(agvs)], []).append(goal)
    driver = Driver(fl, reference=reference, strict_release=strict_release, legs=legs)
    run = drive(driver, plain_map(fl.map), plain_profile(fl.profile), agvs, plan)
    note(f"log: {driver.log}")
    STATS["fleet calls"] += run.calls
    STATS["late reports"] += sum(1 for x in driver.lates if x > EPS)
    STATS["retimings"] += driver.retimed
    STATS["release waits"] += len(run.release_waits)
    return fl, run


def assert_safe_and_arrived(fl: Fleet, run: Execution, clearance: float = 0.5) -> None:
    assert not run.deadlocked, f"stuck: {run.stuck}"
    assert all(run.arrived.values())
    assert conflicts(fl, run, clearance, standing=-INF) == []
    assert on_holds(fl, run, clearance) == []


def on_holds(fl: Fleet, run: Execution, clearance: float) -> list[str]:
    """Executed presence at a node inside a direct hold's final span (where it was in
    force, after any moves while pending): ``[arrive − c, leave + c]`` of every visit
    against the hold's ``[start, end]`` exactly (it has no clearance of its own)."""
    out = []
    for w in fl.table.node_windows():
        if w.kind != "hold":
            continue
        node = fl.map.node_ids[w.node]
        for agv, legs in run.legs.items():
            for leg in legs:
                for v in leg:
                    leave = INF if v.leave is None else v.leave
                    if v.node == node and overlaps(v.arrive - clearance, leave + clearance,
                                                   w.start, w.end):
                        out.append(f"{agv} at {node} over [{v.arrive:g}, {leave:g}] meets "
                                   f"hold [{w.start:g}, {w.end:g}]")
    return out


@EXAMPLES
@given(cases(longest=0.75))
def test_eager_fleets_on_confirmed_maps(case: Case) -> None:
    """Disruptions up to 0.75 s, shorter than any confirmed window on these maps (≥ 1 s)."""
    fl, run = eager_run(case, "confirmed")
    assert_safe_and_arrived(fl, run)


@EXAMPLES
@given(cases(longest=6.0))
def test_eager_fleets_on_confirmed_maps_long_disruptions(case: Case) -> None:
    """Delays and hesitations up to 6 s: windows move past the next ones at their nodes,
    which must be pushed on, keeping the order."""
    fl, run = eager_run(case, "confirmed")
    assert_safe_and_arrived(fl, run)


@EXAMPLES
@given(cases(longest=6.0, holds=True, lifelong=True))
def test_eager_fleets_with_holds_and_next_routes_on_confirmed_maps(case: Case) -> None:
    """With direct holds placed before or after the routes: a hold that falls behind a
    route's window waits for it (pending, moved along when it is late) and the routes
    after a hold wait for its end on the map's clock, which only heartbeats move once
    nobody reports. AGVs that reach their goal may get a next route from there (lifelong);
    one the planner refuses stays parked."""
    fl, run = eager_run(case, "confirmed")
    assert_safe_and_arrived(fl, run)


@EXAMPLES
@given(cases(longest=0.75, holds=True, lifelong=True))
def test_eager_fleets_on_timetable_maps(case: Case) -> None:
    """The guarantee is promised on confirmed maps only, but release is computed on
    timetable maps too, and an AGV that keeps to it is one report behind the one before
    it, which §4's windows make enough (clearance 0.5). (A timetable map may place a new
    route before a released step, e.g. V0 1 → 2 released at its commit and V1 planned from
    2 after it: V0's release then shrinks back until V1 has left 2.)"""
    fl, run = eager_run(case, "timetable")
    assert conflicts(fl, run, 0.5, standing=-INF) == []
    assert on_holds(fl, run, 0.5) == []


@EXAMPLES
@given(cases(longest=0.75))
def test_eager_fleets_on_timetable_maps_by_the_contracts_release(case: Case) -> None:
    """As above, released by the contract's rule (computed from the passing order) as
    well as the core's ``released_until``: no conflict at clearance 0.5 (deadlocks are
    allowed, as the four corners show)."""
    fl, run = eager_run(case, "timetable", strict_release=True)
    assert conflicts(fl, run, 0.5, standing=-INF) == []


# ================================================================ 4. on the timetable


@EXAMPLES
@given(cases(longest=0.25))
def test_keeping_to_the_timetable_never_waits_for_a_release(case: Case) -> None:
    """Confirmed maps, no disruptions: every AGV leaves each node at its planned dtime and
    reports at each planned atime; its next step is always released by then."""
    fl, agvs, _ = build(case, "confirmed")
    planned = {a: [(s.atime, s.dtime) for s in fl.routes[a].steps] for a in agvs}
    driver = Driver(fl)
    run = drive(driver, plain_map(fl.map), plain_profile(fl.profile), agvs, mode="timetable")
    assert not run.deadlocked
    assert run.release_waits == []
    assert driver.retimed == 0 and all(x == 0.0 for x in driver.lates)
    for a in agvs:
        assert [(s.atime, s.dtime) for s in fl.routes[a].steps] == planned[a]
        assert [v.arrive for v in run.legs[a][0]] == [t for t, _ in planned[a]]
    assert conflicts(fl, run, standing=-INF) == []


# ============================================================== 5. the reference


@EXAMPLES
@given(cases(longest=0.75))
def test_retiming_equals_the_reference_propagation(case: Case) -> None:
    """After every report (early, on time, late) and every delay and breakdown of an eager
    run on a confirmed map, every route's times equal reference_retime's."""
    _fl, run = eager_run(case, "confirmed", reference=True)
    assert not run.deadlocked


@EXAMPLES
@given(cases(longest=0.75))
def test_retiming_equals_the_reference_propagation_on_timetable_maps(case: Case) -> None:
    """The same on timetable maps (lanes ordered too), released by the contract's rule;
    deadlocks allowed."""
    eager_run(case, "timetable", reference=True, strict_release=True)


@EXAMPLES
@given(cases(longest=6.0))
def test_retiming_equals_the_reference_propagation_long_disruptions(case: Case) -> None:
    _fl, run = eager_run(case, "confirmed", reference=True)
    assert not run.deadlocked


# ================================================ 6. minimal repros of the bugs fixed


def _leader_and_follower() -> Fleet:
    """X: 1 → 2 → 3 passes 2 at t = 1; Y: 5 → 2 parks at 2 once X has confirmed leaving
    it (X at 3, t = 2). 3×3 grid, unit profile, confirmed."""
    fl = exec_fleet(core_grid_map(3, 3), UNIT_PROFILE, "confirmed")
    fl.plan("X", 1, 3, 0.0, None)
    fl.plan("Y", 5, 2, 0.0, None)
    assert steps_of(fl, "X") == [(1, 0.0, 0.0), (2, 1.0, 1.0), (3, 2.0, None)]
    assert steps_of(fl, "Y") == [(5, 0.0, 2.0), (2, 3.0, None)]
    return fl


def windows_at(fl: Fleet, node: Any) -> list[tuple[str, float, float]]:
    return sorted((w.holder, w.start, w.end)
                  for w in fl.table.node_windows(node=fl.map.index(node)))


def test_a_long_delay_keeps_the_order() -> None:
    fl = _leader_and_follower()
    fl.delay("X", None, 5.0)  # X cannot leave its start before t = 5
    assert steps_of(fl, "X") == [(1, 0.0, 5.0), (2, 6.0, 6.0), (3, 7.0, None)]
    # Y must still come after X at node 2: it waits at 5 until X is at 3 (t = 7). The
    # core leaves Y as it was, holding 2 on [2, ∞] over X's [5, 7], and releases it.
    assert windows_at(fl, 2) == [("X", 5.0, 7.0), ("Y", 7.0, INF)]
    assert steps_of(fl, "Y") == [(5, 0.0, 7.0), (2, 8.0, None)]
    assert fl.routes["Y"].released_until == 0


def test_a_short_delay_keeps_the_order() -> None:
    fl = _leader_and_follower()
    fl.delay("X", None, 0.75)
    assert steps_of(fl, "X") == [(1, 0.0, 0.75), (2, 1.75, 1.75), (3, 2.75, None)]
    assert steps_of(fl, "Y") == [(5, 0.0, 2.75), (2, 3.75, None)]


def _corridor_with_a_breakdown() -> Fleet:
    """2×5 grid without the arc 8–9 (unit profile, confirmed): X 9 → 4 → 3 → 8 from t = 1;
    Y 1 → 2 → 3 → 4 → 5 waits at 1 until 3 so as to pass 3 and 4 after X. A hold on 2
    over [0, 2.5] keeps Y from being released; X breaks down at its start, so Y is blocked
    behind X's windows at 3 (waiting at 2); the hold goes and Y is released to 2."""
    fl = exec_fleet(core_grid_map(2, 5, blocked_arcs=[(8, 9)]), UNIT_PROFILE, "confirmed")
    fl.set_idle("X", 9)
    fl.set_idle("Y", 1)
    fl.plan("X", 9, 8, 1.0, None)
    hold = fl.add_hold("H", 2, 0.0, 2.5)
    fl.plan("Y", 1, 5, 0.0, None)
    assert steps_of(fl, "X") == [(9, 1.0, 1.0), (4, 2.0, 2.0), (3, 3.0, 3.0), (8, 4.0, None)]
    assert steps_of(fl, "Y") == [(1, 0.0, 3.0), (2, 4.0, 4.0), (3, 5.0, 5.0), (4, 6.0, 6.0),
                                 (5, 7.0, None)]
    fl.delay("X", None, None)
    fl.remove_hold(hold.id)
    y = fl.routes["Y"]
    assert (y.blocked_from, y.released_until) == (1, 1)
    return fl


def test_an_early_report_where_a_blocked_route_waits_keeps_the_order() -> None:
    fl = _corridor_with_a_breakdown()
    fl.report("Y", 2, time=1.0, step=1)  # it left 1 at 0, eagerly: 3 s early
    # Y waits at 2 with no end: a stop there, its window at 3 still after X's (as a
    # pass-through at 1.0, its window at 3 would start at 1.0, before X's at 2).
    assert fl.routes["Y"].steps[1].tnode
    assert [h for h, _, _ in sorted(windows_at(fl, 3), key=lambda w: w[1])] == ["X", "Y"]


def test_an_early_report_where_a_blocked_route_waits_then_the_repair() -> None:
    fl = _corridor_with_a_breakdown()
    fl.report("Y", 2, time=1.0, step=1)
    fl.delay("X", None, 5.0)  # repaired: X leaves 9 at 5
    # X passes 4 and 3 first, then Y (not Y before X at 3, both holding 4 on [5, 7] and
    # released to their goals: a head-on meeting on the lane 3–4). Y left 1 at 0.
    assert windows_at(fl, 4) == [("X", 5.0, 7.0), ("Y", 9.0, 11.0)]
    assert steps_of(fl, "Y") == [(1, 0.0, 0.0), (2, 1.0, 8.0), (3, 9.0, 9.0), (4, 10.0, 10.0),
                                 (5, 11.0, None)]


def _held_up() -> Fleet:
    """Y: 1 → 2 → 3 on a 1×3 corridor (unit profile, confirmed), planned around a hold
    on 2 over [0, 2.5], so it waits at 1 until 2.5; then the hold is removed and Y is
    released at once."""
    fl = exec_fleet(core_grid_map(1, 3), UNIT_PROFILE, "confirmed")
    hold = fl.add_hold("maintenance", 2, 0.0, 2.5)
    fl.plan("Y", 1, 3, 0.0, None)
    assert steps_of(fl, "Y") == [(1, 0.0, 2.5), (2, 3.5, 3.5), (3, 4.5, None)]
    fl.remove_hold(hold.id)
    assert fl.routes["Y"].released_until == 2
    return fl


def test_an_early_report_moves_only_its_own_arrival() -> None:
    fl = _held_up()
    report = fl.report("Y", 2, time=1.0, step=1)  # it left 1 at 0
    assert report.late == 0.0
    # A stop at 2 until its planned departure; nothing else moves.
    assert steps_of(fl, "Y")[1:] == [(2, 1.0, 3.5), (3, 4.5, None)]
    assert fl.routes["Y"].steps[1].tnode


def test_an_early_report_keeps_the_whole_timetable_drivable() -> None:
    fl = _held_up()
    fl.report("Y", 2, time=1.0, step=1)  # it left 1 at 0, not at 2.5
    # Not: left 1 at 2.5 as planned, arrived at 2 at 1.0 (an arc of −1.5 s).
    assert steps_of(fl, "Y")[0] == (1, 0.0, 0.0)
    assert check_route_kinematics(plain_map(fl.map), plain_profile(fl.profile),
                                  plain_route(fl.map, fl.routes["Y"])) == []


def test_a_late_report_keeps_the_whole_timetable_drivable() -> None:
    fl = _leader_and_follower()
    fl.report("X", 2, time=1.0, step=1)
    fl.report("X", 3, time=2.0, step=2)
    fl.report("Y", 2, time=3.5, step=1)  # half a second late: it left 5 at 2.5, not 2
    # Not: left 5 at 2 as planned, arrived at 2 at 3.5 (1.5 s for a 1 s arc).
    assert steps_of(fl, "Y")[0] == (5, 0.0, 2.5)
    assert check_route_kinematics(plain_map(fl.map), plain_profile(fl.profile),
                                  plain_route(fl.map, fl.routes["Y"])) == []


def test_a_pending_hold_comes_into_force_once_with_its_event() -> None:
    """A hold placed behind a route's window at its node is pending until the route has
    confirmed leaving it; then `hold.active`, once."""
    fl = exec_fleet(core_grid_map(1, 3), UNIT_PROFILE, "confirmed")
    fl.plan("Y", 1, 3, 0.0, None)
    hold = fl.add_hold("crew", 2, 5.0, 8.0)
    assert [w.hold_id for w in fl.hold_waits(hold)] == [None]  # Y's window at 2
    fl.report("Y", 2, time=1.0, step=1)
    assert fl.hold_waits(hold) != []
    fl.report("Y", 3, time=2.0, step=2)
    assert fl.hold_waits(hold) == []
    fl.advance_clock(3.0)
    events = [e.type for e in fl.events.since(0) or []]
    assert events.count("hold.active") == 1
    assert events.index("hold.active") > events.index("hold.added")


def test_a_broken_down_agv_is_still_released_by_its_order() -> None:
    """A breakdown (`until: null`) blocks the routes behind the AGV, not the AGV itself:
    its next steps are still released by the passing order, so that it can drive on once
    it recovers (the progress report beyond the node ends the breakdown). It once waited
    for itself for good when its next step was not released yet (the league harness:
    an adapter reports each delayed tick as a breakdown, not knowing how long it lasts)."""
    from app.core import Fleet, grid_map
    from app.core.execution import ExecutionModel
    from tests.support.core_helpers import CACHE, PAPER_PROFILE

    execution = ExecutionModel.build("confirmed", PAPER_PROFILE, None, 1)
    fl = Fleet("t", grid_map(3, 10), PAPER_PROFILE, CACHE, execution=execution)
    fl.plan("B", 3, 23, 0.0, "S")  # down column 3, through node 3 first
    fl.plan("A", 1, 10, 0.0, "E")  # along row 1: waits at 2 for B to leave 3
    fl.report("A", 2, 1.25)
    broken = fl.delay("A", 2, None).route
    assert broken.blocked is not None and broken.released_until == 1
    assert [w.agv_id for w in broken.waiting_for] == ["B"]  # not itself
    fl.report("B", 13, 2.0)
    fl.report("B", 23, 3.0)
    a = fl.route("A")
    assert a.released_until == 2 and a.waiting_for == []
    recovered = fl.report("A", 3, 9.0).route
    assert recovered.blocked is None and recovered.delay is None
    assert recovered.steps[-1].atime < math.inf
