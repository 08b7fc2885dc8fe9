"""Self-tests of the independent checker and the brute-force reference planner.

Hand-made examples from docs/planning-model.md; nothing here imports ``app``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import pytest

from tests.support.checker import (
    PlainMap,
    arc_time,
    check_route_kinematics,
    find_conflicts,
    grid_map,
    route_windows,
    uncovered_presence,
)
from tests.support.reference_planner import earliest_arrival, reference_plan

E, N, W, S = 0.0, 90.0, 180.0, 270.0
INF = math.inf

# §6 profile and the unit-time MAPF profile of §4.
P = {"v": 1.0, "a": 2.0, "d": 2.0, "t_r": 1.0, "c": 0.5}
UNIT = {"v": 1.0, "a": None, "d": None, "t_r": 0.0, "c": 0.5}

GRID8 = grid_map(8, 8)


def step(
    node: Any,
    atime: float,
    dtime: float | None,
    t_node: bool,
    heading_in: float | None,
    heading_out: float | None,
) -> dict[str, Any]:
    return {
        "node": node,
        "atime": atime,
        "dtime": dtime,
        "tNode": t_node,
        "heading_in": heading_in,
        "heading_out": heading_out,
    }


def route(agv: str, *steps: dict[str, Any]) -> dict[str, Any]:
    return {"agv_id": agv, "start_time": steps[0]["atime"], "steps": list(steps)}


def straight_east(agv: str, first: int, last: int, t0: float) -> dict[str, Any]:
    """Row run on GRID8 from ``first`` to ``last`` heading E, stopped at both ends (profile P)."""
    steps = [step(first, t0, t0, True, E, E)]
    t = t0 + 1.25
    for n in range(first + 1, last):
        steps.append(step(n, t, t, False, E, E))
        t += 1.0
    t += 0.25
    steps.append(step(last, t, None, True, E, None))
    return route(agv, *steps)


def kinds(conflicts: list[str]) -> set[str]:
    return {c.split(" conflict")[0] for c in conflicts}


# --------------------------------------------------------------------------- kinematics


def test_arc_times_of_the_table() -> None:
    assert arc_time(P, 1.0, False, False) == pytest.approx(1.0)
    assert arc_time(P, 1.0, True, False) == pytest.approx(1.25)
    assert arc_time(P, 1.0, False, True) == pytest.approx(1.25)
    assert arc_time(P, 1.0, True, True) == pytest.approx(1.5)
    assert arc_time(P, 0.2, True, True) == pytest.approx(2 * math.sqrt(0.1))
    # too short to reach v from a stop / to brake from v to a stop
    assert arc_time(P, 0.2, True, False) is None
    assert arc_time(P, 0.2, False, True) is None
    assert arc_time(UNIT, 1.0, True, True) == pytest.approx(1.0)


def test_correct_route_passes_kinematics() -> None:
    assert check_route_kinematics(GRID8, P, straight_east("A", 1, 8, 0.0), start_heading=E) == []


def test_start_rotation_is_charged() -> None:
    r = straight_east("A", 1, 8, 0.0)
    errors = check_route_kinematics(GRID8, P, r, start_heading=W)
    assert any("rotation" in e for e in errors), errors
    ok = straight_east("A", 1, 8, 0.0)
    ok["steps"][0]["heading_in"] = W
    for s in ok["steps"][1:]:
        s["atime"] += 2.0
        if s["dtime"] is not None:
            s["dtime"] += 2.0
    ok["steps"][0]["dtime"] = 2.0
    assert check_route_kinematics(GRID8, P, ok, start_heading=W) == []


def test_wrong_arc_time_is_detected() -> None:
    r = route("A", step(1, 0.0, 0.0, True, E, E), step(2, 1.0, None, True, E, None))
    errors = check_route_kinematics(GRID8, P, r, start_heading=E)
    assert any("expected 1.5" in e for e in errors), errors
    r["steps"][1]["atime"] = 1.5
    assert check_route_kinematics(GRID8, P, r, start_heading=E) == []


def test_turn_without_stop_is_detected() -> None:
    r = route(
        "A",
        step(1, 0.0, 0.0, True, E, E),
        step(2, 1.25, 1.25, False, E, S),
        step(10, 2.5, None, True, S, None),
    )
    errors = check_route_kinematics(GRID8, P, r, start_heading=E)
    assert any("without stopping" in e for e in errors), errors


def test_short_rotation_stop_is_detected() -> None:
    r = route(
        "A",
        step(1, 0.0, 0.0, True, E, E),
        step(2, 1.5, 2.0, True, E, S),  # 90° needs 1.0 s, only 0.5 s stopped
        step(10, 3.5, None, True, S, None),
    )
    errors = check_route_kinematics(GRID8, P, r, start_heading=E)
    assert any("rotation" in e for e in errors), errors
    r["steps"][1]["dtime"] = 2.5
    r["steps"][2]["atime"] = 4.0
    assert check_route_kinematics(GRID8, P, r, start_heading=E) == []


def test_missing_arc_and_bad_heading_are_detected() -> None:
    r = route("A", step(1, 0.0, 0.0, True, E, E), step(3, 2.0, None, True, E, None))
    assert any("no arc" in e for e in check_route_kinematics(GRID8, P, r))
    r = route("A", step(1, 0.0, 0.0, True, N, N), step(2, 1.5, None, True, N, None))
    assert any("arc direction" in e for e in check_route_kinematics(GRID8, P, r))


# --------------------------------------------------------------------------- conflicts


def test_route_windows() -> None:
    nw, lw = route_windows(P, straight_east("A", 1, 3, 10.0))
    assert nw == [(1, 10.0, 10.5), (2, 10.75, 11.75), (3, 12.0, INF)]
    assert lw == [(1, 2, 10.0, 11.25), (2, 3, 11.25, 12.5)]


def test_route_windows_from_held_from() -> None:
    r = straight_east("A", 1, 3, 10.0)
    assert route_windows(P, r | {"held_from": 4.0})[0][0] == (1, 4.0, 10.5)
    assert route_windows(P, r | {"held_from": -INF})[0][0] == (1, -INF, 10.5)
    assert route_windows(P, r | {"held_from": None}) == route_windows(P, r)
    # Only the start window changes.
    assert route_windows(P, r | {"held_from": 4.0})[0][1:] == route_windows(P, r)[0][1:]
    assert route_windows(P, r | {"held_from": 4.0})[1] == route_windows(P, r)[1]
    # The checker sees a holder in [held_from, start_time) at the start.
    meanwhile = [{"holder": "X", "node": 1, "start": 5.0, "end": 6.0}]
    assert find_conflicts(GRID8, P, [r], meanwhile) == []
    assert kinds(find_conflicts(GRID8, P, [r | {"held_from": 4.0}], meanwhile)) == {"node"}


# --------------------------------------------------------------------------- presence


def test_presence_inside_own_windows_is_covered() -> None:
    windows = [("A", 1, 0.0, 10.5), ("A", 2, 10.75, 11.75), ("A", 3, 12.0, INF)]
    presence = [("A", 1, 0.0, 10.0), ("A", 2, 11.25, 11.25), ("A", 3, 12.5, INF)]
    assert uncovered_presence(presence, windows) == []
    assert uncovered_presence([], windows) == []
    # Exactly at the windows' bounds, and within the tolerance.
    assert uncovered_presence([("A", 1, 0.0, 10.5), ("A", 3, 12.0 - 1e-7, INF)], windows) == []


def test_presence_across_touching_windows_of_one_holder() -> None:
    windows = [("A", 5, -INF, 3.0), ("A", 5, 3.0, 7.0), ("A", 5, 7.0 + 1e-7, INF)]
    assert uncovered_presence([("A", 5, -INF, INF)], windows) == []
    assert uncovered_presence([("A", 5, 2.0, 8.0)], windows) == []
    # Overlapping windows of one holder count as their union too.
    assert uncovered_presence([("A", 5, 0.0, 9.0)], [("A", 5, 0.0, 6.0), ("A", 5, 4.0, 9.0)]
                              ) == []


def test_gap_between_windows_is_reported() -> None:
    # Issue 9: idle at 37 since 0, its route's start window began only at 30.
    windows = [("X", 37, 30.0, 30.5)]
    found = uncovered_presence([("X", 37, 0.0, 30.0)], windows)
    assert len(found) == 1 and found[0].startswith("uncovered presence"), found
    assert "[0, 30]" in found[0] and "X at node 37" in found[0], found
    # A gap in the middle, and the parts before and after.
    found = uncovered_presence([("A", 2, 0.0, 10.0)], [("A", 2, 1.0, 4.0), ("A", 2, 6.0, 9.0)])
    assert [f.rsplit(" on ", 1)[1] for f in found] == [
        "[0, 1]", "[4, 6]", "[9, 10]"], found


def test_infinite_presence_needs_infinite_windows() -> None:
    assert uncovered_presence([("A", 1, -INF, INF)], [("A", 1, 0.0, INF)]) == [
        "uncovered presence: A at node 1 on [-inf, inf]: not held by A on [-inf, 0]"]
    assert uncovered_presence([("A", 1, 5.0, INF)], [("A", 1, 0.0, 100.0)]) == [
        "uncovered presence: A at node 1 on [5, inf]: not held by A on [100, inf]"]
    assert uncovered_presence([("A", 1, 5.0, INF)], [("A", 1, -INF, INF)]) == []


def test_only_the_holders_own_windows_at_that_node_count() -> None:
    presence = [("A", 1, 0.0, 5.0)]
    assert len(uncovered_presence(presence, [("B", 1, 0.0, 5.0)])) == 1
    assert len(uncovered_presence(presence, [("A", 2, 0.0, 5.0)])) == 1
    assert len(uncovered_presence(presence, [])) == 1


def test_instant_presence() -> None:
    windows = [("A", 2, 10.75, 11.75)]
    assert uncovered_presence([("A", 2, 11.25, 11.25)], windows) == []
    assert uncovered_presence([("A", 2, 11.75, 11.75)], windows) == []
    found = uncovered_presence([("A", 2, 12.0, 12.0)], windows)
    assert found == ["uncovered presence: A at node 2 on [12, 12]: not held by A then"]
    # A gap shorter than the tolerance is no gap.
    assert uncovered_presence([("A", 2, 0.0, 2.0)],
                              [("A", 2, 0.0, 1.0), ("A", 2, 1.0 + 5e-7, 2.0)]) == []
    assert len(uncovered_presence([("A", 2, 0.0, 2.0)],
                                  [("A", 2, 0.0, 1.0), ("A", 2, 1.0 + 1e-5, 2.0)])) == 1


def test_reversed_presence_is_reported() -> None:
    found = uncovered_presence([("A", 1, 5.0, 4.0)], [("A", 1, -INF, INF)])
    assert len(found) == 1 and "ends before it starts" in found[0], found


def test_node_conflict_is_detected() -> None:
    line = grid_map(1, 3)
    a = route("A", step(1, 0.0, 0.0, True, None, E), step(2, 1.0, None, True, E, None))
    b = route("B", step(3, 0.0, 0.0, True, None, W), step(2, 1.0, None, True, W, None))
    assert check_route_kinematics(line, UNIT, a) == []
    assert check_route_kinematics(line, UNIT, b) == []
    assert kinds(find_conflicts(line, UNIT, [a, b])) == {"node"}


def test_head_on_swap_is_detected() -> None:
    pair = grid_map(1, 2)
    a = route("A", step(1, 0.0, 0.0, True, None, E), step(2, 1.0, None, True, E, None))
    b = route("B", step(2, 0.0, 0.0, True, None, W), step(1, 1.0, None, True, W, None))
    conflicts = find_conflicts(pair, UNIT, [a, b])
    assert kinds(conflicts) == {"head-on"}, conflicts
    assert len(conflicts) == 1


def test_overtaking_is_detected() -> None:
    # 0 —1— 1 ——10—— 2 —1— 3 ; B enters lane {1, 2} after A and leaves it before A.
    nodes = {0: (0.0, 0.0), 1: (1.0, 0.0), 2: (11.0, 0.0), 3: (12.0, 0.0)}
    arcs = {(0, 1): 1.0, (1, 2): 10.0, (2, 3): 1.0}
    arcs |= {(v, u): length for (u, v), length in arcs.items()}
    line = PlainMap(nodes, arcs)
    a = route("A", step(1, 0.0, 0.0, True, None, E), step(2, 20.0, None, True, E, None))
    b = route(
        "B",
        step(0, 0.0, 4.0, True, None, E),
        step(1, 5.0, 5.0, False, E, E),
        step(2, 10.0, 10.0, False, E, E),
        step(3, 11.0, None, True, E, None),
    )
    conflicts = find_conflicts(line, UNIT, [a, b])
    assert kinds(conflicts) == {"overtaking"}, conflicts


def test_following_at_distance_is_accepted() -> None:
    a = straight_east("A", 1, 8, 0.0)
    b = straight_east("B", 1, 7, 1.0)
    assert check_route_kinematics(GRID8, P, a, start_heading=E) == []
    assert check_route_kinematics(GRID8, P, b, start_heading=E) == []
    assert find_conflicts(GRID8, P, [a, b]) == []
    # Starting a quarter second earlier, B's start window overlaps A's.
    assert kinds(find_conflicts(GRID8, P, [a, straight_east("B", 1, 7, 0.25)])) == {"node"}


def test_unit_following_is_accepted() -> None:
    line = grid_map(1, 4)
    a = route(
        "A",
        step(2, 0.0, 0.0, True, None, E),
        step(3, 1.0, 1.0, False, E, E),
        step(4, 2.0, None, True, E, None),
    )
    b = route(
        "B",
        step(1, 0.0, 0.0, True, None, E),
        step(2, 1.0, 1.0, False, E, E),
        step(3, 2.0, None, True, E, None),
    )
    assert check_route_kinematics(line, UNIT, a) == []
    assert check_route_kinematics(line, UNIT, b) == []
    assert find_conflicts(line, UNIT, [a, b]) == []


def test_holders_and_replaced_routes() -> None:
    line = grid_map(1, 3)
    a1 = route("A", step(1, 0.0, 0.0, True, None, E), step(2, 1.0, None, True, E, None))
    a2 = route("A", step(2, 5.0, 5.0, True, E, E), step(3, 6.0, None, True, E, None))
    # A parks at 2 from 0.5 until its next route leaves at 5.0 (+ clearance).
    later = [{"holder": "X", "node": 2, "start": 6.0, "end": INF}]
    meanwhile = [{"holder": "X", "node": 2, "start": 3.0, "end": 4.0}]
    assert find_conflicts(line, UNIT, [a1, a2], later) == []
    assert kinds(find_conflicts(line, UNIT, [a1, a2], meanwhile)) == {"node"}
    # Without the replacement A would hold 2 for ever.
    assert kinds(find_conflicts(line, UNIT, [a1], later)) == {"node"}
    # A holder named like the vehicle is that vehicle.
    same = [{"holder": "A", "node": 2, "start": 0.0, "end": 9.0}]
    assert find_conflicts(line, UNIT, [a1], same) == []


# --------------------------------------------------------------------------- reference planner


def plan_and_check(
    graph: PlainMap,
    profile: dict[str, Any],
    start: int,
    goal: int,
    start_heading: float | None,
    holders: Sequence[dict[str, Any]] = (),
    others: Sequence[dict[str, Any]] = (),
    horizon: float = 60.0,
) -> float | None:
    """Plan with the reference and validate its route with the checker."""
    blocked_nodes: list[tuple[Any, float, float]] = [
        (h["node"], h["start"], h["end"]) for h in holders
    ]
    blocked_lanes: list[tuple[Any, Any, float, float]] = []
    for o in others:
        nw, lw = route_windows(profile, o)
        blocked_nodes += nw
        blocked_lanes += lw
    r = reference_plan(
        graph,
        profile,
        start,
        goal,
        0.0,
        start_heading,
        blocked_nodes,
        blocked_lanes,
        horizon=horizon,
    )
    if r is None:
        return None
    assert check_route_kinematics(graph, profile, r, start_heading=start_heading) == []
    assert find_conflicts(graph, profile, [r, *others], holders) == []
    assert r["steps"][0]["node"] == start and r["steps"][-1]["node"] == goal
    return float(r["steps"][-1]["atime"])


def test_reference_straight_east() -> None:
    assert plan_and_check(GRID8, P, 1, 8, E) == pytest.approx(7.5)


def test_reference_straight_after_u_turn() -> None:
    assert plan_and_check(GRID8, P, 1, 8, W) == pytest.approx(9.5)


def test_reference_one_turn_free_heading() -> None:
    assert plan_and_check(GRID8, P, 1, 64, None) == pytest.approx(16.0)


def test_reference_detour_around_idle_vehicle() -> None:
    idle = [{"holder": "X", "node": 5, "start": -INF, "end": INF}]
    assert plan_and_check(GRID8, P, 1, 8, E, holders=idle) == pytest.approx(13.5)
    assert earliest_arrival(GRID8, P, 1, 8, 0.0, E, [(5, -INF, INF)]) == pytest.approx(13.5)


def test_reference_checks_the_whole_wait() -> None:
    # The 180° turn at the start would keep node 1 held until 2.5 > 2.0: not allowed.
    hold = [{"holder": "X", "node": 1, "start": 2.0, "end": 3.0}]
    assert plan_and_check(GRID8, P, 1, 8, W, holders=hold) == pytest.approx(13.5)


def test_reference_goal_must_stay_free_for_ever() -> None:
    hold = [{"holder": "X", "node": 8, "start": 20.0, "end": 21.0}]
    assert plan_and_check(GRID8, P, 1, 8, E, holders=hold) == pytest.approx(21.5)


def test_reference_unreachable() -> None:
    idle = [{"holder": "X", "node": 8, "start": -INF, "end": INF}]
    assert plan_and_check(GRID8, P, 1, 8, E, holders=idle, horizon=15.0) is None


def test_reference_unit_mapf() -> None:
    assert plan_and_check(GRID8, UNIT, 1, 8, None) == pytest.approx(7.0)
    # A comes 4 → 1 along the top row and parks at 1: B cannot stay in row 0.
    a = route(
        "A",
        step(4, 0.0, 0.0, True, None, W),
        step(3, 1.0, 1.0, False, W, W),
        step(2, 2.0, 2.0, False, W, W),
        step(1, 3.0, None, True, W, None),
    )
    assert check_route_kinematics(GRID8, UNIT, a) == []
    assert plan_and_check(GRID8, UNIT, 1, 8, None, others=[a]) == pytest.approx(9.0)


def test_the_helpers_have_one_import_path() -> None:
    """A helper imported as `checker` and as `tests.support.checker` would be two module
    objects (two sets of constants and classes); every test takes each helper from
    `tests.support`."""
    import re
    from pathlib import Path

    tests = Path(__file__).resolve().parents[1]
    names = "|".join(p.stem for p in (tests / "support").glob("*.py") if p.stem != "__init__")
    other = re.compile(rf"^\s*(from ({names}) import|import ({names})\b|from tests\.({names}) )",
                       re.M)
    assert [str(p) for p in tests.rglob("*.py") if other.search(p.read_text())] == []
