"""Brute-force reference planner, for tests only (imports nothing from ``app``).

A time-expanded Dijkstra over ``(kind, node, heading, time index)`` on a grid of step
``dt``; it finds the earliest conflict-free arrival of one vehicle among fixed windows of
others, to check that the real planner is optimal (docs/planning-model.md §2, §4, §5).

Motion model:

* ``STOP(n, h, k)``: stopped at ``n`` facing ``h`` at ``t_k = start_time + k·dt``. From it:
  wait one step, rotate (``t_r·θ/90°``, only to a heading of an arc leaving ``n``), or run
  along an arc whose direction is ``h`` (within 1°) and arrive stopped or at speed.
* ``MOVE(n, h, k)``: passing ``n`` at speed at ``t_k`` with heading ``h``; it must leave at
  once on an arc straight on (< 1° change), arriving stopped or at speed.
* Arc times are §2's (trapezoid / triangular; infeasible combinations are not offered).

Occupancy, checked exactly (float, §4 tolerance) against the blocked windows:

* a pass at speed holds ``[t − c, t + c]``;
* a stay is checked piece by piece so that the union of pieces is exactly
  ``[atime − c, dtime + c]``: arrival ``[t − c, t + c]``, then each wait / rotation from
  ``t_k`` to ``t_j`` checks ``[t_k − c, t_j + c]`` (pieces overlap by ``2c``, so no
  window can slip between them). In the initial stay, pieces are clipped to begin at
  ``start_time`` (the start window begins at the start time itself);
* reaching the goal stopped requires ``[atime − c, ∞)`` free (the vehicle parks forever);
  waiting at the goal before parking never helps, so this is checked at arrival only;
* a traversal ``[dtime(u), atime(v)]`` of lane ``{u, v}`` in direction ``u → v`` must not
  overlap a blocked window in the opposite direction (head-on) nor leave in another order
  than it entered against a blocked window in the same direction (overtaking).

All kinematic times must be multiples of ``dt`` (a ``ValueError`` says otherwise); the window
bounds should be too, or the optimum may fall between grid points.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Hashable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from tests.support.checker import (
    INF,
    STRAIGHT_DEG,
    PlainMap,
    Profile,
    arc_time,
    as_map,
    norm_deg,
    order_reversed,
    overlaps,
    rotation_time,
    turn_angle,
)

NodeId = Hashable
BlockedNode = tuple[NodeId, float, float]
"""``(node, start, end)`` of another holder."""
BlockedLane = tuple[NodeId, NodeId, float, float]
"""``(u, v, start, end)`` of another holder on lane ``{u, v}`` in direction ``u → v``."""

STOP, MOVE, GOAL = 0, 1, 2
State = tuple[int, NodeId, float, int, bool]
"""``(kind, node, heading, k, fresh)``; ``fresh``: still in the initial stay at the start."""


def _ticks(t: float, dt: float, what: str) -> int:
    k = round(t / dt)
    if abs(k * dt - t) > 1e-9:
        raise ValueError(f"{what} = {t} s is not a multiple of dt = {dt}")
    return k


@dataclass(frozen=True)
class _Arc:
    to: NodeId
    heading: float
    ticks: dict[tuple[bool, bool], int | None]
    """Arc time in ticks for (start stopped, end stopped); None = infeasible."""


class _Search:
    def __init__(
        self,
        graph: PlainMap,
        profile: Profile,
        blocked_nodes: Iterable[BlockedNode],
        blocked_lanes: Iterable[BlockedLane],
        start_time: float,
        dt: float,
    ) -> None:
        self.g = graph
        self.p = profile
        self.t0 = float(start_time)
        self.dt = dt
        self.c = profile.c
        self.node_blocks: dict[NodeId, list[tuple[float, float]]] = {}
        for n, s, e in blocked_nodes:
            self.node_blocks.setdefault(n, []).append((float(s), float(e)))
        self.lane_blocks: dict[frozenset[NodeId], list[BlockedLane]] = {}
        for u, v, s, e in blocked_lanes:
            self.lane_blocks.setdefault(frozenset((u, v)), []).append((u, v, float(s), float(e)))
        self.out: dict[NodeId, list[_Arc]] = {}
        for u in graph.nodes:
            arcs = []
            for v in graph.successors(u):
                length = graph.arcs[(u, v)]
                ticks: dict[tuple[bool, bool], int | None] = {}
                for s_stop in (True, False):
                    for e_stop in (True, False):
                        t = arc_time(profile, length, s_stop, e_stop)
                        ticks[(s_stop, e_stop)] = (
                            None if t is None else _ticks(t, dt, f"arc time {u}->{v}")
                        )
                arcs.append(_Arc(v, graph.heading(u, v), ticks))
            self.out[u] = arcs
        self.rot_cache: dict[tuple[float, float], int] = {}

    def t(self, k: int) -> float:
        return self.t0 + k * self.dt

    def node_free(self, n: NodeId, lo: float, hi: float) -> bool:
        return not any(overlaps(lo, hi, s, e) for s, e in self.node_blocks.get(n, ()))

    def lane_free(self, u: NodeId, v: NodeId, s: float, e: float) -> bool:
        for bu, bv, bs, be in self.lane_blocks.get(frozenset((u, v)), ()):
            if (bu, bv) == (v, u) and overlaps(s, e, bs, be):
                return False
            if (bu, bv) == (u, v) and order_reversed(s, e, bs, be):
                return False
        return True

    def rot_ticks(self, h1: float, h2: float) -> int:
        key = (h1, h2)
        if key not in self.rot_cache:
            need = rotation_time(self.p, turn_angle(h1, h2))
            self.rot_cache[key] = _ticks(need, self.dt, "rotation time")
        return self.rot_cache[key]

    def stay_lo(self, k: int, fresh: bool) -> float:
        lo = self.t(k) - self.c
        return max(lo, self.t0) if fresh else lo


def reference_plan(
    graph: Any,
    profile: Profile | Mapping[str, Any],
    start: NodeId,
    goal: NodeId,
    start_time: float,
    start_heading: float | None = None,
    blocked_nodes: Iterable[BlockedNode] = (),
    blocked_lanes: Iterable[BlockedLane] = (),
    dt: float = 0.25,
    horizon: float = 60.0,
) -> dict[str, Any] | None:
    """The earliest-arriving conflict-free route, in the checker's route format
    (``agv_id`` ``"ref"``), or ``None`` if none arrives within ``start_time + horizon``.

    ``start_heading`` ``None`` means free (no rotation charged before the first run).
    """
    g = as_map(graph)
    p = Profile.coerce(profile)
    sr = _Search(g, p, blocked_nodes, blocked_lanes, start_time, dt)
    k_max = math.floor(horizon / dt + 1e-9)
    t0 = float(start_time)

    def single_step_route() -> dict[str, Any]:
        step = {
            "node": start,
            "atime": t0,
            "dtime": None,
            "tNode": True,
            "heading_in": start_heading,
            "heading_out": None,
        }
        return {"agv_id": "ref", "start_time": t0, "steps": [step]}

    if not sr.node_free(start, t0, t0 + p.c):
        return None
    if start == goal and sr.node_free(start, t0, INF):
        return single_step_route()

    if start_heading is not None:
        init_headings = [norm_deg(start_heading)]
    else:
        init_headings = sorted({a.heading for a in sr.out[start]})
    parent: dict[State, State | None] = {}
    heap: list[tuple[int, int, State]] = []
    seq = itertools.count()

    def push(state: State, prev: State | None) -> None:
        if state not in parent and state[3] <= k_max:
            parent[state] = prev
            heapq.heappush(heap, (state[3], next(seq), state))

    for h in init_headings:
        push((STOP, start, h, 0, True), None)

    closed: set[State] = set()
    while heap:
        _, _, st = heapq.heappop(heap)
        if st in closed:
            continue
        closed.add(st)
        kind, n, h, k, fresh = st
        if kind == GOAL:
            return _reconstruct(sr, st, parent, start_heading)

        if kind == STOP:
            lo = sr.stay_lo(k, fresh)
            if sr.node_free(n, lo, sr.t(k + 1) + p.c):  # wait one step
                push((STOP, n, h, k + 1, fresh), st)
            for h2 in {a.heading for a in sr.out[n]}:  # rotate towards a leaving arc
                if turn_angle(h, h2) < STRAIGHT_DEG:
                    continue
                k2 = k + sr.rot_ticks(h, h2)
                if sr.node_free(n, lo, sr.t(k2) + p.c):
                    push((STOP, n, h2, k2, fresh), st)

        for arc in sr.out[n]:  # run along a straight-on arc
            if turn_angle(h, arc.heading) >= STRAIGHT_DEG:
                continue
            for e_stop in (True, False):
                dk = arc.ticks[(kind == STOP, e_stop)]
                if dk is None:
                    continue
                k2 = k + dk
                ta = sr.t(k2)
                if not sr.lane_free(n, arc.to, sr.t(k), ta):
                    continue
                if not sr.node_free(arc.to, ta - p.c, ta + p.c):
                    continue
                if not e_stop:
                    push((MOVE, arc.to, arc.heading, k2, False), st)
                    continue
                push((STOP, arc.to, arc.heading, k2, False), st)
                if arc.to == goal and sr.node_free(goal, ta - p.c, INF):
                    push((GOAL, arc.to, arc.heading, k2, False), st)
    return None


def earliest_arrival(
    graph: Any,
    profile: Profile | Mapping[str, Any],
    start: NodeId,
    goal: NodeId,
    start_time: float,
    start_heading: float | None = None,
    blocked_nodes: Iterable[BlockedNode] = (),
    blocked_lanes: Iterable[BlockedLane] = (),
    dt: float = 0.25,
    horizon: float = 60.0,
) -> float | None:
    """Earliest conflict-free arrival time at ``goal`` (absolute), or ``None``."""
    route = reference_plan(
        graph,
        profile,
        start,
        goal,
        start_time,
        start_heading,
        blocked_nodes,
        blocked_lanes,
        dt,
        horizon,
    )
    return None if route is None else float(route["steps"][-1]["atime"])


def _reconstruct(
    sr: _Search,
    goal_state: State,
    parent: Mapping[State, State | None],
    start_heading: float | None,
) -> dict[str, Any]:
    chain: list[State] = []
    cur: State | None = goal_state
    while cur is not None:
        chain.append(cur)
        cur = parent[cur]
    chain.reverse()

    _, start, _, k0, _ = chain[0]
    steps: list[dict[str, Any]] = [
        {
            "node": start,
            "atime": sr.t(k0),
            "dtime": None,
            "tNode": True,
            "heading_in": None if start_heading is None else norm_deg(start_heading),
            "heading_out": None,
        }
    ]
    for prev, st in itertools.pairwise(chain):
        kind, node, heading, k, _ = st
        if node == prev[1] and kind == STOP and prev[0] == STOP:
            continue  # wait or rotation in place
        # one arc (GOAL is pushed by the arriving run): close the current step, open the next
        steps[-1]["dtime"] = sr.t(prev[3])
        steps[-1]["heading_out"] = heading
        steps.append(
            {
                "node": node,
                "atime": sr.t(k),
                "dtime": sr.t(k) if kind == MOVE else None,
                "tNode": kind != MOVE,
                "heading_in": heading,
                "heading_out": None,
            }
        )
    return {"agv_id": "ref", "start_time": sr.t0, "steps": steps}
