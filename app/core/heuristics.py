"""Heuristics (planning model §3): lower bounds, in seconds, on the time left to a target.

Every heuristic is turned into one table per target: `stop[a]`, a lower bound for a vehicle
stopped at the head of arc `a` having arrived on it (its heading is the arc's), and
`passing[a]`, one for a vehicle running through that node at speed, straight on. The
planner reads only these tables, whatever heuristic built them.

- `euclidean`, `manhattan`, `paper` (eq. 11) use coordinates. `manhattan` and `paper` need
  every arc to be axis-aligned; on other maps they fall back to `euclidean`, and `paper`
  drops its braking terms on arcs too short to reach cruise speed. `Table.used` says which
  form ran.
- `exact`: the true turn-aware time to the target ignoring other vehicles, by one backward
  Dijkstra over (arc, motion) states with scipy's csgraph, cached per map and target in a
  bounded LRU.
"""

from __future__ import annotations

import math
import threading
from array import array
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from app.core.engine import PlanningEngine
from app.core.errors import InvalidMap
from app.core.graph import WarehouseMap
from app.core.kinematics import LENGTH_EPS, VehicleProfile, turn_angle
from app.core.native_arrays import exact_tables

__all__ = [
    "COUNT_UNREACHABLE", "HEURISTICS", "CoordinateTable", "ExactTable", "HeuristicCache",
    "HeuristicTable", "StopTurnCounts", "build_table",
]

HEURISTICS = ("exact", "paper", "manhattan", "euclidean")
_COUNT_NUDGE = 1e-6
COUNT_UNREACHABLE = 65535  # the largest value of an unsigned 16-bit count


@dataclass(frozen=True, slots=True)
class StopTurnCounts:
    """Fewest stops and turns still to come to park at the target, ignoring other vehicles
    (a lower bound), per arc b and the vehicle's motion on it. Unreachable states hold
    COUNT_UNREACHABLE, a bound no route comes near."""

    turned_onto: Sequence[int]  # stopped at tail(b), turned onto b
    running: Sequence[int]  # at speed at tail(b), along b
    arrived: Sequence[int]  # stopped at head(b), having arrived on b
    #: The three one after another, which the views above share (the compiled engine
    #: reads them as one array).
    flat: array[int]

    @classmethod
    def of(cls, flat: array[int], arcs: int) -> StopTurnCounts:
        view = memoryview(flat)
        return cls(view[:arcs], view[arcs : 2 * arcs], view[2 * arcs :], flat)


@dataclass(frozen=True, slots=True)
class HeuristicTable:
    """Lower bounds, in seconds, to park at `target`, per arc: `stop[a]` for a vehicle
    stopped at the head of arc a having arrived on it (its heading is a's), `passing[a]`
    for one running through that node at speed, straight on. Typed arrays, not lists:
    8 bytes a value instead of 32, for ~30 ns more per lookup (a 40k-cell map's table
    stays a few MiB). Two kinds: ExactTable and CoordinateTable."""

    name: str  # what was asked for
    used: str  # what ran (a fallback says so)
    target: int
    stop: Sequence[float]
    passing: Sequence[float]

    @property
    def counts(self) -> StopTurnCounts | None:
        """Stops and turns still to come, where the table knows them (exact tables)."""
        return None

    @property
    def nbytes(self) -> int:
        return _nbytes(self.stop, self.passing)

    def node_values(self, wmap: WarehouseMap) -> Sequence[float]:
        """A lower bound per node, whatever the heading."""
        raise NotImplementedError

    def at_start(self, wmap: WarehouseMap, profile: VehicleProfile, node: int,
                 heading: float | None) -> float:
        """A lower bound from a stopped start with a given (or free) heading."""
        raise NotImplementedError


@dataclass(frozen=True, slots=True)
class ExactTable(HeuristicTable):
    """The true turn-aware time on the empty map (a backward Dijkstra over arc states)."""

    departure: Sequence[float]  # per arc b: stopped at tail(b), turned onto b
    stop_turns: StopTurnCounts

    @property
    def counts(self) -> StopTurnCounts:
        return self.stop_turns

    @property
    def nbytes(self) -> int:
        return _nbytes(self.stop, self.passing, self.departure, self.stop_turns.flat)

    def node_values(self, wmap: WarehouseMap) -> Sequence[float]:
        """The least of the stop values over the arcs into each node."""
        values = [math.inf] * wmap.node_count
        values[self.target] = 0.0
        for arc in wmap.arcs:
            values[arc.head] = min(values[arc.head], self.stop[arc.index])
        return values

    def at_start(self, wmap: WarehouseMap, profile: VehicleProfile, node: int,
                 heading: float | None) -> float:
        if node == self.target:
            return 0.0
        best = math.inf
        for b in wmap.out_arcs[node]:
            arc = wmap.arcs[b]
            rot = 0.0 if heading is None else profile.rotation(turn_angle(heading, arc.heading))
            best = min(best, rot + self.departure[b])
        return best


