"""Test-side models of execution (planning-model.md §7, api-contract.md "Execution"),
written from the contract and importing nothing from ``app``:

* :func:`drive`: an event simulation of AGVs that drive their routes. An ``eager`` AGV
  leaves a node as soon as its kinematics allow (rotation done, delay over) and the next
  step is released, and drives every arc at cruise speed (instantaneous profiles only);
  a ``timetable`` AGV leaves each node at its planned ``dtime`` (the route as re-timed
  at that moment) and counts it when the next step is not released by then. Both report
  their arrival at every node, with the time, and announce every stop of a
  :class:`Disruptions` plan (a delay, or a breakdown ended later by a finite delay)
  before it. The simulation talks to the fleet only through a :class:`FleetPort`.
  What each AGV really did is kept as legs of ``(node, arrive, leave)``, which
  :func:`executed_routes` turns into route dicts for ``tests/support/checker.py``.
* :func:`reference_retime`: the re-timing §7 asks for, by plain global fixed-point
  iteration over all routes (instantaneous profiles): the least timetable that keeps
  reported times, moves no unreported step earlier, keeps each route's own kinematics
  and delays, and starts every node window no earlier than the end of every window of
  another holder before it in that node's passing order (lanes too, on timetable maps),
  a wait going to the node just before the constraint (on an instantaneous profile the
  vehicle can stop anywhere), which becomes a stop.

Times are seconds; headings degrees counter-clockwise from +x, as in the checker.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from tests.support.checker import EPS, PlainMap, Profile, as_map, rotation_time, turn_angle

INF = math.inf

NodeId = Hashable
PlainStep = Mapping[str, Any]
"""``{"node", "atime", "dtime", "tNode", "heading_in", "heading_out"}`` (checker format)."""


def _instantaneous(profile: Profile | Mapping[str, Any]) -> Profile:
    p = Profile.coerce(profile)
    if p.a is not None or p.d is not None:
        raise ValueError("these models cover instantaneous speed changes only (a = d = None)")
    return p


def turn_time(profile: Profile, before: float | None, after: float | None) -> float:
    """Rotation time from heading `before` to `after` (0 if either is free)."""
    if before is None or after is None:
        return 0.0
    return rotation_time(profile, turn_angle(before, after))


# ================================================================== the executor


@dataclass
class RouteView:
    """What an AGV's controller sees of its route."""

    steps: Sequence[PlainStep]
    released_until: int
    reported: int
    start_heading: float | None = None


class FleetPort(Protocol):
    """The calls the simulation makes; the test wires them to the fleet."""

    def route(self, agv: str) -> RouteView: ...

    def report(self, agv: str, node: NodeId, time: float, step: int) -> None: ...

    def delay(self, agv: str, node: NodeId, until: float | None) -> None: ...

    def goal_reached(self, agv: str, node: NodeId, time: float) -> bool:
        """Called when an AGV reports its goal: True if it got a next route to drive."""
        ...

    def heartbeat(self, after: float) -> float | None:
        """Nothing moves and some AGV waits for a release: send the clock heartbeat a fleet
        controller sends while nothing else happens, at the next time after `after` when
        something passes with the clock (a hold's end); that time, or None if nothing
        ever will."""
        ...


@dataclass
class Disruptions:
    """Where AGVs stop unplanned. ``delays[(agv, leg, step)] = seconds``: on arriving at
    that step (step 0: at its start) the AGV announces ``delay(until=now + seconds)`` and
    stands that long; ``breakdowns[(agv, leg, step)] = seconds``: it announces
    ``delay(until=None)``, stands that long, then announces ``delay(until=that time)``;
    ``hesitations[(agv, leg, step)] = seconds``: it stands that much longer than it must
    and says nothing (its next report comes late)."""

    delays: dict[tuple[str, int, int], float] = field(default_factory=dict)
    breakdowns: dict[tuple[str, int, int], float] = field(default_factory=dict)
    hesitations: dict[tuple[str, int, int], float] = field(default_factory=dict)


