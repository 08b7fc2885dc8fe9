"""Idle AGVs make way (api-contract.md, third wave; app/core/make_way.py), at the core.

Small grids whose answers are known by looking: a parked AGV on the goal, one in a
corridor, a chain of two (the second stands in the first one's only way out), an
immovable one, a `no_parking` station, the depth limit (all or nothing: nothing changes
when the request fails), a detour that moving saves, confirmed maps (the request waits in
the passing order for the moved AGV's report), a parked AGV (the goal of a finished
route), and replay. Every committed set is checked by the independent checker.
"""

from __future__ import annotations

import math

import pytest

from app.core import (
    AgvBound,
    Fleet,
    MakeWayPolicy,
    NoRoute,
    NotFound,
    Route,
    VehicleProfile,
    WarehouseMap,
    grid_map,
)
from app.core.execution import ExecutionModel
from app.core.journal import FleetState
from app.core.replay import apply, capture
from tests.support.core_helpers import CACHE, PAPER_PROFILE, independent_check

UNIT = VehicleProfile(speed=1.0, acceleration=None, deceleration=None, rotation_time=1.0,
                      clearance=0.5)


def corridor() -> WarehouseMap:
    """Row 1 of a 3 × 7 grid (nodes 1–7) with a pocket below node 4: 11, then 18, and
    17 beside 18.

        1  2  3  4  5  6  7
                 11
              17 18
    """
    free = {1, 2, 3, 4, 5, 6, 7, 11, 17, 18}
    return grid_map(3, 7, blocked_nodes=[n for n in range(1, 22) if n not in free])


def make_fleet(wmap: WarehouseMap, mode: str = "timetable", profile: VehicleProfile = UNIT,
               **policy: object) -> Fleet:
    execution = ExecutionModel.build(mode, profile)
    return Fleet("t", wmap, profile, CACHE, execution=execution,
                 make_way=MakeWayPolicy("make_way", **policy))  # type: ignore[arg-type]


def nodes(fl: Fleet, route: Route) -> list[object]:
    return [fl.map.node_ids[s.node] for s in route.steps]


def check(fl: Fleet) -> None:
    routes = list(fl.routes.values())
    assert independent_check(fl, routes) == []


class Journal:
    """Keeps what the fleet records, to replay it on a new fleet."""

    def __init__(self) -> None:
        self.ops: list[tuple[str, dict[str, object]]] = []

    def record(self, map_id: str, op: str, args: dict[str, object]) -> None:
        self.ops.append((op, args))

    def attach(self, map_id: str, capture: object) -> None:
        pass

    def forget(self, map_id: str) -> None:
        pass