@dataclass(frozen=True, slots=True)
class CoordinateTable(HeuristicTable):
    """A bound from coordinates alone (euclidean, manhattan, paper): one value per node,
    whatever the heading; `stop` and `passing` are both the value at each arc's head."""

    nodes: Sequence[float]

    @property
    def nbytes(self) -> int:
        return _nbytes(self.stop, self.passing, self.nodes)

    def node_values(self, wmap: WarehouseMap) -> Sequence[float]:
        return self.nodes

    def at_start(self, wmap: WarehouseMap, profile: VehicleProfile, node: int,
                 heading: float | None) -> float:
        return 0.0 if node == self.target else self.nodes[node]


def _nbytes(*parts: Sequence[float] | Sequence[int]) -> int:
    unique = {id(p): p for p in parts}.values()  # stop and passing may be one array
    return sum(p.itemsize * len(p) if isinstance(p, array) else 32 * len(p) for p in unique)


def _coordinate_values(
    wmap: WarehouseMap, profile: VehicleProfile, name: str, target: int
) -> tuple[np.ndarray, str]:
    xs, ys = np.asarray(wmap.xs), np.asarray(wmap.ys)
    dx = np.abs(xs - xs[target])
    dy = np.abs(ys - ys[target])
    v = profile.speed
    if name == "euclidean" or not wmap.axis_aligned:
        used = "euclidean" if name == "euclidean" else f"euclidean (fallback for {name}: " \
            "the map has arcs that are not axis-aligned)"
        return np.hypot(dx, dy) / v, used
    if name == "manhattan":
        return (dx + dy) / v, "manhattan"
    # paper, eq. (11): straight when aligned, else at least one stop and a 90° turn.
    turn = profile.rotation(90.0)
    used = "paper"
    if wmap.min_arc_length + LENGTH_EPS >= profile.accel_distance + profile.decel_distance:
        turn += profile.accel_time_extra + profile.decel_time_extra
    else:
        used = "paper (without braking terms: some arcs are shorter than L_a + L_d)"
    aligned = (dx < LENGTH_EPS) | (dy < LENGTH_EPS)
    return np.where(aligned, (dx + dy) / v, (dx + dy) / v + turn), used


