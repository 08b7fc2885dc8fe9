"""League harness: a League of Robot Runners instance played by the league's own rules
(`bench/league_rules.py`), the service inside them through the league adapter's policy,
over its REST API, in virtual time.

    .venv/bin/python bench/league.py \\
        --instance ../shared/lorr/warehouse_small/warehouse_small_200.json \\
        --ticks 1000 [--scheduler adapter] [--seed S] [--marks 100] \\
        [--server-dir DIR | --url URL] [--make-way] --json FILE

Why: `bench/lifelong.py` counts by rules of our own making; this one follows the judge's
(../shared/lorr/README.md, "The judge"), and is calibrated against its figures for the
service at commit 8708bb3 (356 tasks in 1,000 ticks; see "Calibration" below).

The rules (league_rules.py): ticks; every action (forward one cell, rotate 90°, wait)
takes agentCounter = K ticks; one action = 1 s in the service's model (tick k is time
k / K s). The scheduler and planner are asked only at planning points (every K ticks);
errands complete at the end of the tick at which the robot stands on them (an in-place
errand: the tick after its assignment is applied); delays freeze a robot at once, between
two cells too; robots are 1×1 boxes swept along their moves tick by tick (follow one cell
behind straight on: yes; enter a cell whose occupant leaves it sideways: no, the move
becomes a wait, counted; never into a robot that stays, never a swap).

The adapter's policy (`--scheduler adapter`, the default and the calibrated one):

- Map: the LoRR map as MovingAI text, vehicle speed 1, acceleration/deceleration null,
  rotation_time 1, clearance 0.5, execution "confirmed", release_horizon 3; every robot
  PUT idle at its start facing east (`--make-way`: map `"idle_agvs": "make_way"` and the
  robots `"movable": true`).
- Scheduler, at each planning point: each free robot (no task, no route in progress), in
  robot order, takes the nearest revealed task (grid distance to its first errand; ties:
  the earliest revealed), skipping once the task it last gave back.
- Planner, at each planning point after the scheduler: one route per errand, from where
  the robot stands (`start_time` the point's time, `start_heading` its heading), for
  each robot with a task, no route in progress and not on its errand (an in-place
  errand needs no route: the rules complete it). A 409 (or 503) is asked again at the
  next point; a task refused three times (before its first errand) is given back to the
  pool and the robot avoids it once.
- Executor, every tick: a robot with a route turns in place freely (towards the next
  step's heading, the shorter way, even before that step is released) and starts a
  forward move only when the next step is within the route's `released_until`; else it
  waits (a robot-tick *waiting for a release*). `released_until` is read from every
  response that carries the robot's route and, in a tick in which some robot waits for
  a release after a report, from `GET …/routes`.
- Reports: `POST …/agvs/{id}/progress {node, time, step}` at each node reached (time:
  the end of the move's last tick, (t + 1) / K); `POST …/delay {node, until}` for each
  tick the adapter sees a robot delayed standing at a node of a route in progress
  (calibrated: `until: null`, see below); the map clock `POST /v1/maps/{id}/clock
  {"time": t / K}` at the start of every tick.
- Make-way: a route response's `made_way` (routes of OTHER robots the service moved out
  of the way) replaces those robots' routes; they drive them like any other; a robot
  with such a route is not free until its goal is reached; its own task stays (it gets
  a new route to its errand at a later point).

The WMS's side, for throughput (`--scheduler hand-over`; the league's entries all have a
scheduler of their own, and the service is not involved): before the adapter's choice at
each planning point, a free robot standing on the first errand of a task that another
robot holds but has no route for (refused, asking again) takes that task over, in place;
the other robot chooses again. Most refusals name a robot still driving to the very
cell (two tasks with an errand at one cell): when it gets there, the second task is done
by it in place instead of by a robot driving there after it. The league lets a schedule
re-assign a task whose first errand is not done; no task is split.

Calibration (the service at commit 8708bb3, run from a worktree with `--server-dir`;
warehouse_small_200, 1,000 ticks; the judge: 356 tasks, curve 110, 148, 191, 222, 238,
269, 291, 311, 332, 356). What the README leaves open was settled by running each
reading (`--reading NAME=VALUE`, all in `READINGS`), seed 0 unless said:

- The order of events within a tick: the judge's (`Simulator::move` of the 2026
  start-kit): the planning point, the delay draw, the actions, the footprint check,
  the move, the errand check; `clock` "start" (t / K before the tick) — "end" is the
  same up to one tick.
- `route_at`: "same" (the route is asked at the same planning point, right after the
  scheduler). "next" costs every errand one period: 596 instead of 655 (with
  next-tick delays) and far fewer 409s than the judge's (8,463 vs 12,024): the judge's
  409 volume (≈120 a point, 3 per given-back task) is the "same" reading's.
- `delay_until`: "null", i.e. "not before an unknown time" in the API's own terms (a
  breakdown; the planner is never told the length). The adapter never sends a finite
  `until`; the breakdown ends with the robot's progress report beyond the node. A robot
  whose next step was not released yet when it broke down stays blocked by its own
  breakdown for good (a wait-for cycle of one robot: counted as deadlocks). This is the
  ONLY reading that brings the count near the judge's; every finite one lands near
  twice it: "next-tick" (until = the next tick's time) 655 (seed 1: 646),
  "one-action" (now + 1 s) 693, "null-clear" (null, then a finite `until` when the
  delay is over) 632. The curve's shape (a burst, then ~25 a 100 ticks) is the null
  reading's; the finite ones keep ~60 a 100 ticks to the end.
- `delay_seen`: "after": the adapter, as the judge's executor, reads the robots' state
  before the tick's delay draw, so it sees (and reports) a delay one tick late, for
  as many ticks as it lasts. With "same": 295 (seed 1: a fleet frozen for good, 173).
- Also tried, no help: Manhattan instead of path distance (681), no start_heading
  (598), actions begun only at planning points (600), ties by task id (642), all
  with next-tick delays; route_at next, actions at points, no start_heading and
  delay_seen after together: 531.

The calibrated defaults give 326 tasks (-8 %), curve 106, 167, 197, 219, 249, 270, 286,
298, 307, 326 (every mark within ±15 %: 0.96–1.13 of the judge's); seed 1 gives 293
(-18 %, outside ±10 %). Secondary counts (seed 0) against the judge's: 197 routes 201
(278), 14,618 × 409 (12,024), 4,805 tasks given back (3,911), 172 errands in place
(126), 31,314 robot-ticks waiting for a release (11,723: the robots blocked by their own
breakdown wait to the end), 0 conflicts (0). So the count and curve are calibrated on
the instance's seed, but the mechanism is not pinned down: the judge's release waits
say that its robots were not stuck for good as often as these are.

Output: tasks finished, the curve at every `--marks` ticks, refusals by reason, routes
committed, tasks given back, errands in place, robot-ticks waiting for a release, waits
forced by the footprint rule, delays, conflicts (the executed trajectories checked with
`lifelong_sim.check_executed` at clearance 0.5: the footprint rule is stricter than the
service's clearance-0.5 windows, and a move stretched by a delay or by a frozen robot
ahead is recorded as a later departure at full speed, which is where its box still
overlapped the cell it left), deadlocks (wait-for cycles and frozen stretches, as
lifelong.py), request counts, and a `rules` label.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
for p in (str(ROOT), str(HERE)):
    if p not in sys.path:
        sys.path.insert(0, p)

from harness_api import Api, refusal_kind, route_copy  # noqa: E402
from league_rules import (  # noqa: E402
    FW,
    WAIT,
    Body,
    LeagueSim,
    rotation_towards,
)
from lifelong_sim import (  # noqa: E402
    DeadlockWatch,
    DelayModel,
    Distances,
    ExecRoute,
    ExecStep,
    Instance,
    check_executed,
    heading_of,
    load_instance,
    percentile,
)

from tests.support.serving import ServiceProcess, free_port  # noqa: E402

MAP_ID = "lorr"
FREEZE_S = 10.0          # no robot moves this long while some have work: a deadlock
DROP_AFTER = 3           # refusals before a robot gives its task back
EPS = 1e-6

#: The calibrated readings (the defaults); `--reading NAME=VALUE` tries another.
READINGS: dict[str, tuple[str, ...]] = {
    # "asked at the planning point after assignment": the same point, after the
    # scheduler step ("same"), or the next point ("next").
    "route_at": ("same", "next"),
    # the delay report's `until`: the next tick's time ("next-tick"), now + one action,
    # 1 s ("one-action"), null: unknown, a breakdown until the robot reports beyond the
    # node ("null"), null while delayed and a finite `until` (now) on the first tick
    # after ("null-clear"), or no delay reports at all ("none").
    "delay_until": ("next-tick", "one-action", "null", "null-clear", "none"),
    # the map clock each tick: its start t/K ("start") or its end (t+1)/K ("end").
    "clock": ("start", "end"),
    # the adapter learns of a delay the tick it is drawn ("same") or, as the judge's
    # executor reads the state before the draw, the tick after ("after").
    "delay_seen": ("same", "after"),
    # "nearest (grid distance)": shortest-path length on the grid ("bfs") or the
    # Manhattan distance of the two cells ("manhattan").
    "distance": ("bfs", "manhattan"),
    # the route request's start_heading: the robot's ("robot") or none ("none").
    "start_heading": ("robot", "none"),
    # when a standing robot may begin an action (a forward move or a rotation): at any
    # tick ("any"); only at a planning point ("points"); or once per planning point, at
    # any tick after it (the planner stages one action per robot per point, the
    # executor holds it until released: "staged").
    "action_start": ("any", "points", "staged"),
    # ties between equally near tasks: the earliest revealed (a task given back counts
    # as revealed again, "revealed") or the lowest task id ("id", the judge's task map).
    "ties": ("revealed", "id"),
}
DEFAULT_READINGS = {"route_at": "same", "delay_until": "null", "clock": "start",
                    "delay_seen": "after", "distance": "bfs", "start_heading": "robot",
                    "action_start": "any", "ties": "revealed"}


# -- the API ------------------------------------------------------------------------------
# -- the adapter ----------------------------------------------------------------------------
@dataclass
class Agent:
    """The adapter's side of one robot: its route and its bookkeeping."""

    index: int
    agv_id: str
    route: dict[str, Any] | None = None
    step: int = 0                        # step it stands at (or left, when moving)
    kind: str = "errand"                 # "errand" or "make_way"
    refusals: int = 0
    avoid: int | None = None
    assigned_at: int | None = None
    history: list[ExecRoute] = field(default_factory=list)
    first_route_tick: int | None = None
    waited_ticks: int = 0                # robot-ticks waiting for a release
    delayed_seen: bool = False           # delayed during the last tick
    broken: bool = False                 # (delay_until null…) reported with no end
    staged: bool = False                 # (action_start staged) an action to start

    @property
    def en_route(self) -> bool:
        return self.route is not None and self.step < len(self.route["steps"]) - 1


