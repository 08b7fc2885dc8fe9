"""Execution (planning model §7): a map's execution mode, the windows a route holds in it,
which report frees each window, and re-timing one route's remaining steps.

Two modes. `timetable` (the default, §4): node windows [atime − c, dtime + c] and lane
windows, tight plans for fleets that drive by the clock. `confirmed`: the window of step k
runs from `commit_k`, the last moment the vehicle can still stop short of node k, to
`confirm_k`, its arrival at the first later node at least the vehicle's `length` away (a
report there proves its body has left node k); lanes need no windows of their own, since a
vehicle holds both ends of a lane while it is on it.

Re-timing (`retime_steps`) gives the steps after the last reported one the earliest times
that keep them no earlier than before, honour the lower bounds the passing order puts on
their windows, and stay drivable: a wait goes to the latest node before the constraint
where the vehicle can stop, which becomes a stop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

from app.core.conflicts import TIME_EPS
from app.core.errors import InvalidProfile
from app.core.graph import Arc, WarehouseMap
from app.core.kinematics import LENGTH_EPS, VehicleProfile, turn_angle
from app.core.route import Route, Step
from app.core.windows import WindowColumns

__all__ = [
    "MODES",
    "ExecutionModel",
    "Retimed",
    "StepBounds",
    "WindowColumns",
    "backfill",
    "retime_steps",
]

MODES = ("timetable", "confirmed")
INF = math.inf


@dataclass(frozen=True, slots=True)
class ExecutionModel:
    """How one map's routes hold their nodes and are released (§7)."""

    mode: str
    profile: VehicleProfile
    #: The vehicle's body length (m): a report this far on proves it has left a node.
    length: float
    #: Steps beyond the last reported one that may be released.
    release_horizon: int = 3

    @classmethod
    def build(cls, mode: str, profile: VehicleProfile, length: float | None = None,
              release_horizon: int = 3) -> ExecutionModel:
        if mode not in MODES:
            raise InvalidProfile(f"execution must be one of {', '.join(MODES)}, got {mode!r}")
        if release_horizon < 1:
            raise InvalidProfile(f"release_horizon must be ≥ 1 step, got {release_horizon}")
        body = 2 * profile.speed * profile.clearance if length is None else float(length)
        if not (math.isfinite(body) and body >= 0):
            raise InvalidProfile(f"length must be ≥ 0 m, got {length}")
        return cls(mode, profile, body, release_horizon)

    @property
    def confirmed(self) -> bool:
        return self.mode == "confirmed"

    def for_vehicle(self, profile: VehicleProfile) -> ExecutionModel:
        """The same mode and release horizon for another vehicle profile (mixed fleets:
        its body length the default for its profile)."""
        return ExecutionModel.build(self.mode, profile, None, self.release_horizon)

    # -- planning ---------------------------------------------------------------------------
    def planning_clearance(self, wmap: WarehouseMap) -> float:
        """The clearance the planners shave off others' windows. Timetable: the profile's.
        Confirmed: a bound on how long before arriving a vehicle commits to a node and how
        long after leaving it confirms (both one arc at most when every arc is at least
        the braking plus accelerating distance and the body length long): exact on
        unit-time maps, conservative where arc times differ."""
        p = self.profile
        if not self.confirmed:
            return p.clearance
        lengths = [a.length for a in wmap.arcs] or [1.0]
        shortest = max(min(lengths), LENGTH_EPS)
        longest_time = max((p.arc_time(x, True, True) or 0.0) for x in set(lengths))
        turn = 2 * p.rotation_time  # a 180° turn at a node in between
        lag_arcs = max(1, math.ceil(self.length / shortest - LENGTH_EPS))
        brake = p.accel_distance + p.decel_distance
        lead_arcs = 1 if shortest + LENGTH_EPS >= brake else 1 + math.ceil(brake / shortest)
        lead = lead_arcs * longest_time + (lead_arcs - 1) * turn + p.decel_time_extra
        lag = lag_arcs * longest_time + (lag_arcs - 1) * turn
        return max(p.clearance, lead, lag)

    # -- windows ----------------------------------------------------------------------------
    def pass_step(self, wmap: WarehouseMap, steps: Sequence[Step], k: int) -> int | None:
        """The step whose report proves the vehicle has left step k's node (None: never,
        it parks there or no later node is far enough)."""
        if k >= len(steps) - 1:
            return None
        if not self.confirmed:
            return k + 1
        x, y = wmap.xs[steps[k].node], wmap.ys[steps[k].node]
        for m in range(k + 1, len(steps)):
            n = steps[m].node
            if math.hypot(wmap.xs[n] - x, wmap.ys[n] - y) >= self.length - LENGTH_EPS:
                return m
        return None

    def can_stop_at(self, wmap: WarehouseMap, steps: Sequence[Step], stops: Sequence[bool],
                    j: int) -> bool:
        """Whether the vehicle could stop at step j instead of passing it at speed."""
        if j == 0 or stops[j]:
            return True
        arc = steps[j].arc_in
        length = wmap.arcs[arc].length if arc is not None else 0.0
        return self.profile.arc_time(length, stops[j - 1], True) is not None

    def commit_time(self, wmap: WarehouseMap, steps: Sequence[Step], stops: Sequence[bool],
                    atimes: Sequence[float], dtimes: Sequence[float], k: int) -> float:
        """Confirmed windows: the last moment the vehicle can stop short of step k (k ≥ 1)."""
        for j in range(k - 1, -1, -1):
            if stops[j]:
                return dtimes[j]
            if self.can_stop_at(wmap, steps, stops, j):
                return atimes[j] - self.profile.decel_time_extra
        return dtimes[0]

    def spans(self, wmap: WarehouseMap, steps: Sequence[Step], held_from: float
              ) -> list[tuple[float, float]]:
        """The node window [start, end] of every step."""
        stops = [s.tnode for s in steps]
        atimes = [s.atime for s in steps]
        dtimes = [INF if s.dtime is None else s.dtime for s in steps]
        return self.spans_of(wmap, steps, stops, atimes, dtimes, held_from)

    def columns(self, wmap: WarehouseMap, route: Route, lane_class: int = 1
                ) -> WindowColumns:
        """The windows a route holds in this mode, as columns (what the compiled check
        reads; `objects` makes the windows themselves, without ids — the table gives them
        ids when they are committed —, which only a commit, or a conflict to word,
        needs): timetable, node windows [atime − c, dtime + c] (the start's from where the
        AGV's previous window there began, or the start time itself; the goal's with no
        end) and lane windows [dtime(u), atime(v)]; confirmed, node windows [commit,
        confirm] only. A lane window's direction is the arc's times the vehicle's
        `lane_class` (mixed fleets: only the same class may follow)."""
        steps = route.steps
        arcs: list[Arc] = []
        departures: list[float] = []
        if not self.confirmed:
            # The arc each step was reached by, as the search said (else looked up by its
            # ends), and the departure onto it.
            all_arcs = wmap.arcs
            arcs = [all_arcs[nxt.arc_in] if nxt.arc_in is not None
                    else _arc(wmap, step.node, nxt.node)
                    for step, nxt in pairwise(steps)]
            departures = [step.dtime for step in steps[:-1]]  # type: ignore[misc]
            assert None not in departures, "a route leaves every step but its last"
        return WindowColumns(route.agv_id, steps,
                             self.spans(wmap, steps, route.start_window_begin), arcs,
                             departures, lane_class)

    def spans_of(self, wmap: WarehouseMap, steps: Sequence[Step], stops: Sequence[bool],
                 atimes: Sequence[float], dtimes: Sequence[float], held_from: float
                 ) -> list[tuple[float, float]]:
        last = len(steps) - 1
        if not self.confirmed:  # [atime − c, dtime + c]: from held_from, the goal's no end
            c = self.profile.clearance
            out = [(atimes[k] - c, dtimes[k] + c) for k in range(len(steps))]
            out[0] = (held_from, out[0][1])
            out[last] = (out[last][0], INF)
            return out
        out = []
        for k in range(len(steps)):
            start = held_from if k == 0 else self.commit_time(wmap, steps, stops, atimes,
                                                              dtimes, k)
            m = self.pass_step(wmap, steps, k)
            out.append((start, INF if m is None else atimes[m]))
        return out


