"""Helpers of `bench/lifelong.py`: a League of Robot Runners (LoRR) instance in this
project's terms, its delay model, executed histories as routes, and the checks.

No HTTP here and nothing from `app`: the executed trajectories are checked with the
project's independent checker (`tests/support/checker.py`), grouped by node and lane so that tens of
thousands of windows stay fast (the checker's own `find_conflicts` compares every pair).
"""

from __future__ import annotations

import math
import re
import sys
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from lorr_files import read_problem  # noqa: E402

from tests.support.checker import (  # noqa: E402
    Profile,
    check_route_kinematics,
    grid_map,
    holder_windows,
    order_reversed,
    overlaps,
)

#: Grid headings as the checker wants them: degrees counter-clockwise from +x (east).
HEADING_DEG = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}
HEADINGS = ("N", "E", "S", "W")  # clockwise


def quarter_turns(h1: str | None, h2: str | None) -> int:
    """Rotations of 90° from heading h1 to h2 (0, 1 or 2); 0 when either is unknown."""
    if h1 is None or h2 is None or h1 == h2:
        return 0
    d = abs(HEADINGS.index(h1) - HEADINGS.index(h2)) % 4
    return min(d, 4 - d)


def heading_of(width: int, u: int, v: int) -> str:
    """Grid heading of the move from node u to neighbour v (N towards row 0)."""
    d = v - u
    if d == 1:
        return "E"
    if d == -1:
        return "W"
    if d == width:
        return "S"
    if d == -width:
        return "N"
    raise ValueError(f"nodes {u} and {v} are not grid neighbours")


# -- the instance -------------------------------------------------------------------------
@dataclass
class Instance:
    """A LoRR problem: map rows (LoRR cells), starts and tasks as our grid nodes."""

    path: Path
    name: str
    width: int
    height: int
    rows: list[str]
    starts: list[int]                 # grid node per robot (location + 1)
    tasks: list[list[int]]            # errands per task, grid nodes
    team_size: int
    reveal: int                       # revealed tasks the pool holds
    agent_counter: int                # ticks per action (1 s)
    delay: dict[str, Any]
    free: list[bool] = field(default_factory=list)   # index: node (0 unused)

    def movingai_text(self) -> str:
        """The map as our MovingAI parser takes it: LoRR's free `E`/`S` cells become `.`
        (`app/core/grids.py` treats everything but `.` and `G` as blocked)."""
        body = [re.sub(r"[ES]", ".", row) for row in self.rows]
        return "\n".join(["type octile", f"height {self.height}", f"width {self.width}",
                          "map", *body]) + "\n"

    def node_xy(self, node: int) -> tuple[int, int]:
        """(col, row) of a grid node."""
        r, c = divmod(node - 1, self.width)
        return c, r

    def neighbours(self, node: int) -> list[int]:
        c, r = self.node_xy(node)
        out = []
        if r > 0:
            out.append(node - self.width)
        if c + 1 < self.width:
            out.append(node + 1)
        if r + 1 < self.height:
            out.append(node + self.width)
        if c > 0:
            out.append(node - 1)
        return [m for m in out if self.free[m]]

    def blocked_nodes(self) -> list[int]:
        return [n for n in range(1, self.width * self.height + 1) if not self.free[n]]


def load_instance(path: str | Path) -> Instance:
    """Read a LoRR problem `.json` with its map, agents and tasks files (`lorr_files`:
    a file not of the format raises `LorrFormatError` naming the file and line)."""
    p = read_problem(path)
    grid = p.grid
    free = [False] + [grid.is_free(loc) for loc in range(grid.width * grid.height)]
    return Instance(path=p.path, name=p.path.stem, width=grid.width, height=grid.height,
                    rows=list(grid.rows), starts=[loc + 1 for loc in p.starts],
                    tasks=[[loc + 1 for loc in task] for task in p.tasks],
                    team_size=p.team_size, reveal=round(p.num_tasks_reveal * p.team_size),
                    agent_counter=p.agent_counter, delay=dict(p.delay_config), free=free)


