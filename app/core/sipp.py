"""The default planner: safe-interval path planning over *stopped* states (§5).

A state is (node, arc it arrived on, safe interval of the node): the vehicle stands there,
heading along that arc, at the earliest time g. A move rotates, waits if it must, then
runs straight through k ≥ 1 arcs at speed and stops; the nodes passed mid-run and every
lane are checked inside the move, and the departure is the earliest that clears them all.
Earliest arrival dominates within a stopped state, which keeps the search complete and
optimal (the trap of arc-level SIPP with moving states, SIPP-IP, does not arise).

Runs are generated lazily: a `Run` cursor in the open list stands for "running through
this node, straight on", with the admissible bound of every stop still ahead on it, so a
long aisle costs only as many entries as the search actually looks at.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

from app.core.graph import WarehouseMap
from app.core.heuristics import HeuristicTable
from app.core.kinematics import TIME_EPS, VehicleProfile, turn_angle
from app.core.reservations import ReservationTable, SafeIntervals, overlaps
from app.core.route import Step
from app.core.search import Successor

__all__ = ["Run", "SippEnvironment", "StateKey"]

INF = math.inf
StateKey = tuple[int, int, int]  # (node, arc arrived on or -1 at the start, interval index)
_FAIL = -INF  # "no departure time works": a real departure is always finite


@dataclass(slots=True, eq=False)
class Run:
    """A straight run in progress: arcs a_1 … a_k left from `origin` (identity-hashed)."""

    origin: StateKey
    parent: Run | None
    arc: int
    k: int
    enter: float  # offset (from departure) of entering this arc
    stop_off: float | None  # offset of stopping at its head, None if impossible
    pass_off: float | None  # offset of passing its head at speed, None if impossible
    t_dep: float  # earliest departure that clears every node and lane before this arc
    latest: float  # the origin's safe interval ends: depart by then
    count: int  # stops and turns once this run has stopped


class SippEnvironment:
    """The search environment of one request (all state local to it)."""

    def __init__(
        self,
        wmap: WarehouseMap,
        profile: VehicleProfile,
        table: ReservationTable,
        heuristic: HeuristicTable,
        agv_id: str,
        start: int,
        goal: int,
        start_time: float,
        start_heading: float | None,
        start_latest: float,
    ) -> None:
        self.map = wmap
        self.arcs = wmap.arcs
        self.profile = profile
        self.table = table
        self.h = heuristic
        self.agv = agv_id
        self.start = start
        self.goal = goal
        self.start_time = start_time
        self.start_heading = start_heading
        self.start_latest = start_latest
        self._safe: dict[int, SafeIntervals] = {}

    # -- SearchEnvironment ----------------------------------------------------------------
    def start_states(self) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        h = self.h.at_start(self.map, self.profile, self.start, self.start_heading)
        if h < INF:
            yield (self.start, -1, 0), self.start_time, 0, h, None

    def is_goal(self, key: StateKey | Run) -> bool:
        if isinstance(key, Run) or key[0] != self.goal:
            return False
        return self._latest(key) == INF

    def successors(
        self, key: StateKey | Run, g: float, count: int
    ) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        if isinstance(key, Run):
            yield from self._advance(key)
        else:
            yield from self._leave(key, g, count)

    # -- moves ------------------------------------------------------------------------------
    def safe(self, node: int) -> SafeIntervals:
        found = self._safe.get(node)
        if found is None:
            found = self._safe[node] = self.table.safe_intervals(node, exclude=self.agv)
        return found

    def _latest(self, key: StateKey) -> float:
        if key[1] == -1 and key[0] == self.start and key[2] == 0:
            return self.start_latest
        return self.safe(key[0]).his[key[2]]

    def _leave(
        self, key: StateKey, g: float, count: int
    ) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        node, arc_in, _ = key
        heading = self.arcs[arc_in].heading if arc_in >= 0 else self.start_heading
        latest = self._latest(key)
        for b in self.map.out_arcs[node]:
            angle = 0.0 if heading is None else turn_angle(heading, self.arcs[b].heading)
            ready = g + self.profile.rotation(angle)
            if ready > latest + TIME_EPS:
                continue
            run = self._run(key, None, b, 0.0, True, ready, latest, count + 1 + (angle > 0))
            if run is not None:
                yield run, ready, run.count, self._bound(run), None

    def _run(
        self, origin: StateKey, parent: Run | None, arc: int, enter: float, stopped: bool,
        t_dep: float, latest: float, count: int,
    ) -> Run | None:
        a = self.arcs[arc]
        stop = self.profile.arc_time(a.length, stopped, True)
        go = None
        if self.map.straight_next[arc]:
            go = self.profile.arc_time(a.length, stopped, False)
        if stop is None and go is None:
            return None
        k = 1 if parent is None else parent.k + 1
        return Run(
            origin, parent, arc, k,
            enter,
            None if stop is None else enter + stop,
            None if go is None else enter + go,
            t_dep, latest, count,
        )

    def _bound(self, run: Run) -> float:
        """Admissible remaining time (from t_dep) of every stop this run can still make."""
        best = INF
        if run.stop_off is not None:
            best = run.stop_off + self.h.stop[run.arc]
        if run.pass_off is not None:
            best = min(best, run.pass_off + self.h.passing[run.arc])
        return best

    def _advance(self, run: Run) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        arc = self.arcs[run.arc]
        node = arc.head
        if run.stop_off is not None and self.h.stop[run.arc] < INF:
            yield from self._stops(run, node)
        if run.pass_off is None or run.k >= self.map.node_count:
            return
        t = self._settle(run, run.t_dep, [
            (0, node, run.pass_off, 0.0),
            (1, run.arc, run.enter, run.pass_off),
        ])
        if t == _FAIL:
            return
        for nxt in self.map.straight_next[run.arc]:
            child = self._run(run.origin, run, nxt, run.pass_off, False, t, run.latest, run.count)
            if child is not None:
                bound = self._bound(child)
                if bound < INF:
                    yield child, t, child.count, bound, None

    def _stops(
        self, run: Run, node: int
    ) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        assert run.stop_off is not None
        safe = self.safe(node)
        h = self.h.stop[run.arc]
        t_low = run.t_dep
        i = safe.first_from(t_low + run.stop_off)
        while 0 <= i < len(safe.los):
            t = self._settle(run, max(t_low, safe.los[i] - run.stop_off), [
                (0, node, run.stop_off, 0.0),
                (1, run.arc, run.enter, run.stop_off),
            ])
            if t == _FAIL:
                return
            arrival = t + run.stop_off
            # The earliest arrival in interval j; a later interval may still be worth a state.
            j = safe.find(arrival)
            yield (node, run.arc, j), arrival, run.count, h, (t, arrival)
            t_low = t
            i = j + 1

    # -- the earliest departure that clears a run's constraints ---------------------------
    def _settle(self, run: Run, t: float, extras: list[tuple[int, int, float, float]]) -> float:
        """Earliest departure ≥ t clearing `extras` and every node and lane before `run`'s
        arc, or _FAIL. Constraints: (0, node, offset, _) pass through node at t+offset;
        (1, arc, enter, leave) run the arc over [t+enter, t+leave]."""
        checked_prefix = run.t_dep
        while True:
            if t > run.latest + TIME_EPS:
                return _FAIL
            pushed = t
            for c in extras:
                pushed = self._check(c, t)
                if pushed != t:
                    break
            if pushed == t and t != checked_prefix:
                anc = run.parent
                while anc is not None and pushed == t:
                    assert anc.pass_off is not None
                    pushed = self._check((0, self.arcs[anc.arc].head, anc.pass_off, 0.0), t)
                    if pushed == t:
                        pushed = self._check((1, anc.arc, anc.enter, anc.pass_off), t)
                    anc = anc.parent
                if pushed == t:
                    checked_prefix = t
            if pushed == _FAIL:
                return _FAIL
            if pushed == t:
                return t
            t = pushed

    def _check(self, c: tuple[int, int, float, float], t: float) -> float:
        """t if the constraint holds at departure t, else the next departure worth trying."""
        kind, where, off, extra = c
        if kind == 1:
            return self._check_lane(where, t + off, t + extra, t)
        at = t + off
        safe = self.safe(where)
        if safe.find(at) >= 0:
            return t
        j = safe.first_from(at)
        return _FAIL if j < 0 else safe.los[j] - off

    def _check_lane(self, arc_index: int, enter: float, leave: float, t: float) -> float:
        arc = self.arcs[arc_index]
        if not self.table.has_lane_windows(arc.lane):
            return t
        shift = 0.0
        for w in self.table.lane_blockers(arc.lane, enter, leave, exclude=self.agv):
            if w.direction != arc.direction:
                if overlaps(w.start, w.end, enter, leave):
                    shift = max(shift, w.end - enter)
            elif enter > w.start + TIME_EPS and leave < w.end - TIME_EPS:
                shift = max(shift, w.end - leave)  # we would overtake it: leave after it
            elif enter < w.start - TIME_EPS and leave > w.end + TIME_EPS:
                shift = max(shift, w.start - enter)  # it would overtake us: enter after it
        return t if shift <= 0.0 else t + shift

    # -- the route -----------------------------------------------------------------------
    def steps(
        self, path: list[tuple[StateKey | Run, float, tuple[float, float] | None]]
    ) -> list[Step]:
        """Turn the search path into route steps."""
        steps = [Step(self.start, self.start_time, None, True, None, None)]
        last_run: Run | None = None
        for key, _, payload in path[1:]:
            if isinstance(key, Run):
                last_run = key
                continue
            assert last_run is not None and payload is not None
            departure, arrival = payload
            chain: list[Run] = []
            at: Run | None = last_run
            while at is not None:
                chain.append(at)
                at = at.parent
            chain.reverse()
            first = self.arcs[chain[0].arc]
            prev = steps[-1]
            steps[-1] = Step(prev.node, prev.atime, departure, True, prev.heading_in,
                             first.heading, prev.arc_in)
            for run, nxt in itertools.pairwise(chain):
                a = self.arcs[run.arc]
                assert run.pass_off is not None
                t = departure + run.pass_off
                steps.append(Step(a.head, t, t, False, a.heading,
                                  self.arcs[nxt.arc].heading, a.index))
            a = self.arcs[chain[-1].arc]
            steps.append(Step(a.head, arrival, None, True, a.heading, None, a.index))
        return steps
