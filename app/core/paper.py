"""The paper's own rules, kept for comparison (planning model §5, "as we read the paper").

A* over nodes; an entry keeps its node, g (earliest entry time), parent and the heading it
came in with. From n to m: t = g(n) + L/v, + v/(2a) if n is the start, + v/(2d) + rotation
+ v/(2a) if the vehicle turns at n, + v/(2d) if m is the goal. Node conflict: while another
window at m overlaps [t − c, t + c], t becomes that window's end + c (the vehicle waits
somewhere before m: where is not checked). Opposite conflict: a lane window in the other
direction over the traversal makes m unreachable from n. The route is then timed with the
real kinematics and validated before it may be committed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from app.core.conflicts import lane_conflict
from app.core.environment import PlanRequest, RequestEnvironment
from app.core.heuristics import HeuristicTable
from app.core.kinematics import turn_angle
from app.core.route import Step
from app.core.search import Successor

__all__ = ["PaperEnvironment", "PaperKey"]

PaperKey = int  # the node
_Move = tuple[int, float, bool]  # (arc taken, heading into m, waited before m)


class PaperEnvironment(RequestEnvironment):
    def __init__(self, request: PlanRequest, heuristic: HeuristicTable) -> None:
        super().__init__(request, heuristic)
        self.f_floor = -math.inf  # the paper knows no bound on the goal's time
        # Node heuristics: any arc into a node carries the node's value for these tables.
        self.node_h = self.h.node_values(self.map)
        # The heading each node was best entered with (the A* keeps node and g; the paper's
        # entry also keeps the heading, which we track beside it).
        self.heading_at: dict[int, float | None] = {self.start: self.start_heading}
        self._best: dict[int, float] = {self.start: self.start_time}

    def start_states(self) -> Iterator[Successor[PaperKey, _Move]]:
        yield (
            self.start,
            self.start_time,
            0,
            0.0 if self.start == self.goal else self.node_h[self.start],
            None,
        )

    def count_to_go(self, key: PaperKey) -> float:
        return 0.0

    def is_cursor(self, key: PaperKey) -> bool:
        return False

    def is_goal(self, key: PaperKey) -> bool:
        return key == self.goal

    def successors(self, key: PaperKey, g: float, count: int
                   ) -> Iterator[Successor[PaperKey, _Move]]:
        p = self.profile
        c = self.table.clearance
        heading = self.heading_at.get(key)
        for b in self.map.out_arcs[key]:
            arc = self.map.arcs[b]
            m = arc.head
            t = g + arc.length / p.speed
            angle = 0.0 if heading is None else turn_angle(heading, arc.heading)
            if key == self.start:
                t += p.accel_time_extra + p.rotation(angle)
            elif angle > 0:
                t += p.decel_time_extra + p.rotation(angle) + p.accel_time_extra
            if m == self.goal:
                t += p.decel_time_extra
            waited = False
            while True:
                blockers = self.table.node_blockers(m, t - c, t + c, exclude=self.agv)
                if not blockers:
                    break
                t = max(w.end for w in blockers) + c
                waited = True
                if t == math.inf:
                    break
            if t == math.inf:
                continue
            # The paper checks opposite conflicts only (overtaking is left to validation).
            if any(
                lane_conflict(g, t, arc.direction, w.start, w.end, w.direction) == "head-on"
                for w in self.table.lane_blockers(arc.lane, g, t, exclude=self.agv)
            ):
                continue
            if t < self._best.get(m, math.inf):
                self._best[m] = t
                self.heading_at[m] = arc.heading
            yield m, t, count + (angle > 0), self.node_h[m], (b, arc.heading, waited)

    def steps(self, path: list[tuple[PaperKey, float, _Move | None]]) -> list[Step]:
        """Time the path with the real kinematics: stops at the start, the goal, every turn
        and before every node the paper waited for, departing a wait as late as it says."""
        p = self.profile
        arcs = [self.map.arcs[move[0]] for _, _, move in path[1:] if move is not None]
        entry = [g for _, g, _ in path]
        n = len(arcs)
        stopped = [True] * (n + 1)
        for i in range(1, n):
            move = path[i + 1][2]
            waited = move is not None and move[2]
            stopped[i] = turn_angle(arcs[i - 1].heading, arcs[i].heading) > 0 or waited
        steps: list[Step] = []
        t = self.start_time
        heading_in: float | None = None
        arc_in: int | None = None
        prev_heading = self.start_heading
        for i in range(n + 1):
            node = self.start if i == 0 else arcs[i - 1].head
            if i == n:
                steps.append(Step(node, t, None, True, heading_in, None, arc_in))
                break
            arc = arcs[i]
            depart = t
            if stopped[i]:
                if prev_heading is not None:
                    depart += p.rotation(turn_angle(prev_heading, arc.heading))
                run = p.arc_time(arc.length, True, stopped[i + 1])
                run = run if run is not None else p.arc_time(arc.length, True, True)
                assert run is not None
                depart = max(depart, entry[i + 1] - run)
            else:
                run = p.arc_time(arc.length, False, stopped[i + 1])
                if run is None:
                    run = arc.length / p.speed
            steps.append(Step(node, t, depart, stopped[i], heading_in, arc.heading, arc_in))
            t = depart + run
            heading_in = prev_heading = arc.heading
            arc_in = arc.index
        return steps