class Distances:
    """Grid shortest-path distances (cells) to a node: one BFS per target, cached."""

    def __init__(self, inst: Instance) -> None:
        self.inst = inst
        self._cache: dict[int, list[int]] = {}

    def table(self, target: int) -> list[int]:
        got = self._cache.get(target)
        if got is None:
            big = 1 << 30
            got = [big] * (self.inst.width * self.inst.height + 1)
            got[target] = 0
            queue = deque([target])
            while queue:
                u = queue.popleft()
                du = got[u] + 1
                for v in self.inst.neighbours(u):
                    if got[v] > du:
                        got[v] = du
                        queue.append(v)
            self._cache[target] = got
        return got

    def __call__(self, a: int, b: int) -> int:
        return self.table(b)[a]


# -- delays -------------------------------------------------------------------------------
class DelayModel:
    """`delayConfig` with our own generator: which robots a delay starts for this tick and
    how many ticks it lasts.

    `bernoulli`: each candidate robot with probability `pDelay`; `poisson`: Poisson
    (teamSize × pDelay) events, each on a candidate drawn uniformly (without repeats).
    Durations: `gaussian` (mean `minDelay + gaussMeanRatio·span`, deviation
    `gaussStdRatio·span`, rounded and clamped into [minDelay, maxDelay]) or `uniform`
    integers in [minDelay, maxDelay]."""

    def __init__(self, config: Mapping[str, Any], team_size: int,
                 seed: int | None = None) -> None:
        self.event_model = str(config.get("eventModel", "bernoulli")).lower()
        self.duration_model = str(config.get("durationModel", "gaussian")).lower()
        self.p = float(config.get("pDelay", 0.0))
        self.lo = int(config.get("minDelay", 1))
        self.hi = int(config.get("maxDelay", self.lo))
        self.mean_ratio = float(config.get("gaussMeanRatio", 0.5))
        self.std_ratio = float(config.get("gaussStdRatio", 0.35))
        self.team_size = team_size
        self.seed = int(config.get("seed", 0)) if seed is None else seed
        self.rng = np.random.default_rng(self.seed)
        if self.event_model not in ("bernoulli", "poisson"):
            raise ValueError(f"unknown delay eventModel {self.event_model!r}")
        if self.duration_model not in ("gaussian", "uniform"):
            raise ValueError(f"unknown delay durationModel {self.duration_model!r}")

    def describe(self) -> str:
        return (f"{self.event_model} p={self.p:g}, {self.duration_model} "
                f"[{self.lo}, {self.hi}] ticks, seed {self.seed}")

    def draw(self, candidates: Sequence[int]) -> list[tuple[int, int]]:
        """(robot index, duration in ticks) of the delays that begin this tick."""
        if not candidates or self.p <= 0:
            return []
        if self.event_model == "bernoulli":
            hit = np.flatnonzero(self.rng.random(len(candidates)) < self.p)
            chosen = [candidates[i] for i in hit]
        else:
            k = min(int(self.rng.poisson(self.team_size * self.p)), len(candidates))
            chosen = [candidates[i] for i in self.rng.choice(len(candidates), k,
                                                             replace=False)] if k else []
        return [(r, self._duration()) for r in chosen]

    def _duration(self) -> int:
        if self.duration_model == "uniform":
            return int(self.rng.integers(self.lo, self.hi + 1))
        span = self.hi - self.lo
        x = self.rng.normal(self.lo + self.mean_ratio * span, self.std_ratio * span)
        return int(min(self.hi, max(self.lo, round(x))))


# -- executed histories -------------------------------------------------------------------
@dataclass
class ExecStep:
    node: int
    a: int                      # arrival tick
    d: int | None = None        # departure tick (None: still there)
    h_in: str | None = None
    h_out: str | None = None


