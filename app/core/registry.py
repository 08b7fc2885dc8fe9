"""The maps the service holds, each with its fleet. The registry's own lock guards only
the dictionary: planning on one map never waits for another map. The registry's planning
engine (engine.PlanningEngine, chosen where the service is assembled) is every fleet's."""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from typing import Any

from app.core import replay
from app.core.engine import PlanningEngine
from app.core.errors import Conflict, InvalidMap, LimitReached, NotFound
from app.core.execution import ExecutionModel
from app.core.fleet import Fleet
from app.core.graph import WarehouseMap
from app.core.heuristics import HeuristicCache
from app.core.journal import NO_JOURNAL, FleetState, ReplayFailed, Store, map_spec
from app.core.kinematics import VehicleProfile
from app.core.make_way import MakeWayPolicy
from app.core.search_stats import PlanningBudget

__all__ = ["MapRegistry"]


class MapRegistry:
    def __init__(
        self,
        max_maps: int = 100,
        max_nodes: int = 250_000,
        max_agvs: int = 10_000,
        budget: PlanningBudget | None = None,
        cache: HeuristicCache | None = None,
        clock: Callable[[], float] = time.time,
        store: Store = NO_JOURNAL,
        engine: PlanningEngine | None = None,
    ) -> None:
        self.max_maps = max_maps
        self.max_nodes = max_nodes
        self.max_agvs = max_agvs
        self.budget = budget or PlanningBudget()
        # Not `cache or …`: an empty cache is falsy (it has a length).
        self.cache = cache if cache is not None else HeuristicCache()
        self.clock = clock
        #: Where every map's changes are recorded (memory only: nowhere).
        self.store = store
        #: Which search plans on its maps (default: the compiled one where it is built).
        self.engine = engine or PlanningEngine.default()
        self._fleets: dict[str, Fleet] = {}
        self._lock = threading.Lock()
        self._ids = itertools.count(1)

    def check_size(self, node_count: int) -> None:
        if node_count > self.max_nodes:
            raise InvalidMap(
                f"the map has {node_count} nodes; this service takes at most "
                f"{self.max_nodes} per map"
            )

    def add(self, wmap: WarehouseMap, profile: VehicleProfile, map_id: str | None = None,
            execution: ExecutionModel | None = None, stations: Sequence[int] = (),
            make_way: MakeWayPolicy | None = None) -> Fleet:
        """A new map with its fleet. `stations`: nodes whose exact heuristic tables are
        built now and kept (raises InvalidMap, adding nothing, when they do not fit).
        `make_way`: what its idle AGVs do (default: they hold their nodes)."""
        self.check_size(wmap.node_count)
        # Built before the map is added (and forgotten if adding fails): the map is never
        # there without its stations' tables.
        self.cache.pin(wmap, profile, stations, self.engine)
        try:
            return self._add(wmap, profile, map_id, execution, tuple(sorted(set(stations))),
                             make_way)
        except Exception:
            self.cache.forget_map(wmap)
            raise

    def _add(self, wmap: WarehouseMap, profile: VehicleProfile, map_id: str | None,
             execution: ExecutionModel | None, stations: tuple[int, ...],
             make_way: MakeWayPolicy | None = None) -> Fleet:
        with self._lock:
            if map_id is None:
                map_id = next(f"map-{i}" for i in self._ids if f"map-{i}" not in self._fleets)
            if map_id in self._fleets:
                raise Conflict(f"a map with id {map_id!r} already exists",
                               remedy="remove-map-or-rename")
            if len(self._fleets) >= self.max_maps:
                raise LimitReached(f"the service already holds {self.max_maps} maps, the "
                                   "limit", remedy="remove-a-map")
            fleet = Fleet(map_id, wmap, profile, self.cache, self.budget, self.max_agvs,
                          self.clock, execution=execution, stations=stations,
                          journal=self.store, make_way=make_way, engine=self.engine)
            # Recorded under the registry's lock: before any change of the new map.
            self.store.record(map_id, "map.add",
                              map_spec(map_id, wmap, profile, fleet.execution, stations,
                                       fleet.make_way))
            self.store.attach(map_id, partial(replay.capture, fleet))
            self._fleets[map_id] = fleet
            return fleet

    def get(self, map_id: str) -> Fleet:
        fleet = self._fleets.get(map_id)
        if fleet is None:
            raise NotFound(f"no map {map_id!r}", remedy="list-maps")
        return fleet

    def remove(self, map_id: str) -> Fleet:
        with self._lock:
            if map_id not in self._fleets:
                raise NotFound(f"no map {map_id!r}")
            self.store.forget(map_id)
            fleet = self._fleets.pop(map_id)
        self.cache.forget_map(fleet.map)
        return fleet

    def discard(self, map_id: str) -> Fleet | None:
        """Drop a map that is gone from the store already (a follower applying another
        instance's removal): nothing is recorded."""
        with self._lock:
            fleet = self._fleets.pop(map_id, None)
        if fleet is not None:
            self.cache.forget_map(fleet.map)
        return fleet

    def __contains__(self, map_id: object) -> bool:
        return map_id in self._fleets

    def all(self) -> list[Fleet]:
        with self._lock:
            return list(self._fleets.values())

    def restore(self, maps: Iterable[tuple[str, FleetState | None,
                                           list[tuple[str, dict[str, Any]]]]]) -> None:
        """Rebuild maps from a store: each from its snapshot (or its registration) and the
        operations recorded after it, replayed in order with nothing recorded again.
        Raises ReplayFailed naming the map and the operation that does not fit."""
        for map_id, snapshot, ops in maps:
            try:
                if snapshot is not None:
                    fleet = replay.restore(snapshot, self.cache, self.budget,
                                           self.max_agvs, self.clock, engine=self.engine)
                else:  # never snapshotted: from its registration on
                    fleet = replay.new_fleet(ops[0][1], self.cache, self.budget,
                                             self.max_agvs, self.clock, engine=self.engine)
                    ops = ops[1:]
            except Exception as exc:
                raise ReplayFailed(f"map {map_id!r} cannot be rebuilt: "
                                   f"{type(exc).__name__}: {exc}") from exc
            for i, (op, args) in enumerate(ops):
                try:
                    replay.apply(fleet, op, args)
                except Exception as exc:
                    raise ReplayFailed(f"map {map_id!r}: operation {i + 1} ({op}) does "
                                       f"not replay: {type(exc).__name__}: {exc}") from exc
            self.cache.pin(fleet.map, fleet.profile, fleet.stations, self.engine)
            fleet.journal = self.store
            self.store.attach(map_id, partial(replay.capture, fleet))
            with self._lock:
                self._fleets[map_id] = fleet
