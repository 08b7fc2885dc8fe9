"""An AGV standing at a node always holds it (issue 9; planning-model.md §4, api-contract.md
"Standing AGVs").

A route's start window begins where the AGV's previous window there began (its idle
`since`, all along, or its previous route's goal window), and that previous window goes
when the route is committed. Before the fix, an AGV idle at 37 since 0 and routed 37 → 40
from t = 30 held 37 on [30, 30.5] only: nobody held it on [0, 30) and another AGV was
routed through it while X stood there.

1. The issue's example at the core level, with and without `since`, and a parked AGV that
   gets its next route later; the independent checker (tests/support/checker.py, which is told
   each route's `held_from`) finds no conflict, and `uncovered_presence` no moment an AGV
   stands at a node it does not hold.
2. A property test: random sequences of AGV state changes (idle with and without `since`,
   next routes from where the AGV stands, cancel, progress, removal, holds, other AGVs'
   routes) on small random grids. The test keeps its own model of where each AGV
   physically stands and when (from the operations it applied and the routes' steps), and
   checks after every operation that every such moment is covered by the AGV's own
   windows in the table, that the table has no conflict, and that failed operations leave
   the table unchanged.
3. The example through the API.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import pytest
from fastapi.testclient import TestClient
from hypothesis import given, note, settings
from hypothesis import strategies as st

from app.core import CoreError, Fleet, NoRoute, Route
from tests.support.api import PAPER_VEHICLE
from tests.support.checker import check_route_kinematics, find_conflicts, uncovered_presence
from tests.support.core_helpers import (
    fleet,
    independent_check,
    plain_holders,
    plain_map,
    plain_profile,
)
from tests.support.core_helpers import plain_route as _plain_route
from tests.support.properties import (
    COMMON,
    PROFILES,
    MapSpec,
    map_specs,
    quarters,
    snapshot,
    table_conflicts,
)
from tests.support.properties import fleet as own_cache_fleet

EPS = 1e-6
INF = math.inf
C = 0.5  # clearance of both test profiles

#: What the property test saw (``python -c`` can print it after calling the test).
STATS: Counter[str] = Counter()

Presence = tuple[Any, float, float]
"""``(node id, start, end)``: the AGV physically stands at the node then."""


# ------------------------------------------------------------------------------- helpers


def plain_route(fl: Fleet, route: Route) -> dict[str, Any]:
    """The checker's view of a route, with where its start window begins."""
    return {**_plain_route(fl.map, route), "held_from": route.held_from}


def checker_problems(fl: Fleet, routes: list[Route]) -> list[str]:
    """Kinematics of every route, conflicts among them (start windows from `held_from`) and
    the fleet's idle AGVs and holds, by the independent checker."""
    graph, prof = plain_map(fl.map), plain_profile(fl.profile)
    plain = [plain_route(fl, r) for r in routes]
    problems: list[str] = []
    for r in plain:
        problems += check_route_kinematics(graph, prof, r)
    return problems + find_conflicts(graph, prof, plain, plain_holders(fl))


def held(fl: Fleet) -> list[tuple[str, Any, float, float]]:
    """Every node window of the table as plain data: (holder, node id, start, end)."""
    ids = fl.map.node_ids
    return [(w.holder, ids[w.node], w.start, w.end) for w in fl.table.node_windows()]


def route_presence(fl: Fleet, route: Route, since: float | None, first: int = 0
                   ) -> list[Presence]:
    """Where the AGV stands while it follows `route`, from step `first` on: at its start
    from `since` (None: the start time) until it leaves, at each step from arrival to
    departure (an instant when it passes at speed), at its goal from arrival on."""
    ids = fl.map.node_ids
    last = len(route.steps) - 1
    out: list[Presence] = []
    for i, s in enumerate(route.steps):
        if i < first:
            continue
        begin = (route.start_time if since is None else since) if i == 0 else s.atime
        end = INF if i == last or s.dtime is None else s.dtime
        out.append((ids[s.node], begin, end))
    return out