@dataclass
class ExecRoute:
    """What one robot actually drove for one errand (a route it was given)."""

    agv_id: str
    start_tick: int
    start_heading: str | None
    steps: list[ExecStep]

    def as_route(self, per_s: int, projected: ExecStep | None = None) -> dict[str, Any]:
        """The checker's route dict with actual times (s); the last step is parked (open).
        `projected`: the node a robot is driving to when the run ends (its arrival
        projected), so that the node it left is not held open behind it."""
        steps = self.steps + ([projected] if projected is not None else [])
        out = []
        last = len(steps) - 1
        for i, s in enumerate(steps):
            d = None if i == last or s.d is None else s.d
            out.append({
                "node": s.node, "atime": s.a / per_s,
                "dtime": None if d is None else d / per_s,
                "tNode": i == 0 or d is None or d != s.a,
                "heading_in": None if s.h_in is None else HEADING_DEG[s.h_in],
                "heading_out": None if d is None or s.h_out is None
                else HEADING_DEG[s.h_out],
            })
        return {"agv_id": self.agv_id, "start_time": self.start_tick / per_s, "steps": out}


def check_executed(inst: Instance, clearance: float, rotation_time: float,
                   routes: Sequence[Mapping[str, Any]], holders: Iterable[Mapping[str, Any]],
                   start_headings: Sequence[str | None], max_messages: int = 20
                   ) -> dict[str, Any]:
    """§4 conflicts between the executed routes (and idle holders) and §2 kinematics of
    each, with `tests/support/checker.py`'s windows and comparisons, grouped by node and lane."""
    profile = Profile(v=1.0, a=None, d=None, t_r=rotation_time, c=clearance)
    nodes, lanes = holder_windows(profile, routes, holders)
    by_node: dict[Any, list[tuple[str, float, float, str]]] = {}
    for holder, (n, s, e), label in nodes:
        by_node.setdefault(n, []).append((holder, s, e, label))
    conflicts: list[str] = []
    count = {"node": 0, "head-on": 0, "overtaking": 0}
    for n, ws in by_node.items():
        ws.sort(key=lambda w: w[1])
        for i, (h1, s1, e1, l1) in enumerate(ws):
            for h2, s2, e2, l2 in ws[i + 1:]:
                if s2 >= e1:
                    break  # sorted by start: nothing later overlaps window i
                if h1 != h2 and overlaps(s1, e1, s2, e2):
                    count["node"] += 1
                    if len(conflicts) < max_messages:
                        conflicts.append(f"node conflict at {n}: {h1} {l1} [{s1:g}, {e1:g}] "
                                         f"vs {h2} {l2} [{s2:g}, {e2:g}]")
    by_lane: dict[frozenset[Any], list[tuple[str, Any, Any, float, float, str]]] = {}
    for holder, (u, v, s, e), label in lanes:
        by_lane.setdefault(frozenset((u, v)), []).append((holder, u, v, s, e, label))
    for ws in by_lane.values():
        ws.sort(key=lambda w: w[3])
        for i, (h1, u1, v1, s1, e1, l1) in enumerate(ws):
            for h2, u2, v2, s2, e2, l2 in ws[i + 1:]:
                if s2 > e1 + 1.0:
                    break  # lane windows last one arc (1 s): nothing later meets window i
                if h1 == h2:
                    continue
                desc = f"{h1} {l1} {u1}->{v1} [{s1:g}, {e1:g}] vs {h2} {l2} {u2}->{v2} " \
                       f"[{s2:g}, {e2:g}]"
                if (u1, v1) == (v2, u2):
                    if overlaps(s1, e1, s2, e2):
                        count["head-on"] += 1
                        if len(conflicts) < max_messages:
                            conflicts.append(f"head-on conflict on lane {{{u1}, {v1}}}: {desc}")
                elif order_reversed(s1, e1, s2, e2):
                    count["overtaking"] += 1
                    if len(conflicts) < max_messages:
                        conflicts.append(f"overtaking conflict on lane {{{u1}, {v1}}}: {desc}")
    graph = grid_map(inst.height, inst.width, 1.0, inst.blocked_nodes())
    kin: list[str] = []
    kin_count = 0
    for route, h in zip(routes, start_headings, strict=True):
        errs = check_route_kinematics(graph, profile, route,
                                      None if h is None else HEADING_DEG[h])
        kin_count += len(errs)
        kin += errs[: max(0, max_messages - len(kin))]
    return {"conflicts": sum(count.values()), "by_kind": count, "examples": conflicts,
            "kinematics_errors": kin_count, "kinematics_examples": kin,
            "node_windows": len(nodes), "lane_windows": len(lanes)}


