"""Lifelong benchmark: a League of Robot Runners instance played through the REST API of a
real uvicorn server, in virtual time, with the instance's execution delays.

    .venv/bin/python bench/lifelong.py \\
        --instance ../shared/lorr/warehouse_small/warehouse_small_200.json \\
        --ticks 1000 [--mode confirmed|timetable] [--seed S] [--clearance C] --json FILE

Time is ticks of 1/agentCounter s (one action = 1 s, one cell = 1 m). The map is
registered with the LoRR vehicle (speed 1, instantaneous speed change, 1 s per 90°), the
robots idle at their starts facing east; a pool of round(numTasksReveal × teamSize)
revealed tasks (each finished task reveals the next of the file), a free robot takes the
nearest (grid distance); each errand is one route from where the robot stands.

Robots drive EAGERLY within the route's `released_until` (re-read from every response that
carries the route and, while some robot waits for a release, from `GET …/routes`), report
progress at every node, and report delays (`…/delay`) at the node where they take effect.
When the server's routes carry no `released_until` (the v1 API), robots follow the
timetable instead (leave each step at its `dtime`, or later when delayed): the output says
`"release": false`. Likewise the map fields `execution`/`release_horizon` are dropped on a
422 for them, progress falls back to `{"node"}` on a 422 for `time`/`step`, and delays are
not reported when the server has no delay endpoint; the output lists every fallback.

The executed trajectories are checked with `tests/support/checker.py` (robots' actual arrival and
departure times, one route per errand, clearance 0.5 confirmed / 1.0 timetable unless
--check-clearance); deadlocks are cycles of `waiting_for` and stretches of 10+ simulated
seconds in which no robot moves while some have work (a run frozen for --freeze-stop
seconds stops early).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from collections import Counter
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
    quarter_turns,
)

from tests.support.serving import ServiceProcess, free_port  # noqa: E402

MAP_ID = "lorr"
FREEZE_S = 10.0          # no robot moves this long while some have work: a deadlock
RETRY_S = 1.0            # a refused route is asked again this much later
DROP_AFTER = 3           # refusals before a robot gives its task back
EPS = 1e-6


# -- the API ------------------------------------------------------------------------------
def _error_locs(r: httpx.Response) -> list[tuple[str, str, str]]:
    """(last loc element, type, msg) of each validation error of a 422."""
    try:
        errors = r.json().get("errors") or []
    except ValueError:
        return []
    out = []
    for e in errors:
        loc = e.get("loc") or []
        out.append((str(loc[-1]) if loc else "", str(e.get("type", "")), str(e.get("msg", ""))))
    return out


# -- robots -------------------------------------------------------------------------------
@dataclass
class Robot:
    index: int
    agv_id: str
    node: int
    heading: str = "E"
    route: dict[str, Any] | None = None      # the robot's copy of its route
    step: int = 0                            # step it stands at (or left, when moving)
    moving: bool = False
    arrive_tick: int = 0
    free_tick: int = 0                       # may leave its node from this tick on
    delay_end: int = 0                       # delayed until this tick
    pending_delay: int = 0                   # ticks of a delay begun between nodes
    task: int | None = None
    errand: int = 0                          # next errand of its task
    refusals: int = 0
    retry_tick: int = 0
    avoid: int | None = None                 # the task it gave back last
    history: list[ExecRoute] = field(default_factory=list)
    first_route_tick: int | None = None
    waited_ticks: int = 0                    # ticks spent waiting for a release

    @property
    def en_route(self) -> bool:
        """Holds a route whose goal it has not reached."""
        return self.route is not None and self.step < len(self.route["steps"]) - 1


class Run:
    def __init__(self, inst: Instance, api: Api, args: argparse.Namespace) -> None:
        self.inst = inst
        self.api = api
        self.args = args
        self.per_s = inst.agent_counter
        self.mode = args.mode
        self.clearance = args.clearance
        self.dist = Distances(inst)
        config = dict(inst.delay)
        if args.p_delay is not None:
            config["pDelay"] = args.p_delay
        self.delays = DelayModel(config, inst.team_size, args.seed)
        self.robots = [Robot(i, f"r{i}", n) for i, n in enumerate(inst.starts)]
        self.by_id = {r.agv_id: r for r in self.robots}
        self.next_task = 0
        self.pool: list[int] = []
        self.release: bool | None = None        # the API has released_until
        self.progress_full = True               # {"node", "time", "step"} accepted
        self.delay_endpoint = False
        self.map_fields_omitted: list[str] = []
        self.dirty = True                       # a POST since the last GET …/routes
        self.planning_ms: list[float] = []
        self.refusal_reasons: Counter[str] = Counter()
        self.stats: Counter[str] = Counter()
        self.deadlocks = DeadlockWatch(FREEZE_S)
        self.last_move = 0
        self.stopped_early: str | None = None
        self.ticks_run = 0

    # -- setup ------------------------------------------------------------------------
    def setup(self) -> None:
        api, inst = self.api, self.inst
        spec = api.http.get("/openapi.json").json()
        self.delay_endpoint = any(p.endswith("/agvs/{agv_id}/delay") for p in spec["paths"])
        vehicle = {"speed": 1, "acceleration": None, "deceleration": None,
                   "rotation_time": 1, "clearance": self.clearance}
        body: dict[str, Any] = {"id": MAP_ID, "movingai": {"text": inst.movingai_text()},
                                "vehicle": vehicle, "execution": self.mode,
                                "release_horizon": self.args.release_horizon}
        r = api.call("POST", "/v1/maps", "POST maps", body)
        if r.status_code == 422:
            bad = {loc for loc, _, _ in _error_locs(r)} & {"execution", "release_horizon"}
            if bad:
                self.map_fields_omitted = ["execution", "release_horizon"]
                for k in self.map_fields_omitted:
                    body.pop(k)
                print(f"note: the server answered 422 for {sorted(bad)}: map registered "
                      "without 'execution' and 'release_horizon'", flush=True)
                r = api.call("POST", "/v1/maps", "POST maps", body)
        if r.status_code != 201:
            raise SystemExit(f"POST /v1/maps: {r.status_code} {r.text[:500]}")
        for rb in self.robots:
            r = api.call("PUT", f"/v1/maps/{MAP_ID}/agvs/{rb.agv_id}", "PUT agvs",
                         {"node": rb.node, "heading": rb.heading, "since": 0})
            if r.status_code != 200:
                raise SystemExit(f"PUT agv {rb.agv_id}: {r.status_code} {r.text[:300]}")
        for _ in range(min(inst.reveal, len(inst.tasks))):
            self.reveal()

    def reveal(self) -> None:
        if self.next_task < len(self.inst.tasks):
            self.pool.append(self.next_task)
            self.next_task += 1

    # -- reports ----------------------------------------------------------------------
    def path(self, rb: Robot, what: str) -> str:
        return f"/v1/maps/{MAP_ID}/agvs/{rb.agv_id}/{what}"

    def take_route(self, rb: Robot, r: httpx.Response) -> None:
        """The response carries the robot's route: replace its copy."""
        try:
            route = r.json().get("route")
        except ValueError:
            return
        if isinstance(route, dict) and route.get("steps"):
            rb.route = route_copy(route)

    def report_progress(self, rb: Robot, t: int) -> None:
        body: dict[str, Any] = {"node": rb.node}
        if self.progress_full:
            body |= {"time": t / self.per_s, "step": rb.step}
        r = self.api.call("POST", self.path(rb, "progress"), "POST progress", body)
        if r.status_code == 422 and self.progress_full and any(
                typ == "extra_forbidden" or "exactly one" in msg
                for _, typ, msg in _error_locs(r)):
            self.progress_full = False
            print("note: the server answered 422 for progress {node, time, step}: "
                  "reporting {node} only", flush=True)
            r = self.api.call("POST", self.path(rb, "progress"), "POST progress",
                              {"node": rb.node})
        self.dirty = True
        if r.status_code == 200:
            self.take_route(rb, r)
        else:
            self.api.unexpected("progress", r)

    def report_delay(self, rb: Robot, until_tick: int) -> None:
        self.stats["delays_at_a_route_node"] += 1
        if not self.delay_endpoint:
            return
        r = self.api.call("POST", self.path(rb, "delay"), "POST delay",
                          {"node": rb.node, "until": until_tick / self.per_s})
        self.dirty = True
        if r.status_code == 200:
            self.stats["delays_reported"] += 1
            self.take_route(rb, r)
        elif r.status_code in (404, 405) and r.json().get("detail") in (
                "Not Found", "Method Not Allowed"):
            self.delay_endpoint = False
        else:
            self.api.unexpected("delay", r)

    # -- one tick -----------------------------------------------------------------------
    def rotation_ticks(self, rb: Robot) -> int:
        assert rb.route is not None
        steps = rb.route["steps"]
        if rb.step >= len(steps) - 1:
            return 0
        out = heading_of(self.inst.width, steps[rb.step]["node"], steps[rb.step + 1]["node"])
        return quarter_turns(rb.heading, out) * self.per_s

    def delays_begin(self, t: int) -> None:
        candidates = [rb.index for rb in self.robots
                      if rb.delay_end <= t and rb.pending_delay == 0]
        for i, d in self.delays.draw(candidates):
            rb = self.robots[i]
            self.stats["delays"] += 1
            self.stats["delay_ticks"] += d
            if rb.moving:
                rb.pending_delay = d       # takes effect at the next node
                continue
            rb.delay_end = t + d
            rb.free_tick = max(rb.free_tick, t) + d
            if rb.en_route:
                self.report_delay(rb, rb.delay_end)

    def arrivals(self, t: int) -> None:
        for rb in self.robots:
            if not rb.moving or rb.arrive_tick != t:
                continue
            assert rb.route is not None
            steps = rb.route["steps"]
            prev = rb.node
            rb.step += 1
            rb.node = steps[rb.step]["node"]
            rb.heading = heading_of(self.inst.width, prev, rb.node)
            rb.moving = False
            rb.history[-1].steps.append(ExecStep(rb.node, t, h_in=rb.heading))
            self.last_move = t
            rb.free_tick = t
            if rb.pending_delay:
                rb.delay_end = t + rb.pending_delay
                rb.free_tick = rb.delay_end
                rb.pending_delay = 0
            self.report_progress(rb, t)
            steps = rb.route["steps"]
            if rb.step >= len(steps) - 1:
                self.goal_reached(rb, t)
                continue
            if rb.delay_end > t:
                self.report_delay(rb, rb.delay_end)
            rb.free_tick += self.rotation_ticks(rb)

    def goal_reached(self, rb: Robot, t: int) -> None:
        assert rb.task is not None
        self.stats["errands_reached"] += 1
        rb.errand += 1
        if rb.errand >= len(self.inst.tasks[rb.task]):
            self.stats["tasks_finished"] += 1
            self.last_move = t
            rb.task = None
            rb.errand = 0
            self.reveal()

    def taken_cells(self, rb: Robot) -> set[int]:
        """Where the other robots stand or are bound: a route there would be refused (a
        robot at its goal holds it until it leaves), so a task there waits."""
        out: set[int] = set()
        for other in self.robots:
            if other is rb:
                continue
            out.add(other.node)
            if other.en_route and other.route is not None:
                out.add(int(other.route["steps"][-1]["node"]))
        return out

    def assign(self, rb: Robot) -> None:
        if not self.pool:
            return
        choices = [k for k in self.pool if k != rb.avoid] or self.pool
        if self.args.scheduler == "free-goals":
            taken = self.taken_cells(rb)
            choices = [k for k in choices if self.inst.tasks[k][0] not in taken]
            if not choices:
                return
        best = min(choices, key=lambda k: self.dist(rb.node, self.inst.tasks[k][0]))
        self.pool.remove(best)
        rb.task, rb.errand, rb.refusals, rb.avoid = best, 0, 0, None
        self.stats["tasks_assigned"] += 1

    def request_routes(self, t: int) -> None:
        now = t / self.per_s
        for rb in self.robots:
            if rb.en_route or rb.moving or rb.retry_tick > t or rb.free_tick > t:
                continue
            if rb.task is None:
                self.assign(rb)
                if rb.task is None:
                    rb.retry_tick = t + round(RETRY_S * self.per_s)
                    continue
            goal = self.inst.tasks[rb.task][rb.errand]
            r = self.api.call("POST", f"/v1/maps/{MAP_ID}/routes", "POST routes",
                              {"agv_id": rb.agv_id, "start": rb.node, "goal": goal,
                               "start_time": now, "start_heading": rb.heading})
            if r.status_code == 201:
                self.dirty = True
                route = r.json()
                self.planning_ms.append(float(route["stats"]["planning_ms"]))
                if self.release is None:
                    self.release = "released_until" in route
                    if not self.release:
                        print("note: routes carry no 'released_until': robots follow the "
                              "timetable (release: false)", flush=True)
                rb.route = route_copy(route)
                if route["steps"][0]["node"] != rb.node:
                    raise SystemExit(f"{rb.agv_id}: route starts at "
                                     f"{route['steps'][0]['node']}, robot at {rb.node}")
                rb.step, rb.refusals = 0, 0
                if rb.first_route_tick is None:
                    rb.first_route_tick = t
                rb.history.append(ExecRoute(rb.agv_id, t, rb.heading, [ExecStep(rb.node, t)]))
                if len(route["steps"]) == 1:       # already at the errand
                    self.stats["errands_in_place"] += 1
                    self.goal_reached(rb, t)
                    # LoRR checks errands after each action: one in place costs a wait
                    # action (agentCounter ticks) before the robot's next task.
                    rb.retry_tick = t + self.per_s
                    continue
                rb.free_tick = t + self.rotation_ticks(rb)
            elif r.status_code in (409, 503):
                self.stats[f"refusals_{r.status_code}"] += 1
                with contextlib.suppress(ValueError, AttributeError):
                    self.refusal_reasons[refusal_kind(r.json().get("detail", ""))] += 1
                rb.refusals += 1
                rb.retry_tick = t + round(RETRY_S * self.per_s)
                if rb.refusals >= DROP_AFTER and rb.errand == 0 and rb.task is not None:
                    self.pool.append(rb.task)
                    rb.avoid, rb.task, rb.refusals = rb.task, None, 0
                    self.stats["tasks_dropped"] += 1
            else:
                self.api.unexpected("routes", r)
                rb.retry_tick = t + round(RETRY_S * self.per_s)

    def may_leave(self, rb: Robot, t: int) -> bool | None:
        """True: leaves now; False: waits for its release (or timetable); None: busy
        (rotating, delayed) or nothing to leave for."""
        if rb.moving or not rb.en_route or rb.free_tick > t:
            return None
        assert rb.route is not None
        if self.release:
            return rb.step + 1 <= int(rb.route["released_until"])
        dtime = rb.route["steps"][rb.step]["dtime"]
        return t >= math.ceil(dtime * self.per_s - EPS)

    def poll_routes(self) -> None:
        r = self.api.call("GET", f"/v1/maps/{MAP_ID}/routes", "GET routes")
        self.dirty = False
        if r.status_code != 200:
            self.api.unexpected("list routes", r)
            return
        for route in r.json()["items"]:
            rb = self.by_id.get(route["agv_id"])
            if rb is not None and rb.route is not None and \
                    abs(route["start_time"] - rb.route["start_time"]) < EPS and \
                    route["goal"] == rb.route["goal"]:
                rb.route = route_copy(route)

    def departures(self, t: int) -> None:
        if self.release and self.dirty and any(
                self.may_leave(rb, t) is False for rb in self.robots) and \
                t % self.args.poll_ticks == 0:
            self.poll_routes()
        for rb in self.robots:
            ok = self.may_leave(rb, t)
            if ok is None:
                continue
            if not ok:
                if self.release:
                    rb.waited_ticks += 1
                continue
            assert rb.route is not None
            nxt = rb.route["steps"][rb.step + 1]["node"]
            rb.heading = heading_of(self.inst.width, rb.node, nxt)
            cur = rb.history[-1].steps[-1]
            cur.d, cur.h_out = t, rb.heading
            rb.moving = True
            rb.arrive_tick = t + self.per_s
            self.last_move = t

    def watch(self, t: int) -> None:
        """Deadlocks: cycles of waiting_for (once a second), and a frozen fleet."""
        if t % self.per_s:
            return
        if self.release:
            graph: dict[str, list[str]] = {}
            for rb in self.robots:
                if self.may_leave(rb, t) is False and rb.route is not None:
                    graph[rb.agv_id] = [w["agv_id"] for w in rb.route.get("waiting_for") or []
                                        if w.get("agv_id")]
            self.deadlocks.waits(graph, t / self.per_s)
        busy = any(rb.task is not None for rb in self.robots) or bool(self.pool)
        self.stopped_early = self.deadlocks.still(busy, self.last_move / self.per_s,
                                                  t / self.per_s, self.args.freeze_stop)

    def play(self, ticks: int) -> None:
        began = time.perf_counter()
        for t in range(ticks):
            self.delays_begin(t)
            self.arrivals(t)
            self.request_routes(t)
            self.departures(t)
            self.watch(t)
            self.ticks_run = t + 1
            if self.stopped_early:
                print("STOP: " + self.stopped_early, flush=True)
                break
            if self.args.verbose and t % (10 * self.per_s) == 0:
                print(f"t={t / self.per_s:.0f} s tasks {self.stats['tasks_finished']} "
                      f"wall {time.perf_counter() - began:.1f} s", flush=True)

    # -- results --------------------------------------------------------------------------
    def executed(self) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[str | None]]:
        routes, holders, headings = [], [], []
        end = self.ticks_run
        for rb in self.robots:
            first = end if rb.first_route_tick is None else rb.first_route_tick
            holders.append({"holder": rb.agv_id, "node": self.inst.starts[rb.index],
                            "start": 0.0,
                            "end": math.inf if rb.first_route_tick is None
                            else first / self.per_s})
            for k, ex in enumerate(rb.history):
                projected = None
                if k == len(rb.history) - 1 and rb.moving:
                    assert rb.route is not None
                    projected = ExecStep(rb.route["steps"][rb.step + 1]["node"],
                                         rb.arrive_tick, h_in=rb.heading)
                routes.append(ex.as_route(self.per_s, projected))
                headings.append(ex.start_heading)
        return routes, holders, headings

    def result(self, wall: float) -> dict[str, Any]:
        sim_s = self.ticks_run / self.per_s
        routes, holders, headings = self.executed()
        c0 = time.perf_counter()
        check = check_executed(self.inst, self.args.check_clearance, 1.0, routes, holders,
                               headings)
        check_s = time.perf_counter() - c0
        waited = sum(rb.waited_ticks for rb in self.robots) / self.per_s
        return {
            "instance": str(self.inst.path), "ticks": self.args.ticks,
            "ticks_run": self.ticks_run, "sim_seconds": sim_s, "mode": self.mode,
            "scheduler": self.args.scheduler,
            "robots": len(self.robots), "clearance": self.clearance,
            "server": self.args.url or str((self.args.server_dir or ROOT).resolve()),
            "check_clearance": self.args.check_clearance,
            "release": bool(self.release),
            "fallbacks": {
                "map_fields_omitted": self.map_fields_omitted,
                "progress_body": "node, time, step" if self.progress_full else "node only",
                "delay_endpoint": self.delay_endpoint,
                "driving": "eager within released_until" if self.release
                else "timetable (leave each step at its dtime, later when delayed)",
            },
            "tasks_finished": self.stats["tasks_finished"],
            "tasks_assigned": self.stats["tasks_assigned"],
            "tasks_dropped": self.stats["tasks_dropped"],
            "errands_reached": self.stats["errands_reached"],
            "errands_in_place": self.stats["errands_in_place"],
            "routes_committed": len(self.planning_ms),
            "refusals_409": self.stats["refusals_409"],
            "refusals_503": self.stats["refusals_503"],
            "refusal_reasons": dict(self.refusal_reasons.most_common(8)),
            "conflicts": check["conflicts"],
            "conflicts_by_kind": check["by_kind"],
            "conflict_examples": check["examples"][:10],
            "kinematics_errors": check["kinematics_errors"],
            "kinematics_examples": check["kinematics_examples"][:10],
            "deadlocks": self.deadlocks.count,
            "deadlock_cycles": self.deadlocks.cycles_seen,
            "deadlock_cycle_sizes": self.deadlocks.lasting_sizes,
            "wait_cycles_seen_sizes": self.deadlocks.cycle_sizes,
            "freezes": self.deadlocks.freezes,
            "stopped_early": self.stopped_early,
            "delays": self.stats["delays"],
            "delay_ticks": self.stats["delay_ticks"],
            "delays_at_a_route_node": self.stats["delays_at_a_route_node"],
            "delays_reported": self.stats["delays_reported"],
            "delay_model": self.delays.describe(),
            "release_wait_robot_s": waited,
            "planning_ms_p50": percentile(self.planning_ms, 50),
            "planning_ms_p99": percentile(self.planning_ms, 99),
            "planning_ms_max": max(self.planning_ms, default=None),
            "planning_s_per_sim_s": sum(self.planning_ms) / 1000.0 / sim_s if sim_s else None,
            "wall_s": wall,
            "http_s": self.api.seconds,
            "check_s": check_s,
            "requests": dict(sorted(self.api.counts.items())),
            "requests_total": sum(self.api.counts.values()),
            "request_seconds": {k: round(v, 3) for k, v in sorted(self.api.op_seconds.items())},
            "unexpected_responses": self.api.errors,
            "executed_windows": {"node": check["node_windows"], "lane": check["lane_windows"]},
        }