class Adapter:
    """The league adapter's policy as a `league_rules.Controller`, over an `Api`."""

    def __init__(self, inst: Instance, api: Api, *, readings: dict[str, str] | None = None,
                 make_way: bool = False, release_horizon: int = 3,
                 clearance: float = 0.5, scheduler: str = "adapter") -> None:
        self.inst = inst
        self.api = api
        self.K = inst.agent_counter
        self.readings = dict(DEFAULT_READINGS) | (readings or {})
        for k, v in self.readings.items():
            if k not in READINGS or v not in READINGS[k]:
                raise ValueError(f"unknown reading {k}={v}")
        self.make_way = make_way
        self.scheduler = scheduler
        self.release_horizon = release_horizon
        self.clearance = clearance
        self.dist = Distances(inst)
        self.agents = [Agent(i, f"r{i}") for i in range(len(inst.starts))]
        self.by_id = {a.agv_id: a for a in self.agents}
        self.dirty = True
        self.polled_at = -1
        self.planning_ms: list[float] = []
        self.refusal_reasons: Counter[str] = Counter()
        self.stats: Counter[str] = Counter()
        self.deadlocks = DeadlockWatch(FREEZE_S)
        self.last_move = 0
        self.freeze_stop: float | None = None
        self.stopped_early: str | None = None
        self.sim: LeagueSim | None = None
        self.marks = 0
        self.delayed_now: set[int] = set()
        self.snapshots: list[dict[str, int]] = []

    # -- setup ------------------------------------------------------------------------
    def setup(self) -> None:
        vehicle = {"speed": 1, "acceleration": None, "deceleration": None,
                   "rotation_time": 1, "clearance": self.clearance}
        body: dict[str, Any] = {"id": MAP_ID, "movingai": {"text": self.inst.movingai_text()},
                                "vehicle": vehicle, "execution": "confirmed",
                                "release_horizon": self.release_horizon}
        if self.make_way:
            body["idle_agvs"] = "make_way"
        r = self.api.call("POST", "/v1/maps", "POST maps", body)
        if r.status_code != 201:
            raise SystemExit(f"POST /v1/maps: {r.status_code} {r.text[:500]}")
        for a, node in zip(self.agents, self.inst.starts, strict=True):
            put: dict[str, Any] = {"node": node, "heading": "E", "since": 0}
            if self.make_way:
                put["movable"] = True
            r = self.api.call("PUT", f"/v1/maps/{MAP_ID}/agvs/{a.agv_id}", "PUT agvs", put)
            if r.status_code != 200:
                raise SystemExit(f"PUT agv {a.agv_id}: {r.status_code} {r.text[:300]}")

    def path(self, a: Agent, what: str) -> str:
        return f"/v1/maps/{MAP_ID}/agvs/{a.agv_id}/{what}"

    # -- routes -------------------------------------------------------------------------
    def take_route(self, a: Agent, r: httpx.Response) -> None:
        """A report's response carries the robot's route: replace its copy."""
        try:
            route = r.json().get("route")
        except ValueError:
            return
        if isinstance(route, dict) and route.get("steps") and a.route is not None and \
                abs(route["start_time"] - a.route["start_time"]) < EPS:
            a.route = route_copy(route)

    def start_route(self, a: Agent, body: Body, route: dict[str, Any], t: int,
                    kind: str) -> None:
        if route["steps"][0]["node"] != body.cell:
            raise SystemExit(f"{a.agv_id}: route starts at {route['steps'][0]['node']}, "
                             f"robot at {body.cell}")
        a.route, a.step, a.kind = route_copy(route), 0, kind
        if a.first_route_tick is None:
            a.first_route_tick = t
        a.history.append(ExecRoute(a.agv_id, t, body.heading, [ExecStep(body.cell, t)]))

    def made_way(self, sim: LeagueSim, route: dict[str, Any], t: int) -> None:
        """Routes of other robots the service moved out of the way: drive them too."""
        for other in route.get("made_way") or []:
            a = self.by_id.get(str(other.get("agv_id")))
            if a is None or not other.get("steps"):
                self.stats["made_way_unknown"] += 1
                continue
            body = sim.bodies[a.index]
            if body.moving:
                self.stats["made_way_while_moving"] += 1
                continue
            self.stats["made_way_routes"] += 1
            self.start_route(a, body, other, t, "make_way")

    def ask_route(self, sim: LeagueSim, body: Body, a: Agent, t: int) -> None:
        goal = sim.errand_cell(body)
        assert goal is not None
        r = self.api.call("POST", f"/v1/maps/{MAP_ID}/routes", "POST routes",
                          {"agv_id": a.agv_id, "start": body.cell, "goal": goal,
                           "start_time": t / self.K,
                           "start_heading": body.heading
                           if self.readings["start_heading"] == "robot" else None})
        if r.status_code == 201:
            self.dirty = True
            route = r.json()
            self.planning_ms.append(float(route.get("stats", {}).get("planning_ms", 0.0)))
            if "released_until" not in route:
                raise SystemExit("routes carry no 'released_until': the league adapter "
                                 "drives by the release only")
            self.start_route(a, body, route, t, "errand")
            a.refusals = 0
            self.made_way(sim, route, t)
        elif r.status_code in (409, 503):
            self.stats[f"refusals_{r.status_code}"] += 1
            with contextlib.suppress(ValueError, AttributeError):
                self.refusal_reasons[refusal_kind(r.json().get("detail", ""))] += 1
            a.refusals += 1
            if a.refusals >= DROP_AFTER and body.errand == 0:
                a.avoid = sim.give_back(body)
                a.refusals = 0
        else:
            self.api.unexpected("routes", r)

    def poll_routes(self, t: int) -> None:
        r = self.api.call("GET", f"/v1/maps/{MAP_ID}/routes", "GET routes")
        self.dirty = False
        self.polled_at = t
        if r.status_code != 200:
            self.api.unexpected("list routes", r)
            return
        for route in r.json()["items"]:
            a = self.by_id.get(route["agv_id"])
            if a is not None and a.route is not None and \
                    abs(route["start_time"] - a.route["start_time"]) < EPS and \
                    route["goal"] == a.route["goal"]:
                a.route = route_copy(route)

    # -- the controller ---------------------------------------------------------------
    def tick_start(self, sim: LeagueSim, t: int) -> None:
        self.sim = sim
        now = t if self.readings["clock"] == "start" else t + 1
        r = self.api.call("POST", f"/v1/maps/{MAP_ID}/clock", "POST clock",
                          {"time": now / self.K})
        if r.status_code != 200:
            self.api.unexpected("clock", r)
        self.dirty = True

    def free(self, body: Body, a: Agent) -> bool:
        return body.task is None and not a.en_route and body.kind is None

    def claimed(self, sim: LeagueSim) -> set[int]:
        """Cells a route to would be refused now (`free-goals`): the goals of the routes in
        progress, the errands of tasks assigned (whoever gets there first parks there),
        and, unless idle robots make way, where the robots stand."""
        out: set[int] = set()
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if a.en_route and a.route is not None:
                out.add(int(a.route["steps"][-1]["node"]))
            cell = sim.errand_cell(body) if body.task is not None else None
            if cell is not None:
                out.add(cell)
            if not self.make_way:
                out.add(body.cell)
        return out

    def hand_over(self, sim: LeagueSim, t: int) -> None:
        """`hand-over`: a free robot standing on the first errand of a task that another
        robot holds but is not driving to (refused, waiting to ask again) takes the task
        over, in place; the other robot chooses again. The league's scheduler may change
        the assignment of a task whose first errand is not done; the service is not
        involved (the WMS's side)."""
        waiting: dict[int, list[Body]] = {}
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if body.task is not None and body.errand == 0 and not a.en_route \
                    and body.kind is None:
                cell = sim.errand_cell(body)
                if cell is not None and cell != body.cell:
                    waiting.setdefault(cell, []).append(body)
        if not waiting:
            return
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if not self.free(body, a) or body.moving or not waiting.get(body.cell):
                continue
            holder = waiting[body.cell].pop(0)
            task = sim.give_back(holder, counted=False)
            sim.assign(body, task, t)
            self.agents[holder.index].refusals = 0
            a.avoid, a.refusals, a.assigned_at = None, 0, t
            self.stats["handed_over"] += 1

    def planning_point(self, sim: LeagueSim, t: int) -> None:
        if self.scheduler == "hand-over":
            self.hand_over(sim, t)
        claimed = self.claimed(sim) if self.scheduler in ("free-goals", "prefer-free") \
            else set()
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if not self.free(body, a) or not sim.pool:
                continue
            choices = [k for k in sim.pool if k != a.avoid] or sim.pool
            if claimed:
                # The WMS's side (fair game): a task whose first errand a route would be
                # refused at waits for a robot that can have it.
                free = [k for k in choices if self.inst.tasks[k][0] not in claimed
                        or self.inst.tasks[k][0] == body.cell]
                if not free and self.scheduler == "free-goals":
                    continue
                # prefer-free: where every revealed task's errand is claimed, the nearest
                # all the same (a robot left idle finishes nothing either).
                choices = free or choices
            if self.readings["ties"] == "id":
                best = min(choices, key=lambda k: (self.distance(self.inst.tasks[k][0],
                                                                 body.cell), k))
            else:
                best = min(choices, key=lambda k: self.distance(self.inst.tasks[k][0],
                                                                body.cell))
            sim.assign(body, best, t)
            a.avoid, a.refusals, a.assigned_at = None, 0, t
            if claimed:
                claimed.add(self.inst.tasks[best][0])
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if body.task is None or a.en_route or body.kind is not None:
                continue
            if sim.errand_cell(body) == body.cell:
                continue  # in place: the rules complete it, no route needed
            if self.readings["route_at"] == "next" and a.assigned_at == t:
                continue
            self.ask_route(sim, body, a, t)
        for a in self.agents:
            a.staged = a.en_route

    def distance(self, a: int, b: int) -> int:
        if self.readings["distance"] == "bfs":
            return self.dist.table(a)[b]
        (ca, ra), (cb, rb) = self.inst.node_xy(a), self.inst.node_xy(b)
        return abs(ca - cb) + abs(ra - rb)

    def delayed(self, sim: LeagueSim, bodies: Sequence[Body], t: int) -> None:
        mode = self.readings["delay_until"]
        self.delayed_now = {b.index for b in bodies}
        if self.readings["delay_seen"] == "same":
            seen = self.delayed_now
        else:  # the judge's executor reads the state before this tick's draw
            seen = {a.index for a in self.agents if a.delayed_seen}
        if mode == "null-clear":
            for a in self.agents:
                if a.broken and a.index not in seen and a.en_route:
                    # the delay is over: a finite `until` ends the breakdown
                    a.broken = False
                    self.post_delay(a, sim.bodies[a.index].cell, t / self.K)
        for i in sorted(seen):
            body, a = sim.bodies[i], self.agents[i]
            if body.moving or not a.en_route:
                continue
            self.stats["delay_ticks_at_a_route_node"] += 1
            if mode == "none":
                continue
            if mode in ("null", "null-clear"):
                a.broken = True
                self.post_delay(a, body.cell, None)
            else:
                self.post_delay(a, body.cell, (t + 1) / self.K if mode == "next-tick"
                                else t / self.K + 1.0)

    def post_delay(self, a: Agent, node: int, until: float | None) -> None:
        r = self.api.call("POST", self.path(a, "delay"), "POST delay",
                          {"node": node, "until": until})
        self.dirty = True
        if r.status_code == 200:
            self.stats["delays_reported"] += 1
            self.take_route(a, r)
        else:
            self.api.unexpected("delay", r)

    def released(self, a: Agent) -> bool:
        assert a.route is not None
        return a.step + 1 <= int(a.route["released_until"] or 0)

    def request(self, sim: LeagueSim, body: Body, t: int) -> str:
        a = self.agents[body.index]
        if not a.en_route:
            return WAIT
        start = self.readings["action_start"]
        if (start == "points" and t % self.K) or (start == "staged" and not a.staged):
            return WAIT
        assert a.route is not None
        nxt = a.route["steps"][a.step + 1]["node"]
        rot = rotation_towards(body.heading, heading_of(self.inst.width, body.cell, nxt))
        if rot is not None:
            return rot
        if not self.released(a) and self.dirty and self.polled_at != t:
            self.poll_routes(t)
        if self.released(a):
            return FW
        a.waited_ticks += 1
        return WAIT

    def tick_end(self, sim: LeagueSim, t: int, arrived: Sequence[Body],
                 finished: Sequence[tuple[Body, int]]) -> None:
        K = self.K
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if a.staged and body.started_tick == t:
                a.staged = False
        for a in self.agents:
            a.delayed_seen = a.index in self.delayed_now
        for body in arrived:
            a = self.agents[body.index]
            self.last_move = t
            assert a.route is not None and a.en_route
            a.step += 1
            a.broken = False
            node = a.route["steps"][a.step]["node"]
            if node != body.cell:
                raise SystemExit(f"{a.agv_id} drove to {body.cell}, its route says {node}")
            steps = a.history[-1].steps
            steps[-1].d, steps[-1].h_out = t + 1 - K, body.heading
            steps.append(ExecStep(body.cell, t + 1, h_in=body.heading))
            r = self.api.call("POST", self.path(a, "progress"), "POST progress",
                              {"node": body.cell, "time": (t + 1) / K, "step": a.step})
            self.dirty = True
            if r.status_code == 200:
                self.take_route(a, r)
            else:
                self.api.unexpected("progress", r)
        if finished:
            self.last_move = t
        if self.marks and (t + 1) % self.marks == 0:
            self.snapshots.append(self.snapshot(sim, t + 1))
        self.watch(sim, t)

    def snapshot(self, sim: LeagueSim, tick: int) -> dict[str, int]:
        """What the robots are doing at a mark."""
        out: Counter[str] = Counter()
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if a.en_route:
                out["en_route"] += 1
            elif body.task is not None:
                out["task_no_route"] += 1
            else:
                out["free"] += 1
        return {"tick": tick, **out, "pool": len(sim.pool)}

    # -- deadlocks ----------------------------------------------------------------------
    def watch(self, sim: LeagueSim, t: int) -> None:
        """Wait-for cycles (once a second) and a frozen fleet, as lifelong.py."""
        if (t + 1) % self.K:
            return
        graph: dict[str, list[str]] = {}
        for body, a in zip(sim.bodies, self.agents, strict=True):
            if a.en_route and body.kind is None and not self.released(a):
                assert a.route is not None
                graph[a.agv_id] = [w["agv_id"] for w in a.route.get("waiting_for") or []
                                   if w.get("agv_id")]
        self.deadlocks.waits(graph, (t + 1) / self.K)
        busy = any(b.task is not None for b in sim.bodies) or bool(sim.pool)
        self.stopped_early = self.deadlocks.still(busy, self.last_move / self.K,
                                                  t / self.K, self.freeze_stop)

    # -- results --------------------------------------------------------------------------
    def executed(self, sim: LeagueSim, end: int
                 ) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[str | None]]:
        routes, holders, headings = [], [], []
        K = self.K
        for a, body in zip(self.agents, sim.bodies, strict=True):
            holders.append({"holder": a.agv_id, "node": self.inst.starts[a.index],
                            "start": 0.0,
                            "end": math.inf if a.first_route_tick is None
                            else a.first_route_tick / K})
            for k, ex in enumerate(a.history):
                projected = None
                if k == len(a.history) - 1 and body.moving:
                    arrive = end + (K - body.count) + max(0, body.delay)
                    ex.steps[-1].d, ex.steps[-1].h_out = arrive - K, body.heading
                    projected = ExecStep(body.target(self.inst.width), arrive,
                                         h_in=body.heading)
                routes.append(ex.as_route(K, projected))
                headings.append(ex.start_heading)
        return routes, holders, headings