def test_a_parked_agv_on_the_goal_moves() -> None:
    fl = make_fleet(corridor())
    fl.set_idle("P", 7, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    (moved,) = answer.made_way
    assert moved.agv_id == "P" and moved.reason == "make_way" and moved.for_agv == "A"
    assert nodes(fl, moved)[0] == 7 and nodes(fl, moved)[-1] not in range(1, 8)
    assert answer.route.reason == "request" and nodes(fl, answer.route)[-1] == 7
    assert "P" not in fl.idle and fl.routes["P"].reason == "make_way"
    check(fl)


def test_a_corridor_opens() -> None:
    fl = make_fleet(corridor())
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    (moved,) = answer.made_way
    assert nodes(fl, moved) == [3, 4, 11]  # the nearest node off A's way
    assert nodes(fl, answer.route) == [1, 2, 3, 4, 5, 6, 7]
    # A passes 3 and 4 after P has left them (clearance 0.5 s either side).
    check(fl)


def test_hold_maps_and_immovable_agvs_still_refuse() -> None:
    hold = Fleet("t", corridor(), UNIT, CACHE)
    hold.set_idle("P", 3, "E", since=0.0, movable=True)
    with pytest.raises(NoRoute):
        hold.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    fl = make_fleet(corridor())
    fl.set_idle("P", 3, "E", since=0.0)  # not movable (the default)
    with pytest.raises(NoRoute):
        fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    assert set(fl.idle) == {"P"} and not fl.routes


def test_a_chain_of_two() -> None:
    fl = make_fleet(corridor())
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    fl.set_idle("Q", 11, "N", since=0.0, movable=True)  # in P's only way out
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    moved = {r.agv_id: nodes(fl, r) for r in answer.made_way}
    assert moved == {"Q": [11, 18, 17], "P": [3, 4, 11, 18]}
    assert [r.agv_id for r in answer.made_way] == ["Q", "P"]  # Q first: it clears P's way
    assert all(r.for_agv == "A" for r in answer.made_way)
    check(fl)


def test_depth_limits_the_chain_and_failure_changes_nothing() -> None:
    fl = make_fleet(corridor(), depth=1)
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    fl.set_idle("Q", 11, "N", since=0.0, movable=True)
    windows = sorted((w.id, w.node, w.start, w.end) for w in fl.table.node_windows())
    events = fl.events.last_id
    with pytest.raises(NoRoute):
        fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    assert sorted((w.id, w.node, w.start, w.end) for w in fl.table.node_windows()) == windows
    assert set(fl.idle) == {"P", "Q"} and not fl.routes and fl.events.last_id == events


def test_no_parking_is_respected() -> None:
    # Two pockets: 11 (below 4) and 13 (below 6); 11 is a station kept free.
    free = {1, 2, 3, 4, 5, 6, 7, 11, 13}
    wmap = grid_map(2, 7, blocked_nodes=[n for n in range(8, 15) if n not in free])
    fl = make_fleet(wmap, no_parking=frozenset({wmap.index(11)}))
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    (moved,) = answer.made_way
    assert nodes(fl, moved)[-1] == 13
    check(fl)


def test_moving_is_kept_only_when_it_saves_time() -> None:
    # The planning model's §6 example: X idle at 5; B 1 → 8 heading E detours (13.5 s).
    fl = make_fleet(grid_map(8, 8), profile=PAPER_PROFILE)
    fl.set_idle("X", 5, None, movable=True)
    answer = fl.request_route("B", 1, 8, start_time=0.0, start_heading="E")
    (moved,) = answer.made_way
    assert moved.agv_id == "X" and answer.route.arrival_time < 13.5
    check(fl)
    # An idle AGV off every fast route stays where it is.
    fl2 = make_fleet(grid_map(8, 8), profile=PAPER_PROFILE)
    fl2.set_idle("Y", 60, None, movable=True)
    answer2 = fl2.request_route("B", 1, 8, start_time=0.0, start_heading="E")
    assert answer2.made_way == [] and answer2.route.arrival_time == 7.5
    assert "Y" in fl2.idle


def test_a_dry_run_commits_nothing() -> None:
    fl = make_fleet(corridor())
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E", dry_run=True)
    assert [r.agv_id for r in answer.made_way] == ["P"]
    assert not fl.routes and set(fl.idle) == {"P"}


def test_confirmed_maps_wait_for_the_moved_agvs_report() -> None:
    fl = make_fleet(corridor(), "confirmed")
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    (moved,) = answer.made_way
    a = fl.routes["A"]
    # A may drive up to node 2 at most; node 3 waits for P to report it has left.
    assert nodes(fl, a)[a.released_until] in (1, 2)
    assert any(w.agv_id == "P" for w in a.waiting_for)
    assert fl.routes["P"].released_until >= 1
    fl.report("P", 4, moved.steps[1].atime, 1)
    fl.report("P", 11, moved.steps[2].atime, 2)
    assert fl.routes["A"].released_until >= 3
    assert not any(w.agv_id == "P" for w in fl.routes["A"].waiting_for)
    check(fl)


def test_a_parked_agv_is_idle_once_its_goal_is_behind_the_clock() -> None:
    fl = make_fleet(corridor())
    fl.set_idle("P", 6, "W", since=0.0, movable=True)
    first = fl.request_route("P", 6, 3, start_time=0.0)  # parks at 3 at 3 s
    assert first.made_way == []
    # Before the map's clock has reached P's arrival it is on its way: never moved.
    with pytest.raises(NoRoute):
        fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    fl.advance_clock(first.route.arrival_time + 1.0)
    answer = fl.request_route("A", 1, 7, start_time=first.route.arrival_time + 1.0,
                              start_heading="E")
    (moved,) = answer.made_way
    assert moved.agv_id == "P" and nodes(fl, moved)[0] == 3
    assert moved.start_time >= first.route.arrival_time + 1.0
    check(fl)


def test_the_requesting_agv_is_not_moved() -> None:
    fl = make_fleet(corridor())
    fl.set_idle("A", 1, "E", since=0.0, movable=True)
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 7, start_time=0.0)
    assert [r.agv_id for r in answer.made_way] == ["P"]
    assert answer.route.reason == "request"


def test_patch_and_start_of_a_known_agv() -> None:
    fl = make_fleet(corridor())
    with pytest.raises(NotFound):
        fl.patch_agv("nobody", movable=True)
    fl.set_idle("P", 3, "E", since=0.0)
    fl.patch_agv("P", movable=True)
    assert "P" in fl.movable
    fl.set_idle("P", 3, "E", since=0.0)  # movable absent: kept
    assert "P" in fl.movable
    assert fl.standing_node("P") == 3
    fl.patch_agv("P", movable=False)
    assert "P" not in fl.movable
    fl.remove_agv("P")
    assert "P" not in fl.movable