def uncovered(fl: Fleet, agv: str, presence: list[Presence]) -> list[str]:
    return uncovered_presence([(agv, n, s, e) for n, s, e in presence], held(fl))


def steps_at(fl: Fleet, route: Route, node: Any) -> list[tuple[float, float | None]]:
    index = fl.map.index(node)
    return [(s.atime, s.dtime) for s in route.steps if s.node == index]


# ----------------------------------------------------------------------- issue 9, core


@pytest.mark.parametrize("since", [0.0, None], ids=["since-0", "all-along"])
def test_idle_agv_holds_its_node_until_its_route_leaves(since: float | None) -> None:
    fl = fleet()
    fl.set_idle("X", 37, None, since)
    x = fl.plan("X", 37, 40, 30.0, "E")
    begin = -INF if since is None else since
    assert x.held_from == begin
    # X leaves 37 at 30 heading E, straight on: its start window is [since, 30.5], the
    # idle window is gone (replaced, not kept beside it).
    assert steps_at(fl, x, 37) == [(30.0, 30.0)]
    assert [w[1:] for w in held(fl) if w[1] == 37] == [(37, begin, 30.5)]
    assert [w.kind for w in fl.table.node_windows() if w.holder == "X"] == ["route"] * 4
    assert "X" not in fl.idle
    # Alone, Y would run straight down column 5 and pass 37 at 4.25 s.
    try:
        y: Route | None = fl.plan("Y", 5, 61, 0.0, "S")
    except NoRoute:
        y = None
    routes = [x] if y is None else [x, y]
    if y is not None:
        for atime, dtime in steps_at(fl, y, 37):
            assert atime - C >= 30.5 - EPS, (atime, dtime)  # not at 37 while X is
    assert independent_check(fl, routes) == []
    assert checker_problems(fl, routes) == []
    assert table_conflicts(fl) == []
    assert uncovered(fl, "X", route_presence(fl, x, begin)) == []
    if y is not None:
        assert uncovered(fl, "Y", route_presence(fl, y, None)) == []


def test_the_checker_sees_the_issue() -> None:
    """With `held_from`, the checker reports the route of issue 9 (Y through 37 at 4.25 s
    while X stands there), and the coverage check reports the old start window."""
    alone = fleet()
    y = alone.plan("Y", 5, 61, 0.0, "S")
    assert steps_at(alone, y, 37) == [(4.25, 4.25)]
    fl = fleet()
    fl.set_idle("X", 37, None, 0.0)
    x = fl.plan("X", 37, 40, 30.0, "E")
    graph, prof = plain_map(fl.map), plain_profile(fl.profile)
    found = find_conflicts(graph, prof, [plain_route(fl, x), plain_route(alone, y)])
    assert any(f.startswith("node conflict at 37") for f in found), found
    # The table before the fix: X's start window only from its start time.
    old = [(h, n, 30.0 if (h, n) == ("X", 37) else s, e) for h, n, s, e in held(fl)]
    gaps = uncovered_presence([("X", n, s, e) for n, s, e in route_presence(fl, x, 0.0)],
                              old)
    assert len(gaps) == 1 and "on [0, 30]" in gaps[0], gaps


