"""What the compiled engine (module app.core._engine) reads, as flat arrays it owns:

- the reservation table's windows, sorted per node (lo, hi, holder) and per lane (start,
  end, direction, holder), kept in step by `ReservationTable.add` / `remove` (every change
  of a window goes through those two), so a request hands the engine its table as it is,
  with nothing rebuilt; holders are numbered here, once each, for int comparisons; the
  check of a planned route's windows against them (`WindowArrays.first_conflict`);
- a map's arcs and adjacency with one profile's arc times, built once per map and profile;
- the exact heuristic's tables (heuristics.build_table), by its Dijkstra in C++.
"""

from __future__ import annotations

import math
import threading
import weakref
from array import array
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from app.core.graph import WarehouseMap
from app.core.kinematics import VehicleProfile

try:
    from app.core import _engine
except ImportError:  # not built (a source tree without `pip install`): Python engine only
    _engine = None  # type: ignore[assignment]

if TYPE_CHECKING:
    from app.core.windows import LaneWindow, NodeWindow, WindowColumns

__all__ = ["WindowArrays", "exact_tables", "map_arrays", "native_built"]


def native_built() -> bool:
    return _engine is not None


class WindowArrays:
    """The engine's copy of one reservation table's windows."""

    def __init__(self, clearance: float) -> None:
        assert _engine is not None
        self.native = _engine.WindowTable(clearance)
        self._holders: dict[str, int] = {}
        # What was handed to the engine per window id, so removal names the same values
        # even if a caller changed the window object in between.
        self._added: dict[str, tuple[bool, int, float, float, int, int]] = {}

    def holder_index(self, holder: str) -> int:
        """The holder's number, -1 if it never held anything (matches no window)."""
        return self._holders.get(holder, -1)

    def add_node(self, window: NodeWindow) -> None:
        holder = self._holders.setdefault(window.holder, len(self._holders))
        self.native.add_node(window.node, window.lo, window.hi, holder)
        self._added[window.id] = (True, window.node, window.lo, window.hi, 0, holder)

    def add_lane(self, window: LaneWindow) -> None:
        holder = self._holders.setdefault(window.holder, len(self._holders))
        self.native.add_lane(window.lane, window.start, window.end, window.direction, holder)
        self._added[window.id] = (False, window.lane, window.start, window.end,
                                  window.direction, holder)

    def first_conflict(self, nodes: Sequence[NodeWindow], lanes: Sequence[LaneWindow],
                       holder: str) -> int:
        """validation.conflicting's compiled twin, GIL released: the index of the first of
        these windows (node windows, then lane windows) that meets another holder's, or
        -1."""
        return self._first_conflict(
            [w.node for w in nodes], [w.start for w in nodes], [w.end for w in nodes],
            [w.lane for w in lanes], [w.start for w in lanes], [w.end for w in lanes],
            [w.direction for w in lanes], holder)

    def first_conflict_of(self, columns: WindowColumns, holder: str) -> int:
        """The same for a planned route's windows as columns: no window objects made."""
        steps, spans, arcs = columns.steps, columns.spans, columns.arcs
        return self._first_conflict(
            [s.node for s in steps], [lo for lo, _ in spans], [hi for _, hi in spans],
            [a.lane for a in arcs], columns.departures,
            [steps[i + 1].atime for i in range(len(arcs))],
            [a.direction * columns.lane_class for a in arcs], holder)

    def _first_conflict(self, nodes: list[int], starts: list[float], ends: list[float],
                        lanes: list[int], lane_starts: list[float],
                        lane_ends: list[float], directions: list[int], holder: str) -> int:
        return int(self.native.first_conflict(
            array("i", nodes), array("d", starts), array("d", ends), array("i", lanes),
            array("d", lane_starts), array("d", lane_ends),
            array("i", directions), self.holder_index(holder)))

    def remove(self, window_id: str) -> None:
        is_node, index, lo, hi, direction, holder = self._added.pop(window_id)
        if is_node:
            found = self.native.remove_node(index, lo, hi, holder)
        else:
            found = self.native.remove_lane(index, lo, hi, direction, holder)
        assert found, f"window {window_id} was not in the engine's table"


# -- the map's arrays, once per map and profile ----------------------------------------
_maps: weakref.WeakKeyDictionary[WarehouseMap, dict[tuple[VehicleProfile, int], Any]] = (
    weakref.WeakKeyDictionary()
)
_maps_lock = threading.Lock()


def _csr(lists: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
    offsets = np.zeros(len(lists) + 1, dtype=np.int32)
    np.cumsum([len(x) for x in lists], out=offsets[1:])
    flat = np.fromiter((i for x in lists for i in x), dtype=np.int32, count=int(offsets[-1]))
    return offsets, flat


def map_arrays(wmap: WarehouseMap, profile: VehicleProfile, lane_class: int = 1) -> Any:
    """The map's arcs as the engine reads them, timed for the profile; each arc's
    direction times the vehicle's lane class (mixed fleets: environment.PlanRequest)."""
    with _maps_lock:
        found = _maps.get(wmap, {}).get((profile, lane_class))
    if found is not None:
        return found
    assert _engine is not None
    arcs = wmap.arcs

    def column(field: str, dtype: type) -> np.ndarray:
        return np.fromiter((getattr(a, field) for a in arcs), dtype=dtype, count=len(arcs))

    # Arc times by length: maps have few distinct lengths. NaN: impossible (None).
    by_length: dict[float, tuple[float, float, float, float]] = {}
    for a in arcs:
        if a.length not in by_length:
            by_length[a.length] = tuple(  # type: ignore[assignment]
                math.nan if t is None else t
                for t in (profile.arc_time(a.length, s, e)
                          for s, e in ((True, True), (True, False), (False, True),
                                       (False, False))))
    times = np.array([by_length[a.length] for a in arcs], dtype=np.float64).reshape(-1, 4)
    out_off, out_arcs = _csr(wmap.out_arcs)
    in_off, in_arcs = _csr(wmap.in_arcs)
    straight_off, straight = _csr(wmap.straight_next)
    built = _engine.MapArrays(
        column("tail", np.int32), column("head", np.int32), column("lane", np.int32),
        column("direction", np.int32) * np.int32(lane_class), column("heading", np.float64),
        out_off, out_arcs, in_off, in_arcs, straight_off, straight,
        np.ascontiguousarray(times[:, 0]), np.ascontiguousarray(times[:, 1]),
        np.ascontiguousarray(times[:, 2]), np.ascontiguousarray(times[:, 3]),
        profile.rotation_time,
    )
    with _maps_lock:
        _maps.setdefault(wmap, {})[(profile, lane_class)] = built
    return built


def exact_tables(wmap: WarehouseMap, profile: VehicleProfile, target: int
                 ) -> tuple[array[float], array[float], array[float], array[int]]:
    """The exact heuristic's stop, passing, departure and counts arrays to `target` (see
    heuristics._ExactGraph for the state graph; the same Dijkstra, compiled)."""
    assert _engine is not None
    stop, passing, departure, counts = _engine.exact_tables(map_arrays(wmap, profile), target)
    floats = []
    for raw in (stop, passing, departure):
        values = array("d")
        values.frombytes(raw)
        floats.append(values)
    stops_turns = array("H")
    stops_turns.frombytes(counts)
    return floats[0], floats[1], floats[2], stops_turns
