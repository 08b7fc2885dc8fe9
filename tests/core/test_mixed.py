"""Mixed fleets (api-contract.md "Fleet operations"; planning-model.md "Mixed fleets"):
AGVs with profiles of their own on one map. Every route is timed by its own vehicle, and
the independent checker — extended to per-vehicle profiles: each route's windows with its
own clearance, and vehicles of different profiles never on one lane in one direction at
once — finds no conflict on random maps and request sequences; a profile is kept until
changed and survives a replay."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

from app.core import CoreError, Fleet, HeuristicCache, InvalidProfile, VehicleProfile, grid_map
from app.core.graph import ArcSpec, NodeSpec, WarehouseMap
from tests.core.test_journal import ListJournal, assert_same, replayed
from tests.support.checker import check_route_kinematics, find_conflicts
from tests.support.core_helpers import PAPER_PROFILE, plain_map, plain_profile, plain_route
from tests.support.properties import COMMON, MapSpec, map_specs

#: A fast tugger and a slow forklift beside the map's (the paper's) profile; both within
#: the map's clearance (0.5 s), each at least v/(2a).
TUGGER = VehicleProfile(speed=2.0, acceleration=4.0, deceleration=4.0, rotation_time=0.5,
                        clearance=0.5)
FORKLIFT = VehicleProfile(speed=0.5, acceleration=1.0, deceleration=1.0, rotation_time=2.0,
                          clearance=0.5)
VEHICLES = {"map": None, "tugger": TUGGER, "forklift": FORKLIFT}


def checked(fl: Fleet) -> list[str]:
    """Kinematics of every route by its own profile, then conflicts among all of them and
    the idle AGVs, holds and closures, by the independent checker."""
    graph = plain_map(fl.map)
    routes = []
    for route in fl.routes.values():
        plain: dict[str, Any] = plain_route(fl.map, route)
        own = route.vehicle
        plain["profile"] = None if own is None else plain_profile(own)
        plain["held_from"] = route.held_from
        routes.append(plain)
    problems: list[str] = []
    for plain in routes:
        problems += check_route_kinematics(graph, plain["profile"] or plain_profile(
            fl.profile), plain)
    holders = [{"holder": w.holder, "node": fl.map.node_ids[w.node], "start": w.start,
                "end": w.end} for w in fl.table.node_windows() if w.kind != "route"]
    return problems + find_conflicts(graph, plain_profile(fl.profile), routes, holders)


def test_a_fast_follower_never_closes_in_on_a_slow_leader() -> None:
    fl = Fleet("mixed", grid_map(1, 8), PAPER_PROFILE, HeuristicCache())
    slow = fl.plan("slow", 1, 8, 0.0, "E", vehicle=FORKLIFT)
    assert slow.steps[0].dtime is not None
    behind = slow.steps[0].dtime + 1.0  # the start is free again (two clearances)
    fast = fl.plan("fast", 1, 7, behind, "E", vehicle=TUGGER)
    assert slow.vehicle == FORKLIFT and fast.vehicle == TUGGER
    assert checked(fl) == []
    # On every lane the tugger enters only once the forklift has left it.
    for k in range(1, len(fast.steps)):
        leave_slow = slow.steps[k].atime
        enter_fast = fast.steps[k - 1].dtime
        assert enter_fast is not None and enter_fast >= leave_slow - 1e-6
    # Two forklifts (one profile) may follow each other closely: the second enters a lane
    # while the first is still on it (the overtaking rule only keeps their order).
    same = Fleet("same", grid_map(1, 8), PAPER_PROFILE, HeuristicCache())
    first = same.plan("a", 1, 8, 0.0, "E", vehicle=FORKLIFT)
    assert first.steps[0].dtime is not None
    second = same.plan("b", 1, 7, first.steps[0].dtime + 1.0, "E", vehicle=FORKLIFT)
    assert checked(same) == []
    assert any((second.steps[k - 1].dtime or 0.0) < first.steps[k].atime - 1e-6
               for k in range(1, len(second.steps)))


def test_on_a_long_lane_the_tugger_waits_until_the_forklift_has_left_it() -> None:
    # 1 — 2 ———— 10 m ———— 3 — 4: node windows alone would let the tugger enter 2→3 while
    # the forklift is still on it (it arrives at 3 after the forklift has left it).
    nodes = [NodeSpec(1, 0.0, 0.0), NodeSpec(2, 1.0, 0.0), NodeSpec(3, 11.0, 0.0),
             NodeSpec(4, 12.0, 0.0), NodeSpec(5, 13.0, 0.0)]
    arcs = [ArcSpec(1, 2), ArcSpec(2, 3), ArcSpec(3, 4), ArcSpec(4, 5)]
    fl = Fleet("long", WarehouseMap.from_specs(nodes, arcs), PAPER_PROFILE, HeuristicCache())
    slow = fl.plan("slow", 1, 5, 0.0, 0.0, vehicle=FORKLIFT)
    assert slow.steps[0].dtime is not None
    fast = fl.plan("fast", 1, 4, slow.steps[0].dtime + 1.0, 0.0, vehicle=TUGGER)
    assert checked(fl) == []
    enter = fast.steps[1].dtime
    assert enter is not None and enter >= slow.steps[2].atime - 1e-6


def test_the_profile_is_kept_until_changed_and_replayed() -> None:
    journal = ListJournal()
    fl = Fleet("mixed", grid_map(4, 4), PAPER_PROFILE, HeuristicCache(), journal=journal)
    fl.set_idle("F", 1, "E", 0.0, vehicle=FORKLIFT)
    first = fl.plan("F", 1, 4, 0.0)
    assert first.vehicle == FORKLIFT  # from its idle registration
    nxt = fl.plan("F", 4, 16, first.arrival_time)
    assert nxt.vehicle == FORKLIFT
    # A forklift is slower than the map's profile over the same trip.
    plain = fl.plan("P", 13, 15, 0.0, "E", dry_run=True)
    fork = fl.plan("Q", 13, 15, 0.0, "E", dry_run=True, vehicle=FORKLIFT)
    assert fork.arrival_time > plain.arrival_time
    fl.plan("T", 13, 1, 0.0, vehicle=TUGGER)
    classes = {fl.lane_class(v) for v in (None, PAPER_PROFILE, FORKLIFT, TUGGER)}
    assert len(classes) == 3 and 1 in classes
    assert checked(fl) == []
    assert_same(fl, replayed(fl, journal.ops))


def test_a_profile_with_a_larger_clearance_is_refused() -> None:
    fl = Fleet("mixed", grid_map(3, 3), PAPER_PROFILE, HeuristicCache())
    wide = VehicleProfile(speed=1.0, acceleration=2.0, deceleration=2.0, rotation_time=1.0,
                          clearance=0.8)
    with pytest.raises(InvalidProfile, match="larger than the map's"):
        fl.plan("W", 1, 9, 0.0, vehicle=wide)
    with pytest.raises(InvalidProfile):
        fl.set_idle("W", 1, vehicle=wide)
    assert not fl.routes and not fl.idle and not fl.vehicles


@settings(max_examples=120, **COMMON)  # type: ignore[arg-type]
@given(spec=map_specs(3, 5), data=st.data())
def test_random_mixed_fleets_are_conflict_free(spec: MapSpec, data: st.DataObject) -> None:
    fl = Fleet("mixed", spec.build(), PAPER_PROFILE, HeuristicCache())
    free = spec.free
    for i in range(data.draw(st.integers(2, 7))):
        agv = data.draw(st.sampled_from(["A", "B", "C", "D", "E"]))
        vehicle = data.draw(st.sampled_from(sorted(VEHICLES)))
        goal = data.draw(st.sampled_from(free))
        route = fl.routes.get(agv)
        start = fl.map.node_ids[route.goal] if route else data.draw(st.sampled_from(free))
        t0 = route.arrival_time if route else data.draw(st.sampled_from([0.0, 1.0, 2.5]))
        note(f"{i}: {agv} {vehicle} {start} -> {goal} at {t0}")
        try:
            fl.plan(agv, start, goal, t0, vehicle=VEHICLES[vehicle])
        except CoreError:
            continue
        problems = checked(fl)
        assert problems == [], problems
