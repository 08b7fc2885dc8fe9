"""What a planner returns: the steps of a route (the paper's {atime, dtime, tNode, no})
and how the search went."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.core.kinematics import VehicleProfile

__all__ = ["PlanStats", "Route", "Step"]


@dataclass(frozen=True, slots=True)
class Step:
    """One node visited. `dtime` is None at the goal (parked, no end); `tnode` is True where
    the vehicle stands still (start, goal, turns, waits). Headings are degrees."""

    node: int
    atime: float
    dtime: float | None
    tnode: bool
    heading_in: float | None
    heading_out: float | None
    arc_in: int | None = None  # index of the arc it arrived on


@dataclass(slots=True)
class PlanStats:
    algorithm: str
    heuristic: str
    heuristic_used: str
    expanded: int = 0
    generated: int = 0
    reopened: int = 0
    planning_ms: float = 0.0
    heuristic_warm: bool = True


@dataclass(slots=True)
class Route:
    agv_id: str
    steps: list[Step]
    start_time: float
    stats: PlanStats
    #: Window ids this route holds in the table, once committed.
    window_ids: list[str] = field(default_factory=list)
    #: The heading it starts with (degrees), None for "any heading".
    start_heading: float | None = None
    #: Where its start window begins: the AGV stood there before it leaves (§4: where its
    #: previous window there began: idle `since`, -inf for all along, its last goal's
    #: window), or `start_time` for an AGV that held nothing there.
    held_from: float | None = None
    # -- execution (§7): kept by the fleet's dispatcher ---------------------------------
    #: Index of the last step its AGV reported (0: it stands at its start).
    reported: int = 0
    #: Index of the last step it may enter.
    released_until: int = 0
    #: What the first unreleased step waits for (dispatch.Wait items).
    waiting_for: list[Any] = field(default_factory=list)
    #: The first step with no finite time (behind a breakdown or an open-ended hold), and
    #: the step it waits at (its windows from there on hold with no end), and for whom.
    blocked: int | None = None
    blocked_from: int | None = None
    blocked_by: tuple[Any, ...] = ()
    #: (step, until): its AGV may not leave that step before `until` (inf: broken down).
    delay: tuple[int, float] | None = None
    #: Cancelled on a confirmed map: cut at its stop point, driven there, then idle.
    cancelled: bool = False
    #: VDA 5050: cancelled with `?stop=now` — the vehicle gets cancelOrder, no more
    #: updates; what was released stays held until it reports or an operator says where
    #: it stands.
    stop_now: bool = False
    #: VDA 5050: released_until of each order update sent (index = orderUpdateId).
    order_updates: list[int] = field(default_factory=list)
    #: ... and the nodes each update's route had (`order_shape`): a cut or a re-plan that
    #: changes the horizon is an update too, even when the base did not grow.
    order_shapes: list[int] = field(default_factory=list)
    #: VDA 5050 orderId, set when the route is committed (one per route).
    order_id: str = ""
    #: The vehicle profile it is timed for, when its AGV has its own (mixed fleets);
    #: None: the map's.
    vehicle: VehicleProfile | None = None
    #: Why it was planned: "request", "replan", or "make_way" (an idle AGV moved out of
    #: the way of `for_agv`'s request; make_way.py).
    reason: str = "request"
    for_agv: str | None = None
    #: When its step 1 was released (the map's clock, or its start time if later): a
    #: make-way route's timeout counts from there.
    released_at: float | None = None

    def snapshot(self) -> Route:
        """A copy that later changes (re-timing, release) leave as it is, for readers
        outside the fleet's lock."""
        return replace(self, steps=list(self.steps), window_ids=list(self.window_ids),
                       waiting_for=list(self.waiting_for),
                       order_updates=list(self.order_updates),
                       order_shapes=list(self.order_shapes))

    @property
    def order_shape(self) -> int:
        """The route's nodes, as one number (a VDA 5050 update's horizon changed when it
        differs)."""
        return hash(tuple(st.node for st in self.steps))

    @property
    def start_window_begin(self) -> float:
        return self.start_time if self.held_from is None else self.held_from

    @property
    def arrival_time(self) -> float:
        return self.steps[-1].atime

    @property
    def start(self) -> int:
        return self.steps[0].node

    @property
    def goal(self) -> int:
        return self.steps[-1].node

    @property
    def stops(self) -> int:
        return sum(1 for s in self.steps if s.tnode)