def _arc(wmap: WarehouseMap, tail: int, head: int) -> Arc:
    arc = wmap.arc_between(tail, head)
    assert arc is not None, "consecutive steps of a route are joined by an arc"
    return arc


@dataclass(slots=True)
class StepBounds:
    """Lower bounds the passing order and reports put on a route's remaining steps."""

    #: step -> its node window may start no earlier (the end of the window before it).
    window_after: dict[int, float]
    #: step k -> the vehicle may leave step k − 1 no earlier (lane order, timetable maps).
    lane_after: dict[int, float]
    #: step -> the vehicle may leave it no earlier (a delay; inf: a breakdown).
    leave_after: dict[int, float]


@dataclass(slots=True)
class Retimed:
    steps: list[Step]
    #: None, or (the step with no finite time, the step where the vehicle waits for it).
    blocked: tuple[int, int] | None


def _rotation(profile: VehicleProfile, step: Step, start_heading: float | None,
              first: bool) -> float:
    before = start_heading if first else step.heading_in
    if before is None or step.heading_out is None:
        return 0.0
    return profile.rotation(turn_angle(before, step.heading_out))


def retime_steps(
    model: ExecutionModel,
    wmap: WarehouseMap,
    steps: Sequence[Step],
    start_heading: float | None,
    held_from: float,
    fixed: int,
    fixed_arrival: float,
    bounds: StepBounds,
) -> Retimed:
    """The earliest drivable times for steps after `fixed` (whose arrival is
    `fixed_arrival`; steps before it are passed and keep their times) that are no earlier
    than now and meet `bounds`."""
    p = model.profile
    n = len(steps)
    stops = [s.tnode for s in steps]
    stops[-1] = True
    floor_a = [s.atime for s in steps]
    floor_d = [(-INF if s.dtime is None else s.dtime) for s in steps]
    min_dep = [-INF] * n
    for k, t in bounds.leave_after.items():
        min_dep[k] = max(min_dep[k], t)
        stops[k] = True
    rot = [_rotation(p, s, start_heading, i == 0) for i, s in enumerate(steps)]
    atimes = [s.atime for s in steps]
    dtimes = [INF if s.dtime is None else s.dtime for s in steps]

    def schedule() -> int | None:
        """Times from `fixed` on; the first step with no finite time, if any."""
        atimes[fixed] = fixed_arrival
        for j in range(fixed, n):
            if j == n - 1:
                dtimes[j] = INF
                break
            d = max(atimes[j] + rot[j], min_dep[j], floor_d[j]) if stops[j] else atimes[j]
            dtimes[j] = d
            if d == INF:
                return j + 1
            arc = steps[j + 1].arc_in
            length = wmap.arcs[arc].length if arc is not None else 0.0
            t = p.arc_time(length, stops[j], stops[j + 1])
            if t is None:  # too short to leave at speed from a stop: stop at its end too
                stops[j + 1] = True
                t = p.arc_time(length, stops[j], True)
                assert t is not None
            atimes[j + 1] = d + t
        return None

    for _ in range(8 * n + 8):
        endless = schedule()
        if endless is not None:
            return _result(steps, stops, atimes, dtimes, (endless, endless - 1))
        violation = _first_violation(model, wmap, steps, stops, atimes, dtimes, held_from,
                                     fixed, floor_a, bounds)
        if violation is None:
            return _result(steps, stops, atimes, dtimes, None)
        k, need = violation
        wait = next((j for j in range(k - 1, fixed - 1, -1)
                     if model.can_stop_at(wmap, steps, stops, j)), None)
        if wait is None:
            return _result(steps, stops, atimes, dtimes, (k, fixed))
        if need == INF:
            if not stops[wait]:
                stops[wait] = True  # it waits there with no end: a stop, and
                continue  # its departure no earlier than planned (the next start stays)
            return _result(steps, stops, atimes, dtimes, (k, wait))
        if not stops[wait]:
            stops[wait] = True  # times change; the next round measures the need again
        else:
            min_dep[wait] = dtimes[wait] + need
    raise AssertionError("re-timing did not settle")  # pragma: no cover


