"""All or nothing for every change of a fleet: what a failed change touched is put back.

A change (a commit, a report, a delay, a closure, …) may fail half-way: the journal cannot
write, or re-timing finds the passing orders inconsistent (`Dispatcher.propagate`). The
answer is then an error, and the fleet must be exactly as it was — the windows, their
places in the orders, the routes, the clock — or a later change would start from a state
no journal describes.

Copying the whole state before every change would make each progress report cost as much
as a snapshot (every window copied). So a checkpoint copies only what is small or
changes wholesale (the routes' fields, the idle AGVs, the closures, counters and the
clock), and the reservation table logs its own changes while one is open
(`ReservationTable.track`), taken back in reverse by `restore`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from operator import attrgetter
from typing import Any, Protocol

from app.core.closures import Closure
from app.core.dispatch import Dispatcher
from app.core.kinematics import VehicleProfile
from app.core.reservations import ReservationTable
from app.core.route import Route

__all__ = ["Checkpoint", "Checkpointed"]

_ROUTE_FIELDS = tuple(f.name for f in fields(Route))
_route_values = attrgetter(*_ROUTE_FIELDS)


class Checkpointed(Protocol):
    """What a checkpoint keeps of a fleet (the fleet's own attributes)."""

    table: ReservationTable
    dispatch: Dispatcher
    routes: dict[str, Route]
    idle: dict[str, Any]
    closures: dict[str, Closure]
    vehicles: dict[str, VehicleProfile]
    movable: set[str]
    links: dict[str, Any]
    reported_heading: dict[str, float]
    map_time: float
    next_closure: int
    retimings: int
    order_rejections: int


@dataclass(slots=True)
class Checkpoint:
    """The fleet before a change; the table logs what the change does to it."""

    #: Each route object with its field values (put back in place: whoever holds the
    #: object sees it as it was).
    routes: dict[str, tuple[Route, tuple[object, ...]]]
    idle: dict[str, Any]
    closures: dict[str, Closure]
    vehicles: dict[str, VehicleProfile]
    movable: set[str]
    #: VDA 5050 bindings (vda_link.VdaLink, replaced, never changed), reported headings.
    links: dict[str, Any]
    reported_heading: dict[str, float]
    order_rejections: int
    hold_pending: dict[str, bool]
    closure_pending: dict[str, bool]
    map_time: float
    next_closure: int
    retimings: int
    next_window_id: int

    @classmethod
    def take(cls, fleet: Checkpointed) -> Checkpoint:
        """Checkpoint the fleet and start the table's log (end it with `restore` or
        `done`)."""
        return cls(
            # The fields alone, not copies: a route's lists are replaced, never changed in
            # place (so a change costs a tuple per route, not a copy of its steps).
            {a: (r, _route_values(r)) for a, r in fleet.routes.items()},
            dict(fleet.idle),  # (an IdleAgv is replaced, never changed)
            {i: c.copy() for i, c in fleet.closures.items()} if fleet.closures else {},
            dict(fleet.vehicles), set(fleet.movable), dict(fleet.links),
            dict(fleet.reported_heading), fleet.order_rejections,
            dict(fleet.dispatch.hold_pending), dict(fleet.dispatch.closure_pending),
            fleet.map_time, fleet.next_closure, fleet.retimings, fleet.table.track())

    def done(self, fleet: Checkpointed) -> None:
        """The change succeeded: stop logging."""
        fleet.table.untrack()

    def restore(self, fleet: Checkpointed) -> None:
        """Put the fleet back as it was when the checkpoint was taken."""
        fleet.table.undo(self.next_window_id)
        for route, values in self.routes.values():
            for name, value in zip(_ROUTE_FIELDS, values, strict=True):
                setattr(route, name, value)
        # The same dicts, refilled: the dispatcher holds them.
        _refill(fleet.routes, {a: route for a, (route, _) in self.routes.items()})
        _refill(fleet.idle, self.idle)
        _refill(fleet.closures, {i: c.copy() for i, c in self.closures.items()})
        _refill(fleet.vehicles, self.vehicles)
        fleet.movable.clear()
        fleet.movable.update(self.movable)
        _refill(fleet.links, self.links)
        _refill(fleet.reported_heading, self.reported_heading)
        fleet.order_rejections = self.order_rejections
        _refill(fleet.dispatch.hold_pending, self.hold_pending)
        _refill(fleet.dispatch.closure_pending, self.closure_pending)
        fleet.dispatch.forget_releases()
        fleet.map_time = self.map_time
        fleet.next_closure = self.next_closure
        fleet.retimings = self.retimings


def _refill(live: dict[str, Any], kept: dict[str, Any]) -> None:
    live.clear()
    live.update(kept)
