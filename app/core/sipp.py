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

from app.core.conflicts import TIME_EPS, SafeIntervals, lane_forbidden
from app.core.environment import PlanRequest, RequestEnvironment
from app.core.heuristics import HeuristicTable
from app.core.intervals import Span, intersect, shifted, subtract_covered, subtract_open, union
from app.core.kinematics import turn_angle
from app.core.route import Step
from app.core.search import Successor

__all__ = ["Run", "SippEnvironment", "StateKey"]

INF = math.inf
StateKey = tuple[int, int, int]  # (node, arc arrived on or -1 at the start, interval index)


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
    #: Departures that clear every node and lane before this arc (and the origin's wait).
    allowed: list[Span]
    count: int  # stops and turns once this run has stopped

    @property
    def t_dep(self) -> float:
        return self.allowed[0][0]


class SippEnvironment(RequestEnvironment):
    """The search environment of one request (all state local to it). The vehicle may
    stand at its start until `start_latest`."""

    def __init__(self, request: PlanRequest, heuristic: HeuristicTable,
                 start_latest: float) -> None:
        super().__init__(request, heuristic)
        self.start_latest = start_latest
        self._safe: dict[int, SafeIntervals] = {}
        self._line: set[int] | None = None  # built on first use (no count table)
        # (arc length, from a stop?) -> times to stop at its head and to pass it at speed.
        self._arc_times: dict[tuple[float, bool], tuple[float | None, float | None]] = {}
        # Absolute times at which some run already enters an arc, per (arc, from a stop?)
        # and count: a later run whose times are all covered there, with no fewer stops
        # and turns, has nothing new ahead of it (what lies ahead depends only on when it
        # enters, how, and its count), so it keeps only its uncovered times.
        self._entered: dict[tuple[int, bool], dict[int, list[Span]]] = {}
        # The goal must be reached in its last safe interval: no arrival before it starts,
        # a bound that lifts every f below it (and none if the goal is never free for good).
        goal_safe = self.safe(self.goal)
        self.goal_free = goal_safe.los[-1] if goal_safe.his and goal_safe.his[-1] == INF else INF

    # -- SearchEnvironment ----------------------------------------------------------------
    def start_states(self) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        h = self.h.at_start(self.map, self.profile, self.start, self.start_heading)
        if h < INF and self.goal_free < INF:
            g = self.start_time
            yield (self.start, -1, 0), g, 0, max(h, self.goal_free - g), None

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

    def is_cursor(self, key: StateKey | Run) -> bool:
        return isinstance(key, Run)

    def count_to_go(self, key: StateKey | Run) -> float:
        """Stops and turns still to come at least. With the exact table, its counts (the
        empty map's fewest). Otherwise: a run's own stop is in its count, and it needs one
        more unless it heads straight for the goal; a stopped vehicle away from the goal
        must run and stop again, and turn first unless straight on leads there."""
        counts = self.h.counts
        if isinstance(key, Run):
            if counts is not None:  # from a stop turned onto the arc, or at speed on it
                return (counts.turned_onto if key.parent is None else counts.running)[key.arc]
            return 0 if key.arc in self._goal_line() else 1
        node, arc_in, _ = key
        if node == self.goal:
            return 0
        if counts is not None and arc_in >= 0:
            return counts.arrived[arc_in]
        if counts is not None:  # the start: turned (or not) onto some arc, then that run's stop
            h = self.start_heading
            return min((1 + (h is not None and turn_angle(h, self.arcs[b].heading) > 0)
                        + counts.turned_onto[b] for b in self.map.out_arcs[node]), default=0)
        ahead = self.map.straight_next[arc_in] if arc_in >= 0 else self.map.out_arcs[node]
        line = self._goal_line()
        return 1 if any(b in line for b in ahead) else 2

    def _goal_line(self) -> set[int]:
        """The arcs from which straight on, with no turn, leads to the goal."""
        if self._line is not None:
            return self._line
        line = self._line = set(self.map.in_arcs[self.goal])
        stack = list(line)
        while stack:
            a = stack.pop()
            for p in self.map.in_arcs[self.arcs[a].tail]:
                if p not in line and a in self.map.straight_next[p]:
                    line.add(p)
                    stack.append(p)
        return line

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
            n = count + 1 + (angle > 0)
            allowed = self._uncovered(b, True, 0.0, [(ready, max(ready, latest))], n)
            run = self._run(key, None, b, 0.0, True, allowed, n) if allowed else None
            if run is not None:
                yield run, ready, run.count, self._bound(run, ready), None  # enter = 0

    def _run(
        self, origin: StateKey, parent: Run | None, arc: int, enter: float, stopped: bool,
        allowed: list[Span], count: int,
    ) -> Run | None:
        a = self.arcs[arc]
        times = self._arc_times.get((a.length, stopped))
        if times is None:
            times = self._arc_times[(a.length, stopped)] = (
                self.profile.arc_time(a.length, stopped, True),
                self.profile.arc_time(a.length, stopped, False),
            )
        stop, go = times
        if not self.map.straight_next[arc]:
            go = None
        if stop is None and go is None:
            return None
        k = 1 if parent is None else parent.k + 1
        return Run(
            origin, parent, arc, k,
            enter,
            None if stop is None else enter + stop,
            None if go is None else enter + go,
            allowed, count,
        )

    def _bound(self, run: Run, g: float) -> float:
        """Admissible remaining time (from g = t_dep) of every stop this run can still make."""
        best = INF
        if run.stop_off is not None:
            best = run.stop_off + self.h.stop[run.arc]
        if run.pass_off is not None:
            go = run.pass_off + self.h.passing[run.arc]
            best = go if go < best else best
        floor = self.goal_free - g
        return best if best > floor else floor

    def _advance(self, run: Run) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        arc = self.arcs[run.arc]
        node = arc.head
        if run.stop_off is not None and self.h.stop[run.arc] < INF:
            yield from self._stops(run, node)
        if run.pass_off is None or run.k >= self.map.node_count:
            return
        allowed = self._clear(run, node, run.pass_off, run.enter, run.pass_off)
        if not allowed:
            return
        for nxt in self.map.straight_next[run.arc]:
            fresh = self._uncovered(nxt, False, run.pass_off, allowed, run.count)
            if not fresh:
                continue
            child = self._run(run.origin, run, nxt, run.pass_off, False, fresh, run.count)
            if child is not None:
                # g is the time it passes `node`: deeper runs go first among equal f.
                t = fresh[0][0]
                g = t + run.pass_off
                bound = self._bound(child, t)
                if bound < INF:
                    yield child, g, child.count, bound - run.pass_off, None

    def _stops(
        self, run: Run, node: int
    ) -> Iterator[Successor[StateKey | Run, tuple[float, float]]]:
        """A state per safe interval of the stop node, at its earliest arrival."""
        assert run.stop_off is not None
        h = self.h.stop[run.arc]
        safe = self.safe(node)
        last = -1
        for lo, _ in self._clear(run, node, run.stop_off, run.enter, run.stop_off):
            arrival = lo + run.stop_off
            j = safe.find(arrival)
            if j > last:
                last = j
                floor = self.goal_free - arrival
                yield (node, run.arc, j), arrival, run.count, h if h > floor else floor, \
                    (lo, arrival)

    def _uncovered(
        self, arc: int, stopped: bool, enter: float, allowed: list[Span], count: int
    ) -> list[Span]:
        """The departures in `allowed` whose time of entering `arc` (at offset `enter`) no
        run with at most `count` stops and turns has entered it at yet; recorded."""
        times = allowed if enter == 0.0 else [(lo + enter, hi + enter) for lo, hi in allowed]
        levels = self._entered.get((arc, stopped))
        if levels is None:
            self._entered[(arc, stopped)] = {count: times}
            return allowed
        cut = False
        for c, covered in levels.items():
            if c <= count:
                left = subtract_covered(times, covered, TIME_EPS)
                if not left:
                    return left
                cut = cut or left is not times
                times = left
        levels[count] = union(levels.get(count, []), times)
        return [(lo - enter, hi - enter) for lo, hi in times] if cut else allowed

    def _clear(
        self, run: Run, node: int, at: float, enter: float, leave: float
    ) -> list[Span]:
        """The run's departures that also clear `node` at offset `at` and its arc over
        [enter, leave] (offsets from the departure)."""
        allowed = run.allowed
        lo, hi = allowed[0][0], allowed[-1][1]
        safe = self.safe(node)
        if not safe.los:
            return []
        if not (safe.los[0] == -INF and safe.his[0] == INF):
            allowed = intersect(allowed, shifted(safe.los, safe.his, at, lo, hi))
            if not allowed:
                return allowed
        arc = self.arcs[run.arc]
        if self.table.has_lane_windows(arc.lane):
            forbidden = []
            for w in self.table.lane_windows_from(arc.lane, lo + enter, self.agv,
                                                  starting_by=hi + leave):
                span = lane_forbidden(w.start, w.end,
                                      w.direction == arc.direction * self.lane_class,
                                      enter, leave)
                if span is not None:
                    forbidden.append(span)
            allowed = subtract_open(allowed, forbidden)
        return allowed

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
