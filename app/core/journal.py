"""What the fleet tells a durable store, and how a fleet is rebuilt from it.

Every change that succeeds is recorded as one operation (`Journal.record`) while the
map's lock is still held, so a map's operations are recorded in the order they happened.
An operation carries what it needs to happen again *the same way*: its arguments with every
default resolved (times, headings), and for a route the route itself rather than the
request (a search is not re-run on restore: its budget is in seconds, and the route must
be the one that was answered). Replaying a map's operations in order on its last snapshot
rebuilds its state exactly: windows and their ids, passing order, routes, idle AGVs,
holds, the clock and the event log with its ids.

A snapshot (`capture`) is the state of one map as plain data (dataclasses, lists, dicts);
the store keeps it as a versioned JSON document (snapshot.py: `encode`, and `decode`, which
upgrades any older format); `restore` builds a fleet from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

from app.core.events import Event
from app.core.execution import ExecutionModel
from app.core.graph import Arc, WarehouseMap
from app.core.kinematics import VehicleProfile
from app.core.make_way import MakeWayPolicy
from app.core.reservations import LaneWindow, NodeWindow
from app.core.route import PlanStats, Route, Step

__all__ = [
    "NO_JOURNAL",
    "SNAPSHOT_FORMAT",
    "FleetState",
    "Journal",
    "MapSpec",
    "ReplayFailed",
    "Store",
    "make_way_from_spec",
    "map_from_spec",
    "map_spec",
    "route_from_record",
    "route_record",
]

#: The format of the snapshot document snapshot.py writes: bumped whenever the document
#: changes shape (not when a core class does: snapshot.py maps the one to the other), with
#: an upgrade from the format before. 1 to 3 were pickles of `FleetState`; 4 is JSON.
SNAPSHOT_FORMAT = 4


class Journal(Protocol):
    """Where a fleet's changes go. `record` returns once the change is durable (or raises:
    the change is then not answered as done)."""

    def record(self, map_id: str, op: str, args: dict[str, Any]) -> None: ...


class Store(Journal, Protocol):
    """A journal that also keeps snapshots: it asks a map for one (`attach`: the fleet's
    `capture`) when the map's operations pile up, and drops a removed map (`forget`)."""

    def attach(self, map_id: str, capture: Callable[[], FleetState]) -> None: ...

    def forget(self, map_id: str) -> None: ...

    def close(self) -> None: ...


class _NoJournal:
    def record(self, map_id: str, op: str, args: dict[str, Any]) -> None:
        return None

    def attach(self, map_id: str, capture: Callable[[], FleetState]) -> None:
        return None

    def forget(self, map_id: str) -> None:
        return None

    def close(self) -> None:
        return None


#: Memory only: nothing is recorded.
NO_JOURNAL: Store = _NoJournal()


class ReplayFailed(Exception):
    """A recorded operation could not be replayed: the record does not fit this code."""


# -- maps ---------------------------------------------------------------------------------------
#: A map, its vehicle and execution mode as JSON-ready data.
MapSpec = dict[str, Any]


def map_spec(map_id: str, wmap: WarehouseMap, profile: VehicleProfile,
             execution: ExecutionModel, stations: tuple[int, ...],
             make_way: MakeWayPolicy | None = None) -> MapSpec:
    policy = make_way or MakeWayPolicy()
    return {
        "id": map_id,
        "node_ids": list(wmap.node_ids),
        "xs": list(wmap.xs),
        "ys": list(wmap.ys),
        "arcs": [[a.index, a.tail, a.head, a.length, a.heading, a.lane, a.direction]
                 for a in wmap.arcs],
        "kind": wmap.kind, "rows": wmap.rows, "cols": wmap.cols, "spacing": wmap.spacing,
        "blocked_nodes": sorted(wmap.blocked_nodes),
        "vehicle": asdict(profile),
        "execution": {"mode": execution.mode, "length": execution.length,
                      "release_horizon": execution.release_horizon},
        "stations": list(stations),
        "idle_agvs": {"mode": policy.idle_agvs, "no_parking": sorted(policy.no_parking),
                      "depth": policy.depth, "timeout": policy.timeout},
    }


def map_from_spec(spec: MapSpec) -> tuple[WarehouseMap, VehicleProfile, ExecutionModel,
                                          tuple[int, ...]]:
    wmap = WarehouseMap(
        list(spec["node_ids"]), list(spec["xs"]), list(spec["ys"]),
        [Arc(int(i), int(t), int(h), float(length), float(heading), int(lane), int(d))
         for i, t, h, length, heading, lane, d in spec["arcs"]],
        spec["kind"], spec["rows"], spec["cols"], spec["spacing"],
        frozenset(spec["blocked_nodes"]),
    )
    profile = VehicleProfile(**spec["vehicle"])
    ex = spec["execution"]
    execution = ExecutionModel.build(ex["mode"], profile, ex["length"], ex["release_horizon"])
    return wmap, profile, execution, tuple(spec["stations"])


def make_way_from_spec(spec: MapSpec) -> MakeWayPolicy:
    """The map's idle-AGV rules (a spec recorded before they existed: idle AGVs hold)."""
    idle = spec.get("idle_agvs")
    if idle is None:
        return MakeWayPolicy()
    return MakeWayPolicy(idle["mode"], frozenset(idle["no_parking"]), int(idle["depth"]),
                         float(idle["timeout"]))


# -- routes -------------------------------------------------------------------------------------
def route_record(route: Route) -> dict[str, Any]:
    """What a committed route was, as it was answered: steps, start, statistics."""
    return {
        "steps": [[s.node, s.atime, s.dtime, s.tnode, s.heading_in, s.heading_out, s.arc_in]
                  for s in route.steps],
        "start_time": route.start_time,
        "start_heading": route.start_heading,
        "held_from": route.held_from,
        "stats": asdict(route.stats),
        "vehicle": None if route.vehicle is None else asdict(route.vehicle),
        "reason": route.reason,
        "for_agv": route.for_agv,
    }


def route_from_record(agv_id: str, record: dict[str, Any]) -> Route:
    steps = [Step(int(n), float(a), None if d is None else float(d), bool(t), hi, ho,
                  None if arc is None else int(arc))
             for n, a, d, t, hi, ho, arc in record["steps"]]
    vehicle = record.get("vehicle")
    return Route(agv_id, steps, float(record["start_time"]), PlanStats(**record["stats"]),
                 start_heading=record["start_heading"], held_from=record["held_from"],
                 vehicle=None if vehicle is None else VehicleProfile(**vehicle),
                 reason=record.get("reason", "request"), for_agv=record.get("for_agv"))


# -- snapshots ----------------------------------------------------------------------------------
@dataclass(slots=True)
class FleetState:
    """One map's state as plain data (everything but locks, caches and listeners)."""

    format: int
    spec: MapSpec
    windows: list[NodeWindow | LaneWindow]  # in the table's order of ids
    next_window_id: int
    routes: dict[str, Route]
    idle: dict[str, Any]  # agv id -> fleet.IdleAgv
    map_time: float
    events: list[Event]
    next_event_id: int
    hold_pending: dict[str, bool]
    closures: dict[str, Any]  # closure id -> closures.Closure
    closure_pending: dict[str, bool]
    next_closure: int
    vehicles: dict[str, VehicleProfile]
    #: AGVs that may be moved out of the way (make_way.py).
    movable: set[str] = field(default_factory=set)
    #: AGVs bound to VDA 5050 vehicles (vda_link.VdaLink), and the rejections counted.
    links: dict[str, Any] = field(default_factory=dict)
    order_rejections: int = 0
    reported_heading: dict[str, float] = field(default_factory=dict)