def rules_label(readings: dict[str, str], make_way: bool, scheduler: str = "adapter") -> str:
    r = readings
    choice = {
        "adapter": "nearest revealed task per free robot",
        "free-goals": "nearest revealed task whose errand no route, task or (hold) robot "
                      "claims",
        "prefer-free": "nearest revealed task whose errand no route, task or (hold) robot "
                       "claims, else the nearest",
        "hand-over": "a free robot on the errand of a task held by a robot with no route "
                     "in progress takes it over; else the nearest revealed task",
    }[scheduler]
    return ("league (ticks; every action agentCounter ticks; planning points every "
            "agentCounter ticks; errands done at the end of the tick the robot stands on "
            "them, in place the tick after assignment; delays freeze at once, mid-move "
            "too; 1x1 boxes swept tick by tick) + adapter (" + choice + " in robot order; one "
            "route per errand asked at the "
            f"{'same point after assignment' if r['route_at'] == 'same' else 'next point'}"
            "; 409 asked again at the next point, given back after 3, avoided once; "
            "forward only within released_until, turns freely; progress at each node; "
            f"delay each delayed tick at a route node, until="
            f"{r['delay_until']} (seen {r['delay_seen']}); clock at each tick's "
            f"{r['clock']}{'; make-way' if make_way else ''})")