class _ExactGraph:
    """The reversed (arc, motion) state graph of one map and profile, built once.

    States: P_b stopped at tail(b) turned onto b; Q_b at tail(b) at speed along b;
    Z_b stopped at head(b) having arrived on b. Forward moves: P_b → Z_b, P_b → Q_c,
    Q_b → Z_b, Q_b → Q_c (c straight on after b), Z_a → P_c (rotate at head(a)).
    Counts of stops and turns go on a smaller graph, one state R_b per arc ("on a run
    along b, its stop counted"): R_b → R_c straight on costs 0, R_b → R_c for any c
    leaving head(b) costs 1 + (1 if it turns): stop, turn, and the next run's stop. It
    ignores which moves the kinematics rule out, so its counts are lower bounds (equal on
    grids); P_b and Q_b take R_b's count, Z_b the best of its R_b → R_c moves.
    """

    def __init__(self, wmap: WarehouseMap, profile: VehicleProfile) -> None:
        arcs = wmap.arcs
        n = len(arcs)
        src: list[int] = []
        dst: list[int] = []
        cost: list[float] = []
        # The count graph over R states: (from arc, to arc, stops and turns).
        c_src: list[int] = []
        c_dst: list[int] = []
        c_cost: list[int] = []
        # Every stop-and-leave move (b, c, stops and turns), for the Z states' counts.
        stop_from: list[int] = []
        stop_to: list[int] = []
        stop_weight: list[int] = []

        def edge(a: int, b: int, t: float | None) -> None:
            if t is not None:
                src.append(a)
                dst.append(b)
                cost.append(t)

        def count_edge(a: int, b: int, stops_turns: int) -> None:
            c_src.append(a)
            c_dst.append(b)
            c_cost.append(stops_turns)

        for arc in arcs:
            b = arc.index
            edge(b, 2 * n + b, profile.arc_time(arc.length, True, True))
            edge(n + b, 2 * n + b, profile.arc_time(arc.length, False, True))
            start_to_speed = profile.arc_time(arc.length, True, False)
            cruise = profile.arc_time(arc.length, False, False)
            for c in wmap.straight_next[b]:
                edge(b, n + c, start_to_speed)
                edge(n + b, n + c, cruise)
                count_edge(b, c, 0)
            for c in wmap.out_arcs[arc.head]:
                angle = turn_angle(arc.heading, arcs[c].heading)
                edge(2 * n + b, c, profile.rotation(angle))
                stop_from.append(b)
                stop_to.append(c)
                stop_weight.append(1 + (angle > 0))
                if c not in wmap.straight_next[b]:  # straight on, running beats stopping
                    count_edge(b, c, 1 + (angle > 0))
        # Reversed: rows are forward heads, so a search from the target runs backwards.
        self.size = 3 * n
        self.reverse = csr_matrix(
            (np.asarray(cost, dtype=float), (np.asarray(dst), np.asarray(src))),
            shape=(self.size, self.size),
        )
        # csgraph drops zero weights as "no edge": every count move costs 1e-6 more, which
        # the floor taken afterwards removes (far fewer than 10^6 moves on any path).
        # (csr_matrix would add up repeated entries: each (b, c) is there once.)
        self.reverse_count = csr_matrix(
            (np.asarray(c_cost, dtype=float) + _COUNT_NUDGE,
             (np.asarray(c_dst, dtype=np.int64), np.asarray(c_src, dtype=np.int64))),
            shape=(n, n),
        )
        self.stop_from = np.asarray(stop_from, dtype=np.int64)
        self.stop_to = np.asarray(stop_to, dtype=np.int64)
        self.stop_weight = np.asarray(stop_weight, dtype=float)
        self.arc_count = n
        # Every (a, c) with c straight on after a, as two index arrays.
        pairs = [(a, c) for a in range(n) for c in wmap.straight_next[a]]
        self.straight_from = np.asarray([a for a, _ in pairs], dtype=np.int64)
        self.straight_to = np.asarray([c for _, c in pairs], dtype=np.int64)

    def distances(self, wmap: WarehouseMap, target: int) -> np.ndarray:
        sources = [2 * self.arc_count + a for a in wmap.in_arcs[target]]
        if not sources:
            return np.full(self.size, np.inf)
        return np.asarray(dijkstra(self.reverse, directed=True, indices=sources, min_only=True))

    def counts(self, wmap: WarehouseMap, target: int) -> np.ndarray:
        """Fewest stops and turns (at least) to stop at the target, per P/Q/Z state."""
        sources = list(wmap.in_arcs[target])
        if not sources:
            return np.full(self.size, np.inf)
        dist = dijkstra(self.reverse_count, directed=True, indices=sources, min_only=True)
        runs = np.floor(np.asarray(dist) + 1e-3)
        stopped = np.full(self.arc_count, np.inf)
        np.minimum.at(stopped, self.stop_from, self.stop_weight + runs[self.stop_to])
        stopped[wmap.arc_heads == target] = 0.0
        return np.concatenate([runs, runs, stopped])


def _floats(values: np.ndarray) -> array[float]:
    return array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def _counts(values: np.ndarray) -> array[int]:
    clipped = np.where(np.isfinite(values), np.minimum(values, COUNT_UNREACHABLE),
                       COUNT_UNREACHABLE)
    return array("H", clipped.astype(np.uint16).tobytes())


def build_table(
    wmap: WarehouseMap,
    profile: VehicleProfile,
    name: str,
    target: int,
    engine: PlanningEngine,
    exact_graph: _ExactGraph | None = None,
) -> HeuristicTable:
    """The table of heuristic `name` to `target`; the exact one by the engine's Dijkstra
    (the compiled one, or scipy's over `exact_graph`, made here if not given)."""
    if name == "exact" and exact_graph is None and engine.native_heuristics:
        # The same Dijkstra compiled (native/exact.cpp): no scipy graph to build.
        stop_n, passing_n, departure_n, counts_n = exact_tables(wmap, profile, target)
        return ExactTable(name, "exact", target, stop_n, passing_n, departure_n,
                          StopTurnCounts.of(counts_n, wmap.arc_count))
    if name == "exact":
        graph = exact_graph or _ExactGraph(wmap, profile)
        dist = graph.distances(wmap, target)
        n = wmap.arc_count
        departure = dist[:n]
        moving = dist[n : 2 * n]
        stop = dist[2 * n :].copy()
        stop[wmap.arc_heads == target] = 0.0
        # Running through head(a) straight on: continue on some c, i.e. moving at tail(c).
        passing = np.full(n, np.inf)
        np.minimum.at(passing, graph.straight_from, moving[graph.straight_to])
        counts = StopTurnCounts.of(_counts(graph.counts(wmap, target)), n)
        return ExactTable(name, "exact", target, _floats(stop), _floats(passing),
                          _floats(departure), counts)
    if name not in HEURISTICS:
        raise ValueError(f"unknown heuristic {name!r}")
    values, used = _coordinate_values(wmap, profile, name, target)
    per_arc = _floats(values[wmap.arc_heads]) if wmap.arc_count else array("d")
    return CoordinateTable(name, used, target, per_arc, per_arc, _floats(values))


