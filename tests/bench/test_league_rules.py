"""The league's rules (`bench/league_rules.py`) on tiny instances whose outcome is known by
hand, and one full run of the adapter (`bench/league.py`) against the app in-process.

Ticks are numbered from 0; "done at tick t" means at the end of tick t. Scripted robots
follow a list of cells (turning first when needed); tasks go to free robots at planning
points; delays are injected by hand (pDelay 0)."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT / "bench") not in sys.path:
    sys.path.insert(0, str(ROOT / "bench"))

from league import Adapter, Api, play  # noqa: E402
from league_rules import (  # noqa: E402
    CCR,
    CR,
    FW,
    WAIT,
    Body,
    LeagueSim,
    NullController,
    rotation_towards,
)
from lifelong_sim import DeadlockWatch, DelayModel, heading_of, load_instance  # noqa: E402

from tests.support.apps import make_app  # noqa: E402


def write_instance(tmp: Path, rows: Sequence[str], starts: Sequence[int],
                   tasks: Sequence[Sequence[int]], counter: int = 2,
                   p_delay: float = 0.0, reveal: int = 1) -> Path:
    """A LoRR problem in its formats (0-based locations), with a comment line or two."""
    (tmp / "tiny.map").write_text(
        f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows)
        + "\n")
    (tmp / "tiny.agents").write_text(
        "# version for LoRR 2024\n" + f"{len(starts)}\n" + "".join(f"{s}\n" for s in starts))
    (tmp / "tiny.tasks").write_text(
        f"{len(tasks)}\n" + "".join(",".join(map(str, t)) + "\n" for t in tasks))
    spec = {"mapFile": "tiny.map", "agentFile": "tiny.agents", "taskFile": "tiny.tasks",
            "teamSize": len(starts), "numTasksReveal": reveal, "agentCounter": counter,
            "delayConfig": {"seed": 0, "minDelay": 1, "maxDelay": 5,
                            "eventModel": "bernoulli", "pDelay": p_delay,
                            "durationModel": "gaussian", "gaussMeanRatio": 0.5,
                            "gaussStdRatio": 0.35}}
    path = tmp / "tiny.json"
    path.write_text(json.dumps(spec))
    return path


class Script(NullController):
    """Robots drive to their errand straight along a row or a column (or along a given
    list of cells); the nearest revealed task goes to each free robot at each planning
    point; `delays[t] = {robot: ticks}` injects delays at the start of tick t."""

    def __init__(self, paths: dict[int, list[int]] | None = None,
                 delays: dict[int, dict[int, int]] | None = None,
                 schedule: bool = True) -> None:
        self.paths = {i: list(p) for i, p in (paths or {}).items()}
        self.delays = delays or {}
        self.schedule = schedule
        self.assigned: list[tuple[int, int, int]] = []   # (tick, robot, task)
        self.arrivals: list[tuple[int, int, int]] = []   # (tick, robot, cell)

    def tick_start(self, sim: LeagueSim, t: int) -> None:
        for i, d in self.delays.get(t, {}).items():
            sim.bodies[i].delay = d

    def planning_point(self, sim: LeagueSim, t: int) -> None:
        if not self.schedule:
            return
        for b in sim.bodies:
            if b.task is None and sim.pool:
                best = min(sim.pool, key=lambda k: abs(sim.inst.tasks[k][0] - b.cell))
                sim.assign(b, best, t)
                self.assigned.append((t, b.index, best))

    def next_cell(self, sim: LeagueSim, b: Body) -> int | None:
        path = self.paths.get(b.index)
        if path:
            while path and path[0] == b.cell:
                path.pop(0)
            return path[0] if path else None
        goal = sim.errand_cell(b)
        if goal is None or goal == b.cell:
            return None
        w = sim.inst.width
        (gc, gr), (c, r) = sim.inst.node_xy(goal), sim.inst.node_xy(b.cell)
        if gr != r:
            return b.cell + (w if gr > r else -w)
        return b.cell + (1 if gc > c else -1)

    def request(self, sim: LeagueSim, body: Body, t: int) -> str:
        nxt = self.next_cell(sim, body)
        if nxt is None:
            return WAIT
        rot = rotation_towards(body.heading, heading_of(sim.inst.width, body.cell, nxt))
        return rot or FW

    def tick_end(self, sim: LeagueSim, t: int, arrived: Sequence[Body],
                 finished: Sequence[tuple[Body, int]]) -> None:
        self.arrivals += [(t, b.index, b.cell) for b in arrived]


def make_sim(path: Path) -> LeagueSim:
    inst = load_instance(path)
    return LeagueSim.create(inst, DelayModel(inst.delay, inst.team_size))


def test_rotations_take_the_shorter_way() -> None:
    assert rotation_towards("E", "S") == CR
    assert rotation_towards("E", "N") == CCR
    assert rotation_towards("E", "W") == CR
    assert rotation_towards("N", "N") is None


def test_an_errand_reached_completes_at_the_end_of_the_moves_last_tick(tmp_path: Path) -> None:
    # K = 10: a move started at tick 0 ends at the end of tick 9; two cells: tick 19.
    sim = make_sim(write_instance(tmp_path, ["......"], [0], [[2]], counter=10))
    ctrl = Script()
    sim.run(ctrl, 19)
    assert sim.stats["tasks_finished"] == 0
    assert sim.bodies[0].cell == 2 and sim.bodies[0].moving and sim.bodies[0].count == 9
    sim.tick(ctrl, 19)
    assert sim.finished_ticks == [19]
    assert ctrl.arrivals == [(9, 0, 2), (19, 0, 3)]


def test_cadence_a_robot_done_between_two_points_waits_for_the_next(tmp_path: Path) -> None:
    # K = 2. A 1-tick delay at tick 0 shifts the first move: it ends at tick 2, between
    # the points 2 and 4 (the robot was still moving at point 2). The next task is
    # applied only at point 4, its one-cell move ends at tick 5.
    sim = make_sim(write_instance(tmp_path, ["......"], [0], [[1], [2]], counter=2))
    ctrl = Script(delays={0: {0: 1}})
    sim.run(ctrl, 8)
    assert sim.finished_ticks == [2, 5]
    assert ctrl.assigned == [(0, 0, 0), (4, 0, 1)]
    assert sim.curve(2, 8) == [0, 1, 2, 2]


def test_an_in_place_errand_completes_the_tick_after_its_assignment(tmp_path: Path) -> None:
    # Three tasks where the robot stands: one per planning point, each done on the tick
    # the assignment is applied before (the judge's timestep after the assignment).
    sim = make_sim(write_instance(tmp_path, ["...."], [1], [[1], [1], [1]], counter=2))
    ctrl = Script()
    sim.run(ctrl, 5)
    assert sim.finished_ticks == [0, 2, 4]
    assert sim.stats["errands_in_place"] == 3
    assert [a[0] for a in ctrl.assigned] == [0, 2, 4]


def test_a_delay_mid_move_freezes_the_robot(tmp_path: Path) -> None:
    # K = 10, one cell: without delays it arrives at the end of tick 9. Delayed for 3
    # ticks from tick 4 (4 ticks into the move), it stands still between the two cells
    # and arrives exactly 3 ticks later.
    sim = make_sim(write_instance(tmp_path, ["...."], [0], [[1]], counter=10))
    ctrl = Script(delays={4: {0: 3}})
    seen = []
    for t in range(13):
        sim.tick(ctrl, t)
        seen.append(sim.position(sim.bodies[0])[0])
    assert seen[3:8] == [4, 4, 4, 4, 5]       # frozen during ticks 4, 5, 6
    assert sim.finished_ticks == [12]
    assert sim.stats["forced_waits"] == 0


def test_following_one_cell_behind_on_a_straight_line(tmp_path: Path) -> None:
    # Robot 0 at 1 drives east to 3; robot 1 right behind it at 0 drives east to 2 at
    # the same ticks: allowed (the boxes touch, never overlap).
    sim = make_sim(write_instance(tmp_path, ["....."], [1, 0], [], counter=2))
    ctrl = Script(paths={0: [3, 4], 1: [2, 3]}, schedule=False)
    sim.run(ctrl, 4)
    assert [b.cell for b in sim.bodies] == [4, 3]   # nodes: location + 1
    assert sim.stats["forced_waits"] == 0
    assert sorted(ctrl.arrivals) == [(1, 0, 3), (1, 1, 2), (3, 0, 4), (3, 1, 3)]


def test_entering_a_cell_its_occupant_leaves_sideways_is_a_wait(tmp_path: Path) -> None:
    # 3×3 free grid, K = 2. Robot 0 at the centre (location 4) leaves south to 7;
    # robot 1 west of it (location 3) wants to enter the centre eastwards at the same
    # tick: refused for the K ticks of robot 0's move (2 forced waits), then it goes and
    # arrives 2 ticks late.
    sim = make_sim(write_instance(tmp_path, ["...", "...", "..."], [4, 3], [], counter=2))
    sim.bodies[0].heading = "S"
    ctrl = Script(paths={0: [8], 1: [5]}, schedule=False)
    sim.run(ctrl, 4)
    assert sim.stats["forced_waits"] == 2
    assert sim.bodies[1].forced_waits == 2
    assert sorted(ctrl.arrivals) == [(1, 0, 8), (3, 1, 5)]


def test_never_into_a_robot_that_stays_nor_a_swap(tmp_path: Path) -> None:
    sim = make_sim(write_instance(tmp_path, ["...."], [1, 2], [], counter=2))
    sim.bodies[1].heading = "W"
    # Robot 0 wants 3 (robot 1's cell), robot 1 wants 2 (robot 0's): a swap; both wait.
    ctrl = Script(paths={0: [3], 1: [2]}, schedule=False)
    sim.run(ctrl, 3)
    assert [b.cell for b in sim.bodies] == [2, 3]
    assert sim.stats["forced_waits"] == 6
    # Robot 1 standing still: robot 0 may not enter its cell.
    sim = make_sim(write_instance(tmp_path, ["...."], [1, 2], [], counter=2))
    ctrl = Script(paths={0: [3]}, schedule=False)
    sim.run(ctrl, 4)
    assert sim.bodies[0].cell == 2 and sim.stats["forced_waits"] == 4


def test_a_follower_behind_a_frozen_robot_is_held_too(tmp_path: Path) -> None:
    # K = 4: robot 0 at 1 and robot 1 behind it at 0 both drive east; robot 0 is delayed
    # 2 ticks from tick 1 (mid-move): robot 1 may not run into its box, so it is held
    # too (2 forced waits) and both arrive 2 ticks late, at the end of tick 5.
    sim = make_sim(write_instance(tmp_path, ["....."], [1, 0], [], counter=4))
    ctrl = Script(paths={0: [3], 1: [2]}, delays={1: {0: 2}}, schedule=False)
    sim.run(ctrl, 6)
    assert sim.stats["forced_waits"] == 2
    assert sorted(ctrl.arrivals) == [(5, 0, 3), (5, 1, 2)]


@pytest.fixture
def api() -> Iterator[Api]:
    with TestClient(make_app(demo_map=False)) as client:
        yield Api(http=client)


def test_a_full_run_through_the_adapter(tmp_path: Path, api: Api) -> None:
    # One robot in a 1×6 corridor at location 0 facing east, K = 2, a pool of one task:
    # task 0 at 3: three cells, ticks 0-5, done at tick 5; task 1 at 5 (applied at point
    # 6): two cells, done at tick 9; task 2 at 2 (point 10): a half turn (2 rotations,
    # ticks 10-13), then three cells, done at tick 19. Nothing more to do.
    path = write_instance(tmp_path, ["......"], [0], [[3], [5], [2]], counter=2)
    res = play(load_instance(path), api, ticks=30, marks=10)
    assert res["finished_ticks"] == [5, 9, 19]
    assert res["tasks_finished"] == 3
    assert res["curve"] == [2, 3, 3]
    assert res["routes_committed"] == 3 and res["refusals_409"] == 0
    assert res["conflicts"] == 0 and res["kinematics_errors"] == 0
    assert res["forced_waits"] == 0 and res["release_wait_robot_ticks"] == 0
    assert res["requests"]["POST progress 200"] == 8
    assert res["requests"]["POST clock 200"] == 30
    assert res["rules"].startswith("league (")


def test_the_adapter_with_in_place_errands(tmp_path: Path,
                                                           api: Api) -> None:
    # Two robots: robot 0 at 0, robot 1 at 5 in a 1×6 corridor, K = 2; pool of 2.
    # Task 0 at 5 (robot 1's cell), task 1 at 0 (robot 0's cell). At point 0 robot 0
    # takes the nearest: task 1, in place (done at tick 0); robot 1 takes task 0, in
    # place too (done at tick 0). Tasks 2 (at 4) and 3 (at 1) are revealed: robot 0
    # takes task 3 at point 2 (one cell), robot 1 task 2 (one cell west: a half turn
    # first, 4 ticks, then 2). Robot 0: ticks 2-3, done at 3; robot 1: done at 7.
    path = write_instance(tmp_path, ["......"], [0, 5], [[5], [0], [4], [1]], counter=2)
    res = play(load_instance(path), api, ticks=12, marks=4)
    assert res["errands_in_place"] == 2
    assert res["finished_ticks"] == [0, 0, 3, 7]
    assert res["curve"] == [3, 4, 4]
    assert res["conflicts"] == 0


@pytest.mark.parametrize("scheduler", ["adapter", "hand-over"])
def test_a_free_robot_on_the_errand_takes_the_task_over(tmp_path: Path, api: Api,
                                                          scheduler: str) -> None:
    # A 1×12 corridor, K = 2, two tasks at 5, both revealed. Robot 0 at 0 takes task 0
    # (five cells east: ticks 0-9, done at tick 9); robot 1 at 11 takes task 1, but its
    # goal is held with no end by robot 0's route: refused at points 0, 2, 4 (given back
    # at 4 and, the only task left, taken again at 6), 6, 8. At point 10 robot 0 stands
    # free on 5. `hand-over`: it takes task 1 over, in place, done at tick 10. The
    # adapter's own policy: robot 1 asks again, robot 0 makes way (a move east, ticks
    # 10-11), robot 1 turns round (ticks 10-13) and drives six cells (ticks 14-25):
    # done at tick 25.
    path = write_instance(tmp_path, ["." * 12], [0, 11], [[5], [5]], counter=2, reveal=2)
    res = play(load_instance(path), api, ticks=30, marks=10, make_way=True,
               scheduler=scheduler)
    assert res["conflicts"] == 0
    assert res["refusals_409"] == 5 and res["tasks_given_back"] == 1
    if scheduler == "hand-over":
        assert res["finished_ticks"] == [9, 10]
        assert res["tasks_handed_over"] == 1 and res["errands_in_place"] == 1
    else:
        assert res["finished_ticks"] == [9, 25]
        assert res["tasks_handed_over"] == 0 and res["made_way_routes"] == 1


class DelayedAdapter(Adapter):
    """The adapter, with delays injected by hand: `delays[t] = {robot: ticks}`."""

    def __init__(self, *args: Any, delays: dict[int, dict[int, int]], **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.injected = delays

    def tick_start(self, sim: LeagueSim, t: int) -> None:
        super().tick_start(sim, t)
        for i, d in self.injected.get(t, {}).items():
            sim.bodies[i].delay = d


def test_the_adapter_reports_a_delay_each_tick_it_sees_it(tmp_path: Path, api: Api) -> None:
    # The corridor again, one task at 3, K = 2; the robot is delayed for ticks 0-2.
    # The adapter sees a delay one tick late (ticks 1-3) and reports it each time, with
    # no end (`until: null`), at its start node; it leaves at tick 3 (its first step was
    # released when the route was committed), its report at the next node ends the
    # breakdown, and it arrives 3 ticks late: done at tick 8.
    inst = load_instance(write_instance(tmp_path, ["......"], [0], [[3]], counter=2))
    sim = LeagueSim.create(inst, DelayModel(inst.delay, inst.team_size))
    adapter = DelayedAdapter(inst, api, delays={0: {0: 3}})
    adapter.setup()
    for t in range(12):
        sim.tick(adapter, t)
    assert sim.finished_ticks == [8]
    assert adapter.stats["delays_reported"] == 3
    assert api.counts["POST delay 200"] == 3
    assert api.counts["POST progress 200"] == 3


def test_a_made_way_route_is_driven_and_keeps_the_robot_busy(tmp_path: Path,
                                                             api: Api) -> None:
    # The make-way path (the service's feature is being built): a route response's
    # `made_way` gives robot 1 a route of its own; the harness drives it (released
    # steps only), the robot is not free until its goal, then it is.
    inst = load_instance(write_instance(tmp_path, ["......"], [0, 3], [], counter=2))
    sim = LeagueSim.create(inst, DelayModel(inst.delay, inst.team_size))
    adapter = Adapter(inst, api)
    steps = [{"node": 4, "atime": 0.0}, {"node": 5, "atime": 1.0},
             {"node": 6, "atime": 2.0}]
    adapter.made_way(sim, {"made_way": [{"agv_id": "r1", "start_time": 0.0, "goal": 6,
                                         "steps": steps, "released_until": 1}]}, 0)
    a1, b1 = adapter.agents[1], sim.bodies[1]
    assert a1.kind == "make_way" and a1.en_route and not adapter.free(b1, a1)
    assert adapter.request(sim, b1, 0) == FW
    b1.cell, a1.step = 5, 1          # it got there; step 2 is not released
    adapter.dirty = False            # (nothing to poll: no map on this app)
    assert adapter.request(sim, b1, 2) == WAIT and a1.waited_ticks == 1
    a1.step = 2
    assert adapter.free(b1, a1)


def test_a_deadlock_is_a_wait_for_cycle_that_lasts() -> None:
    """A cycle seen for a moment (a copy of a route read before the answer that ended its
    wait) is counted as seen, not as a deadlock; one that lasts the freeze time is a
    deadlock, counted once however long it lasts."""
    watch = DeadlockWatch(freeze_s=10.0)
    two = {"a": ["b"], "b": ["a"]}
    watch.waits(two, 1.0)
    watch.waits({}, 2.0)  # gone at the next look
    assert (watch.cycles_seen, watch.count) == (1, 0)
    for t in range(3, 30):
        watch.waits({**two, "c": ["c"]} if t >= 5 else two, float(t))
    assert watch.cycles_seen == 3 and sorted(watch.lasting_sizes) == [1, 2]
    assert watch.count == 2