@dataclass
class Visit:
    node: NodeId
    arrive: float
    leave: float | None  # None: still there (its goal, or stuck)
    heading_in: float | None
    heading_out: float | None


@dataclass
class Execution:
    """What happened: each AGV's legs (one per route it drove), what it waited for."""

    legs: dict[str, list[list[Visit]]]
    arrived: dict[str, bool]
    #: (agv, step, time released, time it was ready to leave) for every release wait.
    release_waits: list[tuple[str, int, float, float]]
    #: AGVs that could not go on when nothing else was left to happen.
    stuck: list[str]
    #: Number of fleet calls made.
    calls: int = 0

    @property
    def deadlocked(self) -> bool:
        return bool(self.stuck)


@dataclass
class _Agv:
    name: str
    leg: int = 0
    step: int = 0  # the node it stands at (or is arriving at)
    ready: float = 0.0  # earliest departure by kinematics and delays
    broken_until: float | None = None  # a breakdown that ends then
    moving: bool = False
    done: bool = False


_ARRIVE, _REPAIR, _DEPART = 0, 1, 2


def drive(
    port: FleetPort,
    graph: Any,
    profile: Profile | Mapping[str, Any],
    agvs: Sequence[str],
    disruptions: Disruptions | None = None,
    mode: str = "eager",
    time_limit: float = 10_000.0,
) -> Execution:
    """Drive every AGV of `agvs` along its route from its start until it parks at its
    goal (and any next routes `goal_reached` gives it). Events are taken in time order;
    at one instant arrivals (reports) come before departures, so a departure sees every
    release that instant's reports gave."""
    if mode not in ("eager", "timetable"):
        raise ValueError(mode)
    g: PlainMap = as_map(graph)
    p = _instantaneous(profile)
    plan = disruptions or Disruptions()
    state = {a: _Agv(a) for a in agvs}
    legs: dict[str, list[list[Visit]]] = {a: [] for a in agvs}
    waits: list[tuple[str, int, float, float]] = []
    calls = 0
    blocked_since: dict[str, float] = {}
    queue: list[tuple[float, int, int, str]] = []
    seq = 0

    def push(t: float, kind: int, agv: str) -> None:
        nonlocal seq
        seq += 1
        heapq.heappush(queue, (t, kind, seq, agv))

    def arrive(a: _Agv, t: float) -> None:
        """At step `a.step` at time t (its start when it is step 0): announce stops, note
        how soon it may leave."""
        nonlocal calls
        view = port.route(a.name)
        steps = view.steps
        s = steps[a.step]
        if a.step == 0:
            legs[a.name].append([])
        legs[a.name][-1].append(Visit(s["node"], t, None, s["heading_in"], s["heading_out"]))
        if a.step == len(steps) - 1:
            calls += 1
            if port.goal_reached(a.name, s["node"], t):
                a.leg += 1
                a.step = 0
                arrive(a, t)
            else:
                a.done = True
            return
        before = view.start_heading if a.step == 0 else s["heading_in"]
        a.ready = t + turn_time(p, before, s["heading_out"])
        key = (a.name, a.leg, a.step)
        if key in plan.breakdowns:
            calls += 1
            port.delay(a.name, s["node"], None)
            a.broken_until = t + plan.breakdowns[key]
            push(a.broken_until, _REPAIR, a.name)
            return
        if key in plan.delays:
            until = t + plan.delays[key]
            calls += 1
            port.delay(a.name, s["node"], until)
            a.ready = max(a.ready, until)
        a.ready += plan.hesitations.get(key, 0.0)
        push(a.ready, _DEPART, a.name)

    now = -INF

    def wake(t: float) -> None:
        """A fleet call may have released steps: AGVs waiting for one try again now."""
        for name in list(blocked_since):
            other = state[name]
            if not other.moving and not other.done:
                push(t, _DEPART, name)

    for a in state.values():
        arrive(a, float(port.route(a.name).steps[0]["atime"]))


    while True:
        if not queue:
            beat = port.heartbeat(now) if blocked_since else None
            if beat is None:
                break
            calls += 1
            now = max(now, beat)
            wake(now)
            continue
        t, kind, _, name = heapq.heappop(queue)
        if t > time_limit:
            break
        now = max(now, t)
        a = state[name]
        if kind == _ARRIVE:
            view = port.route(name)
            node = view.steps[a.step]["node"]
            calls += 1
            port.report(name, node, t, a.step)
            a.moving = False
            arrive(a, t)
            wake(now)
            continue
        if kind == _REPAIR:
            view = port.route(name)
            node = view.steps[a.step]["node"]
            calls += 1
            port.delay(name, node, t)
            a.broken_until = None
            a.ready = max(a.ready, t) + plan.hesitations.get((name, a.leg, a.step), 0.0)
            push(a.ready, _DEPART, name)
            wake(now)
            continue
        # _DEPART: try to leave.
        if a.moving or a.done or a.broken_until is not None or t < a.ready - EPS:
            continue
        view = port.route(name)
        steps = view.steps
        leave = max(now, a.ready)
        if mode == "timetable":
            planned = steps[a.step]["dtime"]
            if planned is not None and planned > leave + EPS:
                push(planned, _DEPART, name)
                continue
        if view.released_until <= a.step:
            blocked_since.setdefault(name, leave)
            continue  # a report or repair will wake it
        if name in blocked_since:
            waits.append((name, a.step, leave, blocked_since.pop(name)))
        visit = legs[name][-1][-1]
        visit.leave = leave
        nxt = steps[a.step + 1]
        length = g.arcs[(steps[a.step]["node"], nxt["node"])]
        a.step += 1
        a.moving = True
        push(leave + length / p.v, _ARRIVE, name)

    stuck = [a.name for a in state.values() if not a.done]
    return Execution(legs, {a: s.done for a, s in state.items()}, waits, stuck, calls)