def test_parked_agv_gets_its_next_route_later() -> None:
    fl = fleet()
    first = fl.plan("X", 1, 8, 0.0, "E")
    assert first.arrival_time == 7.5
    assert [w[1:] for w in held(fl) if w[1] == 8] == [(8, 7.0, INF)]
    # Nobody may pass 8 while X is parked there: a route through it waits or goes round.
    y = fl.plan("Y", 16, 7, 9.0, "N")
    assert steps_at(fl, y, 8) == []
    second = fl.plan("X", 8, 64, 20.0, "S")
    assert second.held_from == 7.0
    # The parking window [7, inf) is replaced by the start window [7, 20.5]: one window,
    # no gap between X's arrival at 8 and its departure.
    x_at_8 = [(w.start, w.end, w.step) for w in fl.table.node_windows(fl.map.index(8))
              if w.holder == "X"]
    assert x_at_8 == [(7.0, 20.5, 0)]
    presence = route_presence(fl, first, None)[:-1] + route_presence(fl, second, 7.5)
    assert uncovered(fl, "X", presence) == []
    # Another AGV through 8 after X has left: Z from 7 to 16 at 10 s.
    z = fl.plan("Z", 7, 16, 10.0, "E")
    for atime, _ in steps_at(fl, z, 8):
        assert atime - C >= 20.5 - EPS
    routes = [first, y, second, z]
    assert checker_problems(fl, routes) == []
    assert table_conflicts(fl) == []
    # Its goal window at 64 is there from arrival on, and the third route starts from it.
    third = fl.plan("X", 64, 57, second.arrival_time + 5.0, "W")
    assert third.held_from == second.arrival_time - C
    assert checker_problems(fl, [*routes, third]) == []
    assert uncovered(fl, "X", presence[:-1] + route_presence(fl, third, second.arrival_time)
                     ) == []


def test_a_dry_run_keeps_the_idle_window() -> None:
    fl = fleet()
    fl.set_idle("X", 37, None, 0.0)
    before = snapshot(fl)
    dry = fl.plan("X", 37, 40, 30.0, "E", dry_run=True)
    assert dry.held_from == 0.0 and snapshot(fl) == before
    assert uncovered(fl, "X", [(37, 0.0, INF)]) == []


# ------------------------------------------------------------------ operation sequences

AGVS = ("A", "B", "C")


@st.composite
def operations(draw: st.DrawFn, spec: MapSpec) -> tuple[Any, ...]:
    node = st.sampled_from(spec.free)
    agv = draw(st.sampled_from(AGVS))
    kind = draw(st.sampled_from(["route"] * 6 + ["idle"] * 2 + ["progress"] * 2
                                + ["cancel", "remove", "hold"]))
    if kind == "route":
        # The goal: `offset` free nodes after the start, mostly not the start itself.
        offset = 0 if draw(st.sampled_from([False] * 9 + [True])) else draw(st.integers(1, 40))
        return ("route", agv,
                draw(st.sampled_from([True] * 4 + [False])),  # from where it stands
                draw(node), offset,
                draw(st.one_of(st.just(0.0), quarters(0, 10))),  # later than arrival/since
                draw(st.sampled_from([None, "N", "E", "S", "W"])),
                draw(st.sampled_from([False] * 5 + [True])))  # dry run
    if kind == "idle":
        return ("idle", agv, draw(node), draw(st.one_of(st.none(), quarters(0, 12))))
    # "pick": act on an AGV that has a route (or, for remove, any AGV it knows) if any.
    pick = draw(st.sampled_from([True] * 3 + [False]))
    if kind == "progress":
        return ("progress", agv, pick, draw(st.integers(0, 8)))
    if kind == "hold":
        return ("hold", draw(st.sampled_from(["H1", "H2"])), draw(node),
                draw(quarters(0, 15)), draw(quarters(0.25, 6)))
    return (kind, agv, pick)


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[MapSpec, str, list[tuple[Any, ...]]]:
    spec = draw(map_specs(3, 5))
    ops = draw(st.lists(operations(spec), min_size=3, max_size=20))
    return spec, draw(st.sampled_from(sorted(PROFILES))), ops


@dataclass
class Model:
    """What the test knows of each AGV from what it did (not from the fleet)."""

    #: Where each AGV physically stands and when, as far as anyone knows.
    presence: dict[str, list[Presence]] = field(default_factory=dict)
    #: An AGV bound to a node: (node id, since when it stands there, -inf all along;
    #: where its window there begins, clearance included).
    standing: dict[str, tuple[Any, float, float]] = field(default_factory=dict)
    #: The route it follows, since when it stood at that route's start, first step held.
    route: dict[str, tuple[Route, float | None, int]] = field(default_factory=dict)

    def forget(self, agv: str) -> None:
        self.presence.pop(agv, None)
        self.standing.pop(agv, None)
        self.route.pop(agv, None)