def table(res: dict[str, Any]) -> str:
    def f(x: Any, spec: str = ".2f") -> str:
        return "-" if x is None else format(x, spec)

    rows = [
        ("instance", Path(res["instance"]).name),
        ("mode / driving", f"{res['mode']} / "
                           f"{'released_until' if res['release'] else 'timetable'}"),
        ("simulated", f"{res['sim_seconds']:g} s ({res['ticks_run']} ticks), "
                      f"{res['robots']} robots"),
        ("tasks finished", f"{res['tasks_finished']} (assigned {res['tasks_assigned']}, "
                           f"dropped {res['tasks_dropped']}; {res['errands_in_place']} "
                           "errands where the robot stood)"),
        ("routes committed / refused", f"{res['routes_committed']} / {res['refusals_409']} "
                                       f"(409) + {res['refusals_503']} (503)"),
        ("conflicts (executed)", f"{res['conflicts']} {res['conflicts_by_kind']}, "
                                 f"check clearance {res['check_clearance']:g}"),
        ("kinematics errors", str(res["kinematics_errors"])),
        ("deadlocks", f"{res['deadlocks']} (cycles lasting ≥ 10 s "
                      f"{len(res['deadlock_cycle_sizes'])} of {res['deadlock_cycles']} seen, "
                      f"freezes {len(res['freezes'])})"),
        ("delays", f"{res['delays']} drawn, {res['delays_at_a_route_node']} at a route node, "
                   f"{res['delays_reported']} reported"),
        ("planning ms p50 / p99 / max", f"{f(res['planning_ms_p50'])} / "
                                        f"{f(res['planning_ms_p99'])} / "
                                        f"{f(res['planning_ms_max'])}"),
        ("planning s per sim s", f(res["planning_s_per_sim_s"], ".4f")),
        ("wall s (http s)", f"{res['wall_s']:.1f} ({res['http_s']:.1f})"),
        ("requests", f"{res['requests_total']}: " + ", ".join(
            f"{k} ×{v}" for k, v in res["requests"].items())),
        ("fallbacks", json.dumps(res["fallbacks"])),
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
    parser.add_argument("--scheduler", choices=("free-goals", "nearest"),
                        default="nearest",
                        help="task choice of a free robot: the nearest revealed task "
                        "(nearest), or the nearest whose errand no other robot stands on "
                        "or is bound for (free-goals: a route there would be refused "
                        "while that robot holds it; it leaves robots idle longer)")
    parser.add_argument("--mode", choices=("confirmed", "timetable"), default="confirmed")
    parser.add_argument("--seed", type=int, default=None,
                        help="delay generator seed (default: delayConfig's seed)")
    parser.add_argument("--clearance", type=float, default=None,
                        help="vehicle clearance, s (default 0.5 confirmed, 1.0 timetable)")
    parser.add_argument("--check-clearance", type=float, default=None,
                        help="clearance of the executed-trajectory check (default: as "
                        "the mode's default)")
    parser.add_argument("--p-delay", type=float, default=None,
                        help="override delayConfig's pDelay (0: no delays)")
    parser.add_argument("--release-horizon", type=int, default=3)
    parser.add_argument("--poll-ticks", type=int, default=1,
                        help="GET …/routes at most every this many ticks while robots "
                        "wait for a release")
    parser.add_argument("--freeze-stop", type=float, default=30.0,
                        help="stop when no robot moved for this many simulated seconds")
    parser.add_argument("--url", default=None,
                        help="use this running server instead of starting one")
    parser.add_argument("--server-dir", type=Path, default=None,
                        help="start the server from this checkout's app/ (uvicorn "
                        "--app-dir; default: this repository)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args()
    default_c = 0.5 if args.mode == "confirmed" else 1.0
    if args.clearance is None:
        args.clearance = default_c
    if args.check_clearance is None:
        args.check_clearance = default_c
    inst = load_instance(args.instance)
    began = time.perf_counter()
    service = None
    if args.url is None:
        cmd = None
        if args.server_dir is not None:
            port = free_port()
            cmd = [sys.executable, "-m", "uvicorn", "--app-dir",
                   str(args.server_dir.resolve()), "app.main:app", "--host", "127.0.0.1",
                   "--port", str(port), "--log-level", "warning",
                   "--timeout-graceful-shutdown", "1"]
        service = ServiceProcess(cmd, env={"AGV_DEMO_MAP": "false", "AGV_STATE_PATH": ""},
                                 port=port if cmd else None)
    try:
        url = args.url or service.wait()  # type: ignore[union-attr]
        api = Api(url)
        run = Run(inst, api, args)
        run.setup()
        print(f"{inst.name}: {len(inst.starts)} robots, {len(inst.tasks)} tasks, pool "
              f"{inst.reveal}, {args.ticks} ticks ({args.ticks / inst.agent_counter:g} s), "
              f"mode {args.mode}, clearance {args.clearance:g}, delays "
              f"{run.delays.describe()}; server {url}", flush=True)
        try:
            run.play(args.ticks)
        finally:
            api.close()
    finally:
        if service is not None:
            service.stop()
    res = run.result(time.perf_counter() - began)
    print(table(res))
    if res["unexpected_responses"]:
        print("unexpected responses (first):", *res["unexpected_responses"][:5], sep="\n  ")
    if res["conflict_examples"]:
        print("conflicts (first):", *res["conflict_examples"][:5], sep="\n  ")
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