def play(inst: Instance, api: Api, *, ticks: int, seed: int | None = None,
         p_delay: float | None = None, readings: dict[str, str] | None = None,
         make_way: bool = False, marks: int = 100, freeze_stop: float | None = None,
         verbose: bool = False, check: bool = True, scheduler: str = "adapter"
         ) -> dict[str, Any]:
    """One run of the league's rules with the adapter over `api`: the result dict."""
    began = time.perf_counter()
    config = dict(inst.delay)
    if p_delay is not None:
        config["pDelay"] = p_delay
    delays = DelayModel(config, inst.team_size, seed)
    sim = LeagueSim.create(inst, delays)
    adapter = Adapter(inst, api, readings=readings, make_way=make_way, scheduler=scheduler)
    adapter.freeze_stop = freeze_stop
    adapter.marks = marks
    adapter.setup()
    ticks_run = 0
    for t in range(ticks):
        sim.tick(adapter, t)
        ticks_run = t + 1
        if adapter.stopped_early:
            print("STOP: " + adapter.stopped_early, flush=True)
            break
        if verbose and (t + 1) % (10 * inst.agent_counter) == 0:
            print(f"t={(t + 1) / inst.agent_counter:.0f} s tasks "
                  f"{sim.stats['tasks_finished']} wall {time.perf_counter() - began:.1f} s",
                  flush=True)
    wall = time.perf_counter() - began
    K = inst.agent_counter
    checked: dict[str, Any] = {"conflicts": None, "by_kind": None, "examples": [],
                               "kinematics_errors": None, "kinematics_examples": [],
                               "node_windows": None, "lane_windows": None}
    check_s = 0.0
    if check:
        routes, holders, headings = adapter.executed(sim, ticks_run)
        c0 = time.perf_counter()
        checked = check_executed(inst, 0.5, 1.0, routes, holders, headings)
        check_s = time.perf_counter() - c0
    st, ast = sim.stats, adapter.stats
    waited = sum(a.waited_ticks for a in adapter.agents)
    return {
        "rules": rules_label(adapter.readings, make_way, scheduler),
        "readings": adapter.readings,
        "instance": str(inst.path), "ticks": ticks, "ticks_run": ticks_run,
        "agent_counter": K, "robots": len(sim.bodies), "scheduler": scheduler,
        "make_way": make_way,
        "tasks_finished": st["tasks_finished"],
        "curve_every": marks,
        "curve": sim.curve(marks, ticks_run),
        "finished_ticks": sim.finished_ticks,
        "snapshots": adapter.snapshots,
        "tasks_assigned": st["tasks_assigned"],
        "tasks_given_back": st["tasks_given_back"],
        "errands_done": st["errands_done"],
        "errands_in_place": st["errands_in_place"],
        "routes_committed": len(adapter.planning_ms),
        "refusals_409": ast["refusals_409"],
        "refusals_503": ast["refusals_503"],
        "refusal_reasons": dict(adapter.refusal_reasons.most_common(10)),
        "release_wait_robot_ticks": waited,
        "forced_waits": st["forced_waits"],
        "moves": st["moves"], "rotations": st["rotations"],
        "delays": st["delays"], "delay_ticks": st["delay_ticks"],
        "delay_ticks_at_a_route_node": ast["delay_ticks_at_a_route_node"],
        "delays_reported": ast["delays_reported"],
        "delay_model": delays.describe(),
        "made_way_routes": ast["made_way_routes"],
        "tasks_handed_over": ast["handed_over"],
        "conflicts": checked["conflicts"], "conflicts_by_kind": checked["by_kind"],
        "conflict_examples": checked["examples"][:10],
        "kinematics_errors": checked["kinematics_errors"],
        "kinematics_examples": checked["kinematics_examples"][:10],
        "deadlocks": adapter.deadlocks.count,
        "deadlock_cycles": adapter.deadlocks.cycles_seen,
        "deadlock_cycle_sizes": adapter.deadlocks.lasting_sizes,
        "wait_cycles_seen_sizes": adapter.deadlocks.cycle_sizes,
        "freezes": adapter.deadlocks.freezes,
        "stopped_early": adapter.stopped_early,
        "planning_ms_p50": percentile(adapter.planning_ms, 50),
        "planning_ms_p99": percentile(adapter.planning_ms, 99),
        "wall_s": wall, "http_s": api.seconds, "check_s": check_s,
        "requests": dict(sorted(api.counts.items())),
        "requests_total": sum(api.counts.values()),
        "unexpected_responses": api.errors,
    }


