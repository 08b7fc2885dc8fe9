"""The League of Robot Runners' execution rules, tick by tick, with no HTTP: the state of a
`bench/league.py` run (bodies, moves, delays, the footprint check, errands, the count,
the planning cadence). A controller (`bench/league.py`'s adapter, or a test's script)
decides the tasks and each robot's requested action; these rules decide what happens.

Time is ticks; every action (forward one cell, rotate 90°, wait) takes `agentCounter` = K
ticks: a forward move or a rotation is done at the end of its K-th executed tick; a
robot that is told to wait (delayed, or refused by the footprint check) holds its
counter, mid-move too (it stays where it is, between two cells).

One tick `t`, in this order (the judge's `Simulator::move`):

1. `controller.tick_start(t)`; at a planning point (`t % K == 0`)
   `controller.planning_point(t)`: the scheduler and planner are asked there only.
2. Delays: each robot not already delayed is delayed with probability pDelay for a
   drawn duration (`lifelong_sim.DelayModel`); a delayed robot waits that many ticks,
   starting with this one (mid-move: frozen between two cells).
3. Requests: a delayed robot waits; a robot in the middle of a move or rotation goes on
   with it; any other robot does what `controller.request(body, t)` says.
4. The footprint check: robots are K×K boxes (positions in units of 1/K cell) and each
   tick's motion is a swept box; a requested motion that would overlap another robot's
   motion of the same tick becomes a wait (a *forced wait*), resolved as the judge does
   (robots in index order; a robot whose motion runs into another that stands still
   resolves that one first; a dependency cycle waits). So a robot may follow another
   one cell behind on a straight line, may not enter a cell whose occupant leaves it
   sideways (until that move is done), never a cell whose occupant stays, never swap.
5. The motions are applied; a robot that completes a forward move stands on its target
   at the end of tick `t` (time (t + 1) / K s in the service's model).
6. Errands: one is done at the end of the first tick at which its robot stands on it
   (not in the middle of a move), assigned at the planning point before that tick: an
   errand reached completes at the end of the move's last tick, an in-place errand at
   the end of the tick after the assignment is applied (the planning point's own
   tick). A task is done when its last errand is; it reveals the next one of the file.
7. `controller.tick_end(t, arrived, finished)`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from lifelong_sim import DelayModel, Instance  # noqa: E402

FW, CR, CCR, WAIT = "F", "R", "C", "W"
HEADINGS = ("N", "E", "S", "W")                                # clockwise
STEP = {"E": (1, 0), "S": (0, 1), "W": (-1, 0), "N": (0, -1)}  # (dx, dy), y = row
EPS = 1e-9


def turn(heading: str, action: str) -> str:
    """The heading after a rotation CR (clockwise) or CCR."""
    i = HEADINGS.index(heading)
    return HEADINGS[(i + (1 if action == CR else -1)) % 4]


def rotation_towards(heading: str, target: str) -> str | None:
    """The rotation that turns `heading` towards `target` (CR on a half turn); None when
    they are equal."""
    if heading == target:
        return None
    d = (HEADINGS.index(target) - HEADINGS.index(heading)) % 4
    return CCR if d == 3 else CR


@dataclass
class Body:
    """One robot as the judge sees it: where it stands, what it is doing, its task."""

    index: int
    cell: int                        # grid node (LoRR location + 1)
    heading: str = "E"
    kind: str | None = None          # FW moving, CR/CCR rotating, None standing
    count: int = 0                   # ticks done of the current move or rotation
    delay: int = 0                   # delayed ticks left (this one included)
    task: int | None = None
    errand: int = 0                  # next errand of the task
    assigned_tick: int | None = None  # planning point at which the task was applied
    forced_waits: int = 0
    started_tick: int = -1           # the last tick at which an action began

    @property
    def moving(self) -> bool:
        return self.kind == FW

    def target(self, width: int) -> int:
        """The cell a forward move from here (or the current one) goes to."""
        dx, dy = STEP[self.heading]
        return self.cell + dx + dy * width


class Controller(Protocol):
    def tick_start(self, sim: LeagueSim, t: int) -> None: ...
    def planning_point(self, sim: LeagueSim, t: int) -> None: ...
    def request(self, sim: LeagueSim, body: Body, t: int) -> str: ...
    def delayed(self, sim: LeagueSim, bodies: Sequence[Body], t: int) -> None: ...
    def tick_end(self, sim: LeagueSim, t: int, arrived: Sequence[Body],
                 finished: Sequence[tuple[Body, int]]) -> None: ...


class NullController:
    """Does nothing; a base for scripted controllers."""

    def tick_start(self, sim: LeagueSim, t: int) -> None:
        pass

    def planning_point(self, sim: LeagueSim, t: int) -> None:
        pass

    def request(self, sim: LeagueSim, body: Body, t: int) -> str:
        return WAIT

    def delayed(self, sim: LeagueSim, bodies: Sequence[Body], t: int) -> None:
        pass

    def tick_end(self, sim: LeagueSim, t: int, arrived: Sequence[Body],
                 finished: Sequence[tuple[Body, int]]) -> None:
        pass


Motion = tuple[float, float, float, float]   # x0, y0, x1, y1 in units of 1/K cell


def _axis(d0: float, dv: float, size: float) -> tuple[float, float] | None:
    """The open interval of τ in which |d0 + dv·τ| < size (None: never)."""
    if abs(dv) < EPS:
        return (-1e18, 1e18) if -size + EPS < d0 < size - EPS else None
    a, b = (-size - d0) / dv, (size - d0) / dv
    return (a, b) if a < b else (b, a)


def boxes_collide(a: Motion, b: Motion, size: float) -> bool:
    """Two size×size boxes moving linearly over one tick (τ in [0, 1]) overlap at some τ
    (touching is not overlapping)."""
    ix = _axis(a[0] - b[0], (a[2] - a[0]) - (b[2] - b[0]), size)
    if ix is None:
        return False
    iy = _axis(a[1] - b[1], (a[3] - a[1]) - (b[3] - b[1]), size)
    if iy is None:
        return False
    lo, hi = max(ix[0], iy[0]), min(ix[1], iy[1])
    return lo < hi - EPS and lo < 1.0 - EPS and hi > EPS


@dataclass
class LeagueSim:
    """The judge's state and rules; `run(controller, ticks)` plays them."""

    inst: Instance
    delays: DelayModel
    bodies: list[Body] = field(default_factory=list)
    pool: list[int] = field(default_factory=list)      # revealed, unassigned tasks
    next_task: int = 0
    finished_ticks: list[int] = field(default_factory=list)
    stats: dict[str, int] = field(default_factory=dict)
    t: int = 0

    @classmethod
    def create(cls, inst: Instance, delays: DelayModel) -> LeagueSim:
        sim = cls(inst, delays, [Body(i, n) for i, n in enumerate(inst.starts)])
        for k in ("tasks_finished", "errands_done", "errands_in_place", "delays",
                  "delay_ticks", "forced_waits", "moves", "rotations", "tasks_assigned",
                  "tasks_given_back"):
            sim.stats[k] = 0
        for _ in range(min(inst.reveal, len(inst.tasks))):
            sim.reveal()
        return sim

    @property
    def K(self) -> int:  # the league's agentCounter
        return self.inst.agent_counter

    # -- tasks ------------------------------------------------------------------------
    def reveal(self) -> None:
        if self.next_task < len(self.inst.tasks):
            self.pool.append(self.next_task)
            self.next_task += 1

    def errand_cell(self, body: Body) -> int | None:
        if body.task is None:
            return None
        return self.inst.tasks[body.task][body.errand]

    def assign(self, body: Body, task: int, t: int) -> None:
        """Apply a schedule at a planning point: `task` leaves the pool for `body`."""
        assert t % self.K == 0, "a schedule is applied at planning points only"
        assert body.task is None
        self.pool.remove(task)
        body.task, body.errand, body.assigned_tick = task, 0, t
        self.stats["tasks_assigned"] += 1
        if self.inst.tasks[task][0] == body.cell and not body.moving:
            self.stats["errands_in_place"] += 1

    def give_back(self, body: Body, *, counted: bool = True) -> int:
        """The robot's task returns to the pool (at its end); its first errand must not
        be done (the league keeps a task that is under way with its robot). `counted`
        false: handed straight to another robot, not a give-back in the statistics."""
        assert body.task is not None and body.errand == 0
        task = body.task
        self.pool.append(task)
        body.task, body.errand, body.assigned_tick = None, 0, None
        if counted:
            self.stats["tasks_given_back"] += 1
        return task

    def curve(self, every: int, ticks: int) -> list[int]:
        """Tasks finished by each mark (tick `every`, 2·every, …, up to `ticks`)."""
        return [sum(1 for f in self.finished_ticks if f < m)
                for m in range(every, ticks + 1, every)]

    # -- geometry ---------------------------------------------------------------------
    def position(self, b: Body) -> tuple[int, int]:
        """(x, y) of the box's corner in units of 1/K cell."""
        c, r = self.inst.node_xy(b.cell)
        x, y = c * self.K, r * self.K
        if b.kind == FW and b.count:
            dx, dy = STEP[b.heading]
            x, y = x + dx * b.count, y + dy * b.count
        return x, y

    # -- the footprint check --------------------------------------------------------------
    def resolve(self, requests: list[str]) -> list[str]:
        """The judge's dependency resolution: each robot's requested action or a wait."""
        bodies, K, width = self.bodies, self.K, self.inst.width
        n = len(bodies)
        pos = [self.position(b) for b in bodies]
        wait: list[Motion] = [(x, y, x, y) for x, y in pos]
        req: list[Motion] = list(wait)
        valid = [True] * n
        for i, b in enumerate(bodies):
            if requests[i] == FW:
                dx, dy = STEP[b.heading]
                x, y = pos[i]
                req[i] = (x, y, x + dx, y + dy)
                if b.count == 0 and not self.inst.free[b.target(width)]:
                    valid[i] = False  # off the map or into an obstacle
        bins: dict[int, list[int]] = {}
        for i, b in enumerate(bodies):
            bins.setdefault(b.cell, []).append(i)
        decided: list[Motion | None] = [None] * n
        chose = [False] * n
        status = [0] * n  # 0 unseen, 1 visiting, 2 done

        def neighbours(i: int) -> list[int]:
            c, r = self.inst.node_xy(bodies[i].cell)
            out: list[int] = []
            for rr in range(max(0, r - 2), min(self.inst.height, r + 3)):
                base = rr * width + 1
                for cc in range(max(0, c - 2), min(width, c + 3)):
                    out.extend(j for j in bins.get(base + cc, ()) if j != i)
            return out

        def commit(i: int) -> bool:
            if requests[i] != FW:
                return True  # a rotation or a wait stays in its cell
            if not valid[i]:
                return False
            mi = req[i]
            for j in neighbours(i):
                dj = decided[j]
                if dj is not None:
                    if boxes_collide(mi, dj, K):
                        return False
                    continue
                if not boxes_collide(mi, wait[j], K):
                    continue
                if status[j] == 1:
                    return False  # a dependency cycle
                settle(j)
                dj = decided[j]
                if dj is None or boxes_collide(mi, dj, K):
                    return False
            return True

        def settle(i: int) -> None:
            if decided[i] is not None or status[i] == 1:
                return
            status[i] = 1
            ok = commit(i)
            chose[i] = ok
            decided[i] = req[i] if ok else wait[i]
            status[i] = 2

        limit = sys.getrecursionlimit()
        sys.setrecursionlimit(max(limit, 4 * n + 100))
        try:
            for i in range(n):
                settle(i)
        finally:
            sys.setrecursionlimit(limit)
        return [requests[i] if chose[i] else WAIT for i in range(n)]

    # -- one tick -----------------------------------------------------------------------
    def tick(self, ctrl: Controller, t: int) -> None:
        self.t = t
        K = self.K
        ctrl.tick_start(self, t)
        if t % K == 0:
            ctrl.planning_point(self, t)
        candidates = [b.index for b in self.bodies if b.delay == 0]
        for i, d in self.delays.draw(candidates):
            self.bodies[i].delay = d
            self.stats["delays"] += 1
            self.stats["delay_ticks"] += d
        delayed = [b for b in self.bodies if b.delay > 0]
        ctrl.delayed(self, delayed, t)
        requests = []
        for b in self.bodies:
            if b.delay > 0:
                requests.append(WAIT)
            elif b.kind is not None:
                requests.append(b.kind)
            else:
                requests.append(ctrl.request(self, b, t))
        actions = self.resolve(requests)
        arrived: list[Body] = []
        for b, want, act in zip(self.bodies, requests, actions, strict=True):
            if act == WAIT:
                if want == FW:
                    b.forced_waits += 1
                    self.stats["forced_waits"] += 1
                continue
            b.kind = act
            b.count += 1
            if b.count == 1:
                b.started_tick = t
            if b.count < K:
                continue
            b.count, b.kind = 0, None
            if act == FW:
                b.cell = b.target(self.inst.width)
                self.stats["moves"] += 1
                arrived.append(b)
            else:
                b.heading = turn(b.heading, act)
                self.stats["rotations"] += 1
        for b in delayed:
            b.delay -= 1
        finished: list[tuple[Body, int]] = []
        for b in self.bodies:
            goal = self.errand_cell(b)
            if goal is None or b.moving or b.cell != goal:
                continue
            if b.assigned_tick is None or b.assigned_tick > t:
                continue
            assert b.task is not None
            self.stats["errands_done"] += 1
            b.errand += 1
            if b.errand >= len(self.inst.tasks[b.task]):
                finished.append((b, b.task))
                self.stats["tasks_finished"] += 1
                self.finished_ticks.append(t)
                b.task, b.errand, b.assigned_tick = None, 0, None
                self.reveal()
        ctrl.tick_end(self, t, arrived, finished)

    def run(self, ctrl: Controller, ticks: int, stop: Any = None) -> int:
        """Play ticks 0 … ticks-1 (or until `stop()` is true after a tick); the ticks run."""
        for t in range(ticks):
            self.tick(ctrl, t)
            if stop is not None and stop():
                return t + 1
        return ticks