def backfill(model: ExecutionModel, wmap: WarehouseMap, steps: Sequence[Step],
             start_heading: float | None, since: int, reached: int) -> list[Step]:
    """The past as a report proves it: the vehicle reported step `since`, then arrived at
    step `reached` at that step's (new) arrival, so it left `since` and passed the steps
    between as late as the kinematics allow for that arrival, not as planned (else the
    timetable would say an arc took 0 s, or longer than it takes). The arrival at `since`
    is a fact and stays; a departure that would come before it (reports that the
    kinematics cannot explain) is clamped to it."""
    p = model.profile
    out = list(steps)
    t = out[reached].atime
    for j in range(reached - 1, since - 1, -1):
        s, nxt = out[j], out[j + 1]
        arc = nxt.arc_in
        length = wmap.arcs[arc].length if arc is not None else 0.0
        travel = p.arc_time(length, s.tnode, nxt.tnode)
        if travel is None:
            travel = p.arc_time(length, True, True) or 0.0
        depart = t - travel
        if j == since:
            if not s.tnode and depart > s.atime + TIME_EPS:
                # It did not pass at speed but waited there: it left from a stop.
                travel = p.arc_time(length, True, nxt.tnode) or travel
                depart = t - travel
                s = Step(s.node, s.atime, s.dtime, True, s.heading_in, s.heading_out,
                         s.arc_in)
            least = s.atime + (_rotation(p, s, start_heading, j == 0) if s.tnode else 0.0)
            out[j] = _timed(s, s.atime, max(depart, least))
            break
        dwell = _rotation(p, s, start_heading, j == 0) if s.tnode else 0.0
        out[j] = _timed(s, depart - dwell, depart)
        t = depart - dwell
    return out