def _pick(pool: Any, agv: str, pick: bool) -> str:
    agvs = sorted(pool)
    return agvs[AGVS.index(agv) % len(agvs)] if pick and agvs else agv


def apply(fl: Fleet, model: Model, op: tuple[Any, ...]) -> Route | None:
    """Apply `op` to the fleet and, if it succeeds, to the model; CoreError passes through
    with the model unchanged."""
    kind = op[0]
    if kind == "route":
        _, agv, bound, s, offset, delta, heading, dry = op
        t = delta + 1.0
        if bound and agv in model.standing:
            s, stood, _ = model.standing[agv]
            t = (0.0 if math.isinf(stood) else stood) + delta
        free = [fl.map.node_ids[i] for i in range(len(fl.map.node_ids))]
        g = s if offset == 0 or len(free) < 2 else free[
            (free.index(s) + 1 + (offset - 1) % (len(free) - 1)) % len(free)]
        standing = model.standing.get(agv)
        route = fl.plan(agv, s, g, t, heading, dry_run=dry)
        if standing is not None:
            # It stands at its start: the start window begins where its window there did.
            assert fl.map.node_ids[route.start] == standing[0], (route, standing)
            assert route.held_from == standing[2], (route, standing)
        else:
            assert route.held_from is None, route
        if dry:
            return route
        STATS["next route of a standing AGV" if standing else "route of a new AGV"] += 1
        since: float | None = None if standing is None else standing[1]
        kept = model.presence.get(agv, [])
        if standing is not None:
            # It no longer stands there for ever: until the new route leaves.
            assert kept and kept[-1][0] == standing[0] and kept[-1][2] == INF, kept
            kept = kept[:-1]
        model.presence[agv] = kept + route_presence(fl, route, since)
        goal = fl.map.node_ids[route.goal]
        if len(route.steps) > 1:
            model.standing[agv] = (goal, route.arrival_time, route.arrival_time - C)
        else:  # it stays where it stood: the start window is the goal window
            STATS["route to where it stands"] += 1
            model.standing[agv] = (goal, route.start_time if since is None else since,
                                   route.start_time if standing is None else standing[2])
        model.route[agv] = (route, since, 0)
        return route
    if kind == "idle":
        _, agv, n, idle_since = op
        fl.set_idle(agv, n, None, idle_since)
        begin = -INF if idle_since is None else idle_since
        model.forget(agv)
        model.presence[agv] = [(n, begin, INF)]
        model.standing[agv] = (n, begin, begin)
        STATS["idle since" if idle_since is not None else "idle all along"] += 1
    elif kind == "progress":
        _, agv, pick, k = op
        agv = _pick(model.route, agv, pick)
        current = model.route.get(agv)
        if current is None:
            fl.report(agv, fl.map.node_ids[0])  # no route: must fail
            raise AssertionError(f"progress of {agv} without a route succeeded")
        route, since, done = current
        node = route.steps[k % len(route.steps)].node
        reached = next((i for i in range(done, len(route.steps))
                        if route.steps[i].node == node), None)
        try:
            fl.report(agv, fl.map.node_ids[node])
        except CoreError:
            assert reached is None, f"progress to a node at step {reached} failed"
            raise
        assert reached is not None, "progress to a node behind the AGV succeeded"
        model.presence[agv] = route_presence(fl, route, since, first=reached)
        model.route[agv] = (route, since, reached)
        STATS["progress"] += 1
    elif kind == "cancel":
        agv = _pick(model.route, op[1], op[2])
        fl.release_route(agv)
        model.forget(agv)
        assert fl.table.holder_windows(agv) == []
        STATS["cancel"] += 1
    elif kind == "remove":
        agv = _pick(model.standing, op[1], op[2])
        fl.remove_agv(agv)
        model.forget(agv)
        assert fl.table.holder_windows(agv) == []
        STATS["remove"] += 1
    else:
        _, holder, n, start, length = op
        fl.add_hold(holder, n, start, start + length)
    return None