def test_replay_and_snapshots_reproduce_make_way() -> None:
    journal = Journal()
    execution = ExecutionModel.build("confirmed", UNIT)
    policy = MakeWayPolicy("make_way", depth=2)
    fl = Fleet("t", corridor(), UNIT, CACHE, execution=execution, journal=journal,
               make_way=policy)
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    fl.set_idle("Q", 11, "N", since=0.0, movable=True)
    fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    again = Fleet("t", corridor(), UNIT, CACHE, execution=execution, make_way=policy)
    for op, args in journal.ops:
        apply(again, op, args)
    assert state_of(again) == state_of(fl)
    assert again.routes["P"].reason == "make_way" and again.routes["Q"].for_agv == "A"
    assert capture(again).movable == {"P", "Q"}


def state_of(fl: Fleet) -> tuple[object, ...]:
    snap: FleetState = capture(fl)
    return (sorted((w.id, w.kind, w.holder, w.start, w.end) for w in fl.table.node_windows()),
            {a: (r.steps, r.reason, r.for_agv, r.released_until) for a, r in snap.routes.items()},
            sorted(snap.idle), snap.movable, snap.spec["idle_agvs"])


def test_an_agv_on_its_way_is_bound() -> None:
    """A moved AGV's next route starts where its make-way route ends."""
    fl = make_fleet(corridor())
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    with pytest.raises(AgvBound):
        fl.request_route("P", 3, 1, start_time=0.0)
    assert math.isfinite(fl.routes["P"].arrival_time)


def test_an_unreported_make_way_route_times_out_on_confirmed_maps() -> None:
    """No report `make_way_timeout` s after its step 1 was released: the make-way route is
    cut at its released step (the AGV may be on its way) and the waiting route is
    re-planned from its own released step; a replay does the same without searching."""
    journal = Journal()
    execution = ExecutionModel.build("confirmed", UNIT, None, 1)  # release one step ahead
    policy = MakeWayPolicy("make_way", timeout=10.0)
    # A second way round: row 3 open too, joined to row 1 at columns 1 and 7.
    free = {1, 2, 3, 4, 5, 6, 7, 8, 14, 15, 16, 17, 18, 19, 20, 21, 11}
    wmap = grid_map(3, 7, blocked_nodes=[n for n in range(1, 22) if n not in free])
    fl = Fleet("t", wmap, UNIT, CACHE, execution=execution, journal=journal, make_way=policy)
    fl.set_idle("P", 3, "E", since=0.0, movable=True)
    fl.advance_clock(0.0)
    answer = fl.request_route("A", 1, 7, start_time=0.0, start_heading="E")
    assert [r.agv_id for r in answer.made_way] == ["P"]
    moved = fl.routes["P"]
    assert moved.released_until >= 1 and moved.released_at == 0.0
    fl.advance_clock(9.0)  # not yet
    assert not fl.routes["P"].cancelled
    fl.advance_clock(10.0)
    p = fl.routes["P"]
    assert p.cancelled and nodes(fl, p) == [3, 4]  # it may be on its way to 4: stays there
    a = fl.routes["A"]
    assert a.reason == "replan" and not any(w.agv_id == "P" for w in a.waiting_for)
    rest = nodes(fl, a)[a.released_until + 1:]
    assert 3 not in rest and 4 not in rest and 21 in rest  # around P, by row 3
    ops = [op for op, args in journal.ops if "expired" in args]
    assert ops == ["clock"]
    again = Fleet("t", wmap, UNIT, CACHE, execution=execution, make_way=policy)
    for op, args in journal.ops:
        apply(again, op, args)
    assert state_of(again) == state_of(fl)
    check(fl)


def test_a_chain_that_moves_an_agv_twice_in_its_way_moves_it_once() -> None:
    """P0 (on A's goal) can only leave through P1 and P2; P1 only through P2. Moving P1
    moves P2 first; P2, also in P0's way, must then count as moved (it was once moved a
    second time: its standing window removed twice)."""
    free = {1, 2, 3, 4, 5, 6, 7, 8, 9, 14, 23}
    wmap = grid_map(3, 9, blocked_nodes=[n for n in range(1, 28) if n not in free])
    fl = make_fleet(wmap)
    fl.set_idle("P0", 2, "E", since=0.0, movable=True)
    fl.set_idle("P1", 3, "E", since=0.0, movable=True)
    fl.set_idle("P2", 4, "E", since=0.0, movable=True)
    answer = fl.request_route("A", 1, 2, start_time=0.0, start_heading="E")
    moved = {r.agv_id: nodes(fl, r)[-1] for r in answer.made_way}
    assert set(moved) == {"P0", "P1", "P2"} and answer.made_way[0].agv_id == "P2"
    assert len(set(moved.values())) == 3 and 2 not in moved.values()
    check(fl)
