"""Closures (contract, "Fleet operations"): nodes and lanes nobody may use for a span.

A closure is made of parts, each of which takes its place in its node's (lane's) passing
order on its own, like a hold (planning model §7):

- A **node part** is a node window of kind `closure` (its holder the closure's id). It is
  ordered after the windows there that are released and not yet passed (a vehicle may be
  on its way: the closure waits for it, `pending`, moving its start along) and after the
  windows that end before it starts; every other window there — unreleased steps that
  meet it — comes after it and is re-timed after its end (blocked by an open-ended one).
- A **lane part** is a lane window that runs neither way (`CLOSED_DIRECTION`), so every
  traversal that overlaps it in time is forbidden to a search (the head-on rule). Lanes
  have no windows on confirmed maps, so a lane part keeps its order itself: the set of
  traversals ordered *before* it (`LanePart.before`), fixed when the part is placed — the
  ones released and not yet passed, and those that end before it starts — and, for a
  route committed later, when that route is (a search plans around the part: before it
  or after it). Every other traversal of the lane comes after it: it is not released
  while the part is unpassed, and it leaves the lane's tail no earlier than the part's
  end.

A part is passed once its end lies behind the map's clock (an open-ended one never is).
The closure is `active` once none of its parts waits for anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from app.core.conflicts import TIME_EPS
from app.core.graph import WarehouseMap
from app.core.route import Route

__all__ = ["CLOSED_DIRECTION", "Closure", "LanePart", "Traversal", "traversals"]

#: The direction of a closure's lane window: neither +1 nor −1, so it is never "the same
#: direction" as a traversal, and the head-on rule forbids every overlap with it.
CLOSED_DIRECTION = 0

#: A traversal of a lane by a route: (AGV, the route's order id, the step the arc enters).
Traversal = tuple[str, str, int]


@dataclass(slots=True)
class LanePart:
    lane: int
    #: The lane's end nodes as the client named them (node indices).
    ends: tuple[int, int]
    window_id: str
    #: Traversals ordered before the part (they pass first; the part waits for them).
    before: set[Traversal] = field(default_factory=set)


@dataclass(slots=True)
class Closure:
    id: str
    #: Node index -> the id of its part's window, in the order the client gave them.
    nodes: dict[int, str]
    lanes: list[LanePart]
    start: float
    end: float  # inf: open-ended
    reason: str
    #: AGVs whose committed windows met it when it was placed.
    affected: list[str] = field(default_factory=list)
    #: AGVs whose routes were re-planned around it (`replan`).
    replanned: list[str] = field(default_factory=list)
    #: In a copy for readers (`view`): what its parts wait for (dispatch.Wait; empty:
    #: active). The live closure's is not kept (the dispatcher works it out).
    waiting_for: list[Any] = field(default_factory=list)

    def copy(self) -> Closure:
        return replace(self, nodes=dict(self.nodes),
                       lanes=[replace(p, before=set(p.before)) for p in self.lanes],
                       affected=list(self.affected), replanned=list(self.replanned),
                       waiting_for=[])

    def view(self, waiting_for: list[Any]) -> Closure:
        """A copy for readers, with what it waits for."""
        out = self.copy()
        out.waiting_for = list(waiting_for)
        return out

    @property
    def state(self) -> str:
        """Of a view: `pending` while a part waits, else `active`."""
        return "pending" if self.waiting_for else "active"

    def passed(self, clock: float) -> bool:
        return self.end <= clock + TIME_EPS


def traversals(wmap: WarehouseMap, route: Route, lane: int) -> list[int]:
    """The steps k ≥ 1 of the route whose arc in runs on `lane`."""
    out: list[int] = []
    for k in range(1, len(route.steps)):
        arc = route.steps[k].arc_in
        if arc is None:
            found = wmap.arc_between(route.steps[k - 1].node, route.steps[k].node)
            arc = None if found is None else found.index
        if arc is not None and wmap.arcs[arc].lane == lane:
            out.append(k)
    return out


def traversal_span(route: Route, k: int) -> tuple[float, float]:
    """When the route runs the arc into step k: from leaving step k − 1 to arriving."""
    leave = route.steps[k - 1].dtime
    return (math.inf if leave is None else leave), route.steps[k].atime


def order_part(part: LanePart, route: Route, ks: list[int], start: float,
               from_step: int) -> None:
    """Place the route's traversals of the part's lane from step `from_step` on in its
    order: before it if released (the vehicle may be on the lane already) or over before
    the part starts; after it otherwise. Earlier entries of those steps are forgotten
    (a re-planned tail is ordered anew)."""
    part.before = {t for t in part.before
                   if not (t[0] == route.agv_id and t[2] >= from_step)}
    for k in ks:
        if k < from_step or k <= route.reported:
            continue
        _, arrive = traversal_span(route, k)
        if k <= route.released_until or arrive <= start + TIME_EPS:
            part.before.add((route.agv_id, route.order_id, k))