@settings(max_examples=150, **COMMON)  # type: ignore[arg-type]
@given(scenario=scenarios())
def test_a_standing_agv_always_holds_its_node(
    scenario: tuple[MapSpec, str, list[tuple[Any, ...]]],
) -> None:
    spec, profile, ops = scenario
    note(repr(scenario))
    fl = own_cache_fleet(spec.build(), PROFILES[profile])
    graph, prof = plain_map(fl.map), plain_profile(fl.profile)
    model = Model()
    for i, op in enumerate(ops):
        before = snapshot(fl)
        try:
            route = apply(fl, model, op)
        except CoreError as e:
            STATS[f"failed {op[0]} ({type(e).__name__})"] += 1
            assert snapshot(fl) == before, f"op {i} {op} failed ({e}) but changed the table"
        else:
            if route is not None:
                assert check_route_kinematics(graph, prof, plain_route(fl, route)) == []
                if op[-1]:
                    assert snapshot(fl) == before, f"op {i} {op}: a dry run changed the table"
        where = f"after op {i} {op}"
        assert set(model.standing) == set(fl.routes) | set(fl.idle), where
        presence = [(agv, n, s, e) for agv, ps in model.presence.items() for n, s, e in ps]
        gaps = uncovered_presence(presence, held(fl))
        assert gaps == [], f"{where}: {gaps}; presence {model.presence}; table {held(fl)}"
        conflicts = table_conflicts(fl)
        assert conflicts == [], f"{where}: {conflicts}"
    STATS["operation sequences"] += 1
    STATS[f"  of {len(ops) // 5 * 5}-{len(ops) // 5 * 5 + 4} operations"] += 1


# ------------------------------------------------------------------------ issue 9, API


@pytest.mark.parametrize("since", [0.0, None], ids=["since-0", "all-along"])
def test_api_idle_agv_holds_its_node_until_its_route_leaves(
    client: TestClient, since: float | None
) -> None:
    r = client.post("/v1/maps", json={"id": "m", "grid": {"rows": 8, "cols": 8},
                                      "vehicle": PAPER_VEHICLE})
    assert r.status_code == 201, r.text
    body: dict[str, Any] = {"node": 37} if since is None else {"node": 37, "since": since}
    r = client.put("/v1/maps/m/agvs/X", json=body)
    assert r.status_code == 200, r.text
    r = client.post("/v1/maps/m/routes", json={"agv_id": "X", "start": 37, "goal": 40,
                                               "start_time": 30, "start_heading": "E"})
    assert r.status_code == 201, r.text
    items = client.get("/v1/maps/m/reservations", params={"node": 37}).json()["items"]
    assert [(w["agv_id"], w["kind"], w["start"], w["end"]) for w in items] == [
        ("X", "route", since, 30.5)]
    r = client.post("/v1/maps/m/routes", json={"agv_id": "Y", "start": 5, "goal": 61,
                                               "start_time": 0, "start_heading": "S"})
    assert r.status_code in (201, 409), r.text
    if r.status_code == 201:
        for s in r.json()["steps"]:
            if s["node"] == 37:
                assert s["atime"] - C >= 30.5 - EPS, s
    else:
        assert r.json()["type"].endswith("/no-route")
    items = client.get("/v1/maps/m/reservations", params={"node": 37}).json()["items"]
    x = [w for w in items if w["agv_id"] == "X"]
    assert [(w["start"], w["end"]) for w in x] == [(since, 30.5)]
    for w in items:
        if w["agv_id"] != "X":
            assert w["start"] >= 30.5 - EPS, w