class HeuristicCache:
    """Tables per (map, profile, heuristic, target), least recently used first out once
    their estimated size passes `max_bytes`. Thread-safe; building happens outside the lock
    (two threads may build the same table once each, which is harmless)."""

    def __init__(self, max_bytes: int = 256 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._tables: OrderedDict[tuple[int, VehicleProfile, str, int], HeuristicTable] = (
            OrderedDict()
        )
        self._graphs: dict[tuple[int, VehicleProfile], _ExactGraph] = {}
        self._bytes = 0
        # Tables built at a map's registration for its stations: never evicted.
        self._pinned: dict[tuple[int, VehicleProfile, str, int], HeuristicTable] = {}
        self._pinned_bytes = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    @property
    def nbytes(self) -> int:
        return self._bytes + self._pinned_bytes

    def __len__(self) -> int:
        return len(self._tables) + len(self._pinned)

    def pin(self, wmap: WarehouseMap, profile: VehicleProfile, targets: Sequence[int],
            engine: PlanningEngine) -> None:
        """Build the exact tables of `targets` now and keep them until the map is forgotten
        (never evicted): a map's declared stations are warm from their first request.
        Raises InvalidMap when they would not fit in the cache's memory."""
        targets = sorted(set(targets))
        if not targets:
            return
        graph = None if engine.native_heuristics else _ExactGraph(wmap, profile)
        built: list[tuple[tuple[int, VehicleProfile, str, int], HeuristicTable]] = []
        for i, target in enumerate(targets):
            table = build_table(wmap, profile, "exact", target, engine, graph)
            if i == 0 and table.nbytes * len(targets) + self._pinned_bytes > self.max_bytes:
                raise InvalidMap(
                    f"the exact tables of {len(targets)} stations would take about "
                    f"{table.nbytes * len(targets) / 2**20:.0f} MiB, more than the heuristic "
                    f"cache holds ({self.max_bytes / 2**20:.0f} MiB with "
                    f"{self._pinned_bytes / 2**20:.0f} MiB pinned already): declare fewer "
                    "stations", remedy="raise-heuristic-cache")
            built.append(((wmap.uid, profile, "exact", target), table))
        with self._lock:
            if graph is not None:
                self._graphs.setdefault((wmap.uid, profile), graph)
            for key, table in built:
                if key not in self._pinned:
                    self._pinned[key] = table
                    self._pinned_bytes += table.nbytes
                old = self._tables.pop(key, None)
                if old is not None:
                    self._bytes -= old.nbytes
            self._evict()

    def get(
        self, wmap: WarehouseMap, profile: VehicleProfile, name: str, target: int,
        engine: PlanningEngine,
    ) -> tuple[HeuristicTable, bool]:
        """The table and whether it came from the cache (warm); built by `engine` if not
        (the engines' tables agree to 1e-9, test_native: a cached one serves either)."""
        key = (wmap.uid, profile, name, target)
        with self._lock:
            table = self._pinned.get(key)
            if table is not None:
                self.hits += 1
                return table, True
            table = self._tables.get(key)
            if table is not None:
                self._tables.move_to_end(key)
                self.hits += 1
                return table, True
            self.misses += 1
            graph = self._graphs.get(key[:2]) if name == "exact" else None
        if name == "exact" and graph is None and not engine.native_heuristics:
            graph = _ExactGraph(wmap, profile)
            with self._lock:
                self._graphs[(wmap.uid, profile)] = graph
        table = build_table(wmap, profile, name, target, engine, graph)
        with self._lock:
            if key not in self._tables:
                self._tables[key] = table
                self._bytes += table.nbytes
            self._evict()
        return table, False

    def _evict(self) -> None:
        """Least recently used tables out until the cache fits (the last one stays)."""
        while self._bytes + self._pinned_bytes > self.max_bytes and len(self._tables) > 1:
            _, old = self._tables.popitem(last=False)
            self._bytes -= old.nbytes

    def forget_map(self, wmap: WarehouseMap) -> None:
        """Drop every table of a map (it was deleted)."""
        with self._lock:
            for key in [k for k in self._tables if k[0] == wmap.uid]:
                self._bytes -= self._tables.pop(key).nbytes
            for key in [k for k in self._pinned if k[0] == wmap.uid]:
                self._pinned_bytes -= self._pinned.pop(key).nbytes
            for gkey in [k for k in self._graphs if k[0] == wmap.uid]:
                del self._graphs[gkey]