def executed_routes(execution: Execution,
                    held_from: Mapping[str, float] | None = None) -> list[dict[str, Any]]:
    """Each leg an AGV drove as a checker route: arrive/leave as atime/dtime, a stop
    wherever it stood still or turned. ``held_from[agv]``: since when the AGV stood at
    the start of its first leg (-inf: all along; default: from that leg's start)."""
    out: list[dict[str, Any]] = []
    for agv, legs in execution.legs.items():
        for n, leg in enumerate(legs):
            steps = []
            last = len(leg) - 1
            for i, v in enumerate(leg):
                turned = (v.heading_in is not None and v.heading_out is not None
                          and i not in (0, last)
                          and turn_angle(v.heading_in, v.heading_out) >= 1.0)
                stood = v.leave is None or v.leave > v.arrive + EPS
                steps.append({"node": v.node, "atime": v.arrive,
                              "dtime": None if i == last else v.leave,
                              "tNode": i in (0, last) or stood or turned,
                              "heading_in": v.heading_in,
                              "heading_out": None if i == last else v.heading_out})
            route: dict[str, Any] = {"agv_id": agv, "start_time": leg[0].arrive,
                                     "steps": steps}
            if n == 0 and held_from is not None and agv in held_from:
                route["held_from"] = held_from[agv]
            out.append(route)
    return out


# ============================================================ reference re-timing


@dataclass
class RefRoute:
    """One route as the reference takes it. ``steps`` in checker format (node ids,
    headings in degrees); ``reported``: its last reported step, which it reached at
    ``reported_time``; ``delay``: ``(step, until)``, the AGV may not leave that step
    before ``until`` (inf: a breakdown); ``since``: the step reported before ``reported``,
    if this is a new report (the steps from it on are then the past the report proves)."""

    agv: str
    steps: Sequence[PlainStep]
    reported: int
    reported_time: float
    start_heading: float | None = None
    delay: tuple[int, float] | None = None
    since: int | None = None