#: The judge's figures (../shared/lorr/README.md) for the service at commit 8708bb3.
LEAGUE: dict[str, Any] = {"tasks": 356, "curve": [110, 148, 191, 222, 238, 269, 291, 311, 332, 356],
          "routes_201": 278, "refusals_409": 12024, "given_back": 3911,
          "release_wait_robot_ticks": 11723, "errands_in_place": 126}


def table(res: dict[str, Any]) -> str:
    rows = [
        ("instance", Path(res["instance"]).name),
        ("ticks", f"{res['ticks_run']} (agentCounter {res['agent_counter']}), "
                  f"{res['robots']} robots"),
        ("tasks finished", str(res["tasks_finished"])),
        (f"curve (every {res['curve_every']})", ", ".join(map(str, res["curve"]))),
        ("routes committed / 409 / 503", f"{res['routes_committed']} / "
                                         f"{res['refusals_409']} / {res['refusals_503']}"),
        ("tasks given back", str(res["tasks_given_back"])),
        ("errands in place", str(res["errands_in_place"])),
        ("release wait (robot-ticks)", str(res["release_wait_robot_ticks"])),
        ("footprint-forced waits", str(res["forced_waits"])),
        ("delays", f"{res['delays']} ({res['delay_ticks']} ticks; "
                   f"{res['delays_reported']} reports)"),
        ("conflicts", f"{res['conflicts']} {res['conflicts_by_kind']}; kinematics "
                      f"{res['kinematics_errors']}"),
        ("deadlocks", f"{res['deadlocks']} (cycles lasting ≥ 10 s "
                      f"{len(res['deadlock_cycle_sizes'])} of {res['deadlock_cycles']} seen, "
                      f"freezes {len(res['freezes'])})"),
        ("wall s (http s)", f"{res['wall_s']:.1f} ({res['http_s']:.1f})"),
        ("requests", f"{res['requests_total']}: " + ", ".join(
            f"{k} ×{v}" for k, v in res["requests"].items())),
    ]
    if res["stopped_early"]:
        rows.append(("STOPPED EARLY", res["stopped_early"]))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--instance", required=True, type=Path)
    parser.add_argument("--ticks", type=int, required=True)
    parser.add_argument("--scheduler",
                        choices=("adapter", "free-goals", "prefer-free", "hand-over"),
                        default="adapter",
                        help="task choice: the league adapter's (nearest revealed task, "
                        "the calibrated one), or free-goals (the nearest whose first "
                        "errand no route in progress, no assigned task and, without "
                        "make-way, no robot holds: the WMS's side, not the service's), "
                        "or prefer-free (that one where there is one, else the nearest), "
                        "or hand-over (a free robot standing on the errand of a task "
                        "another robot holds but has no route for takes it over; else "
                        "the adapter's choice)")
    parser.add_argument("--seed", type=int, default=None,
                        help="delay generator seed (default: delayConfig's seed)")
    parser.add_argument("--p-delay", type=float, default=None,
                        help="override delayConfig's pDelay (0: no delays)")
    parser.add_argument("--marks", type=int, default=100, help="curve every this many ticks")
    parser.add_argument("--reading", action="append", default=[], metavar="NAME=VALUE",
                        help="try another reading of an ambiguity: " + "; ".join(
                            f"{k}: {'|'.join(v)}" for k, v in READINGS.items()))
    parser.add_argument("--make-way", action="store_true",
                        help="map idle_agvs make_way, robots movable (a feature being built)")
    parser.add_argument("--freeze-stop", type=float, default=None,
                        help="stop when no robot moved for this many simulated seconds "
                        "(default: never; the judge plays every tick)")
    parser.add_argument("--no-check", action="store_true",
                        help="skip the executed-trajectory check")
    parser.add_argument("--url", default=None,
                        help="use this running server instead of starting one")
    parser.add_argument("--server-dir", type=Path, default=None,
                        help="start the server from this checkout's app/ (uvicorn "
                        "--app-dir; the editable install's import redirect is switched "
                        "off for it; default: this repository)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args()
    readings: dict[str, str] = {}
    for item in args.reading:
        k, _, v = item.partition("=")
        readings[k] = v
    inst = load_instance(args.instance)
    service = None
    env = {"AGV_DEMO_MAP": "false", "AGV_STATE_PATH": ""}
    if args.url is None:
        cmd = None
        port = None
        if args.server_dir is not None:
            port = free_port()
            cmd = [sys.executable, "-m", "uvicorn", "--app-dir",
                   str(args.server_dir.resolve()), "app.main:app", "--host", "127.0.0.1",
                   "--port", str(port), "--log-level", "warning",
                   "--timeout-graceful-shutdown", "1"]
            # The editable install (scikit-build-core) redirects `app` to this
            # repository before sys.path is looked at; its marker switches that off.
            build = sorted((ROOT / "build").glob("cp*"))
            if build:
                env["SKBUILD_EDITABLE_SKIP"] = str(build[0])
        service = ServiceProcess(cmd, env=env, port=port)
    began = time.perf_counter()
    try:
        url = args.url or service.wait()  # type: ignore[union-attr]
        api = Api(url)
        if args.server_dir is not None:
            print(f"server from {args.server_dir.resolve()}", flush=True)
        print(f"{inst.name}: {len(inst.starts)} robots, {len(inst.tasks)} tasks, pool "
              f"{inst.reveal}, {args.ticks} ticks, agentCounter {inst.agent_counter}; "
              f"server {url}", flush=True)
        try:
            res = play(inst, api, ticks=args.ticks, seed=args.seed, p_delay=args.p_delay,
                       readings=readings, make_way=args.make_way, marks=args.marks,
                       scheduler=args.scheduler,
                       freeze_stop=args.freeze_stop, verbose=args.verbose,
                       check=not args.no_check)
        finally:
            api.close()
    finally:
        if service is not None:
            service.stop()
    res["server"] = args.url or str((args.server_dir or ROOT).resolve())
    res["total_wall_s"] = time.perf_counter() - began
    if inst.name == "warehouse_small_200" and args.ticks == 1000:
        res["league"] = LEAGUE
    print(table(res))
    if "league" in res:
        print("league      ", ", ".join(map(str, LEAGUE["curve"])))
        print("ratio       ", ", ".join(f"{a / b:.2f}" for a, b in
                                         zip(res["curve"], LEAGUE["curve"], strict=False)))
    if res["unexpected_responses"]:
        print("unexpected responses (first):", *res["unexpected_responses"][:5], sep="\n  ")
    if res["conflict_examples"]:
        print("conflicts (first):", *res["conflict_examples"][:5], sep="\n  ")
    print("refusals:", json.dumps(res["refusal_reasons"], indent=1, ensure_ascii=False))
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