# -- deadlocks ----------------------------------------------------------------------------
def cycles(graph: Mapping[str, Iterable[str]]) -> list[frozenset[str]]:
    """The strongly connected components of a wait-for graph that hold a cycle (two or
    more members, or one that waits for itself): Tarjan, iterative."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on: set[str] = set()
    stack: list[str] = []
    out: list[frozenset[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work: list[tuple[str, Any]] = [(root, iter(graph.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph.get(w, ()))))
                    advanced = True
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in set(graph.get(v, ())):
                    out.append(frozenset(comp))
    return out


@dataclass
class DeadlockWatch:
    """A run's deadlocks: wait-for cycles that last `freeze_s` simulated seconds or more
    (a cycle seen in the harness's copies of the routes may be one moment's view: a copy
    read before the answer that ended the wait; each cycle is counted once), and stretches
    of `freeze_s` or more in which no robot moves while some have work. Every cycle seen
    is counted too (`cycles_seen`), lasting or not. Both harnesses (lifelong.py,
    league.py) feed it once a simulated second."""

    freeze_s: float = 10.0
    cycles_seen: int = 0
    cycle_sizes: list[int] = field(default_factory=list)
    #: Cycles that lasted `freeze_s` (their sizes), the deadlocks among `cycles_seen`.
    lasting_sizes: list[int] = field(default_factory=list)
    freezes: list[dict[str, float]] = field(default_factory=list)
    #: The cycles of the last look: when each was first seen, whether it is counted.
    active: dict[frozenset[str], tuple[float, bool]] = field(default_factory=dict)
    frozen: bool = False

    @property
    def count(self) -> int:
        return len(self.lasting_sizes) + len(self.freezes)

    def waits(self, graph: Mapping[str, Iterable[str]], now_s: float) -> None:
        """The wait-for graph now (AGV → the AGVs it waits for)."""
        now = set(cycles(graph))
        for c in now - set(self.active):
            self.cycles_seen += 1
            self.cycle_sizes.append(len(c))
        self.active = {c: self.active.get(c, (now_s, False)) for c in now}
        for c, (since, counted) in self.active.items():
            if not counted and now_s - since >= self.freeze_s:
                self.active[c] = (since, True)
                self.lasting_sizes.append(len(c))
                if len(self.lasting_sizes) <= 5:
                    print(f"t={now_s:.1f} s: wait-for cycle {sorted(c)} since "
                          f"t={since:.1f} s", flush=True)

    def still(self, busy: bool, last_move_s: float, now_s: float,
              stop_after: float | None) -> str | None:
        """Whether the fleet stands still; a reason to stop the run once it has for
        `stop_after` seconds (None: never)."""
        idle_s = now_s - last_move_s
        if busy and idle_s >= self.freeze_s:
            if not self.frozen:
                self.frozen = True
                self.freezes.append({"from_s": last_move_s})
                print(f"t={now_s:.1f} s: no robot has moved for {idle_s:.0f} s", flush=True)
            self.freezes[-1]["seconds"] = idle_s
            if stop_after and idle_s >= stop_after:
                return (f"fleet frozen for good: no robot moved from t={last_move_s:.1f} s "
                        f"to t={now_s:.1f} s")
        elif idle_s < self.freeze_s:
            self.frozen = False
        return None


def percentile(xs: Sequence[float], q: float) -> float | None:
    """Nearest-rank percentile of sorted-or-not samples; None when there are none."""
    if not xs:
        return None
    s = sorted(xs)
    k = max(0, min(len(s) - 1, math.ceil(q / 100.0 * len(s)) - 1))
    return s[k]