@dataclass
class RefResult:
    atimes: dict[str, list[float]]
    #: Departure times, inf where no finite time exists; the goal's is None.
    dtimes: dict[str, list[float | None]]
    stops: dict[str, list[bool]]
    rounds: int

    def blocked_from(self, agv: str) -> int | None:
        """The step the AGV waits at with no end (a breakdown, or behind one), or None."""
        for k, d in enumerate(self.dtimes[agv]):
            if d is not None and d == INF:
                return k
        return None


def pass_index(g: PlainMap, steps: Sequence[PlainStep], k: int, length: float) -> int | None:
    """Confirmed windows: the first later step at least `length` from step k's node
    (its arrival there ends the window); None for the goal, or if none is that far."""
    x, y = g.nodes[steps[k]["node"]]
    for m in range(k + 1, len(steps)):
        x2, y2 = g.nodes[steps[m]["node"]]
        if math.hypot(x2 - x, y2 - y) >= length - 1e-9:
            return m
    return None


def reference_retime(
    graph: Any,
    profile: Profile | Mapping[str, Any],
    mode: str,
    routes: Sequence[RefRoute],
    node_order: Mapping[NodeId, Sequence[tuple[str, int]]],
    lane_order: Mapping[frozenset[NodeId], Sequence[tuple[str, int]]] | None = None,
    length: float | None = None,
    max_rounds: int = 10_000,
) -> RefResult:
    """The least timetable of §7's re-timing, by global fixed-point iteration.

    ``node_order[node]``: the windows still held at that node as ``(agv, step)``, in
    passing order (by start as committed; re-timing never changes it);
    ``lane_order[frozenset({u, v})]``: the traversals of that lane still held as ``(agv,
    step the AGV leaves from)``, in the order they were committed (timetable maps;
    opposite directions must not overlap). ``length``: the vehicle's length for
    confirmed windows (default ``2·v·c``).

    Each route's departure from step j ≥ its reported step is the largest of: its
    arrival plus its rotation there, its old departure (nothing unreported moves
    earlier), its delay's ``until``, and every order bound on the step after it: the
    window of step k starts at the departure from k − 1 (confirmed, instantaneous: the
    last moment it can still stop short of k) or at ``atime_k − c`` (timetable), and must
    not start before the end of any window of another holder before it at k's node; on
    timetable maps its traversal into k must not start before an opposite traversal
    before it has ended. Windows end at the arrival at the step that confirms leaving
    (confirmed) or at ``dtime + c`` (timetable); the goal's never. Arrivals follow by
    arc time ``L / v``. Steps up to the reported one keep their times (the reported
    one's arrival is ``reported_time``), except the past a new report proves (``since``):
    the departure from ``since`` and the steps after it up to the reported one, which are
    set back from the reported arrival by the arc times."""
    g = as_map(graph)
    p = _instantaneous(profile)
    if mode not in ("confirmed", "timetable"):
        raise ValueError(mode)
    confirmed = mode == "confirmed"
    body = 2 * p.v * p.c if length is None else length
    by_agv = {r.agv: r for r in routes}

    # Fixed per route: rotation at each step, arc time into each step, which step ends
    # each window (confirmed).
    rot: dict[str, list[float]] = {}
    arc: dict[str, list[float]] = {}
    ends_at: dict[str, list[int | None]] = {}
    for r in routes:
        steps = r.steps
        rot[r.agv] = [turn_time(p, r.start_heading if j == 0 else s["heading_in"],
                                s["heading_out"]) for j, s in enumerate(steps)]
        arc[r.agv] = [0.0] + [g.arcs[(steps[j - 1]["node"], steps[j]["node"])] / p.v
                              for j in range(1, len(steps))]
        ends_at[r.agv] = [pass_index(g, steps, k, body) if confirmed else None
                          for k in range(len(steps))]

    # Current values: start from each route's old times with its reported arrival.
    atimes: dict[str, list[float]] = {}
    dtimes: dict[str, list[float]] = {}
    for r in routes:
        atimes[r.agv] = [float(s["atime"]) for s in r.steps]
        dtimes[r.agv] = [INF if s["dtime"] is None else float(s["dtime"]) for s in r.steps]
        atimes[r.agv][r.reported] = r.reported_time

    def window_end(agv: str, m: int) -> float:
        steps = by_agv[agv].steps
        if m == len(steps) - 1:
            return INF
        if confirmed:
            e = ends_at[agv][m]
            return INF if e is None else atimes[agv][e]
        return dtimes[agv][m] + p.c

    # Who is before whom: (agv, step) -> the windows of other holders before it.
    before: dict[tuple[str, int], list[tuple[str, int]]] = {}
    for order in node_order.values():
        for i, (agv, k) in enumerate(order):
            before[(agv, k)] = [(h, m) for h, m in order[:i] if h != agv]
    lanes_before: dict[tuple[str, int], list[tuple[str, int]]] = {}
    if not confirmed:
        for order in (lane_order or {}).values():
            for i, (agv, j) in enumerate(order):
                u = by_agv[agv].steps[j]["node"]
                lanes_before[(agv, j)] = [
                    (h, m) for h, m in order[:i]
                    if h != agv and by_agv[h].steps[m]["node"] != u  # the other way
                ]

    def departure_bound(agv: str, j: int) -> float:
        """The order bound on leaving step j (for the window of step j + 1)."""
        k = j + 1
        bound = -INF
        for h, m in before.get((agv, k), ()):
            end = window_end(h, m)
            bound = max(bound, end if confirmed else end + p.c - arc[agv][k])
        for h, m in lanes_before.get((agv, j), ()):
            bound = max(bound, atimes[h][m + 1])
        return bound

    # The past a new report proves: the AGV left the step reported before as late as the
    # arc times allow for the reported arrival, passing the steps in between on the way
    # (waiting only to rotate); its arrival at that earlier step stays. Fixed before the
    # iteration: windows it held longer than planned bound the ones after them.
    for r in routes:
        if r.since is None or r.since >= r.reported:
            continue
        agv = r.agv
        a, d = atimes[agv], dtimes[agv]
        t = a[r.reported]
        for j in range(r.reported - 1, r.since - 1, -1):
            dep = t - arc[agv][j + 1]
            turn = rot[agv][j] if r.steps[j]["tNode"] or j == r.since else 0.0
            if j == r.since:
                d[j] = max(dep, a[j] + turn)
                break
            d[j] = dep
            a[j] = dep - turn
            t = a[j]

    rounds = 0
    changed = True
    while changed:
        rounds += 1
        if rounds > max_rounds:
            raise AssertionError("reference re-timing did not settle")
        changed = False
        for r in routes:
            agv, steps = r.agv, r.steps
            a, d = atimes[agv], dtimes[agv]
            last = len(steps) - 1
            for j in range(r.reported, last):
                old_d = steps[j]["dtime"]
                dep = max(a[j] + rot[agv][j], float(old_d), departure_bound(agv, j))
                if r.delay is not None and r.delay[0] == j:
                    dep = max(dep, r.delay[1])
                if dep != d[j]:
                    d[j] = dep
                    changed = True
                arr = d[j] + arc[agv][j + 1]
                if arr != a[j + 1]:
                    a[j + 1] = arr
                    changed = True
            if d[last] != INF:
                d[last] = INF

    stops: dict[str, list[bool]] = {}
    out_d: dict[str, list[float | None]] = {}
    for r in routes:
        last = len(r.steps) - 1
        a, d = atimes[r.agv], dtimes[r.agv]
        stops[r.agv] = [
            bool(s["tNode"]) or (j >= r.reported and (
                j == last or d[j] > a[j] + EPS
                or (r.delay is not None and r.delay[0] == j)))
            for j, s in enumerate(r.steps)]
        out_d[r.agv] = [None if j == last else d[j] for j in range(last + 1)]
    return RefResult(atimes, out_d, stops, rounds)