def _timed(s: Step, atime: float, dtime: float) -> Step:
    return Step(s.node, _clean(atime), _clean(dtime), s.tnode or dtime > atime + TIME_EPS,
                s.heading_in, s.heading_out, s.arc_in)


def _first_violation(
    model: ExecutionModel, wmap: WarehouseMap, steps: Sequence[Step], stops: list[bool],
    atimes: list[float], dtimes: list[float], held_from: float, fixed: int,
    floor_a: list[float], bounds: StepBounds,
) -> tuple[int, float] | None:
    c = model.profile.clearance
    for k in range(fixed + 1, len(steps)):
        need = floor_a[k] - atimes[k]
        bound = bounds.window_after.get(k)
        if bound is not None:
            start = (model.commit_time(wmap, steps, stops, atimes, dtimes, k)
                     if model.confirmed else atimes[k] - c)
            need = max(need, bound - start)
        lane = bounds.lane_after.get(k)
        if lane is not None:
            need = max(need, lane - dtimes[k - 1])
        if need > TIME_EPS:
            return k, need
    return None


def _result(steps: Sequence[Step], stops: list[bool], atimes: list[float],
            dtimes: list[float], blocked: tuple[int, int] | None) -> Retimed:
    out: list[Step] = []
    last = len(steps) - 1
    for k, s in enumerate(steps):
        if blocked is not None and k > blocked[1]:
            out.append(s)  # no finite time: keeps its last one
            continue
        d: float | None = None if k == last else dtimes[k]
        if d is not None and d == INF:
            d = s.dtime  # a breakdown: it stands there, with no known departure
        out.append(Step(s.node, _clean(atimes[k]), None if d is None else _clean(d),
                        stops[k] or (d is not None and d > atimes[k] + TIME_EPS),
                        s.heading_in, s.heading_out, s.arc_in))
    return Retimed(out, blocked)


def _clean(t: float) -> float:
    # Keep times readable: sums of arc times drift in the last bits.
    return round(t, 9)
