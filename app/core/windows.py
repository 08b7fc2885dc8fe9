"""The windows a route, an idle AGV, a hold or a closure holds (planning model §4): plain
data, shared by the reservation table (reservations.py), the execution model that times
them (execution.py) and the compiled engine's flat copy of them (native_arrays.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from app.core.graph import Arc
from app.core.route import Step

__all__ = ["LaneWindow", "NodeWindow", "WindowColumns"]

INF = math.inf


@dataclass(slots=True)
class NodeWindow:
    id: str
    kind: str  # "route" | "idle" | "hold" | "closure"
    holder: str
    node: int
    start: float  # -inf: since always
    end: float  # inf: no end
    atime: float | None = None
    dtime: float | None = None
    tnode: bool | None = None
    step: int | None = None  # index of the route step that holds it
    #: Confirmed maps: a released, unpassed step; nothing new may be placed before it.
    released: bool = False
    #: Its route has no finite timetable here (behind a breakdown): it holds with no end.
    blocked: bool = False
    #: Its place in the node's passing order, fixed when it is added (§7: re-timing moves
    #: windows, never reorders them). Set by the table.
    order: float | None = None

    @property
    def lo(self) -> float:
        """Where it holds the node from for anyone placing something new."""
        return -INF if self.released else self.start

    @property
    def hi(self) -> float:
        return INF if self.blocked else self.end


@dataclass(slots=True)
class LaneWindow:
    id: str
    holder: str
    lane: int
    direction: int
    arc: int
    start: float  # departure from the arc's tail
    end: float  # arrival at its head
    step: int  # index of the route step the lane leaves from
    #: Its place in the lane's order of traversals, fixed when it is added.
    order: float | None = None


@dataclass(frozen=True, slots=True)
class WindowColumns:
    """A route's windows as columns: its steps with their [start, end] spans (node
    windows) and, on timetable maps, the arc into each step after the first and the
    departure onto it (its lane window runs from there to the step's arrival)."""

    agv_id: str
    steps: list[Step]
    spans: list[tuple[float, float]]
    arcs: list[Arc]
    departures: list[float]
    lane_class: int

    def objects(self) -> tuple[list[NodeWindow], list[LaneWindow]]:
        steps, agv = self.steps, self.agv_id
        nodes = [NodeWindow("", "route", agv, step.node, start, end, step.atime,
                            step.dtime, step.tnode, i)
                 for i, (step, (start, end)) in enumerate(zip(steps, self.spans,
                                                              strict=True))]
        lanes = [LaneWindow("", agv, arc.lane, arc.direction * self.lane_class, arc.index,
                            self.departures[i], steps[i + 1].atime, i)
                 for i, arc in enumerate(self.arcs)]
        return nodes, lanes
