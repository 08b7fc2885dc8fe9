"""What the property tests share: random maps (MapSpec, map_specs), times on the
reference's 0.25 s grid, a fleet with its own heuristic cache, and a whole-table scan for
§4 conflicts written from the rules (not the core's code)."""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from itertools import combinations
from typing import Any

from hypothesis import HealthCheck
from hypothesis import strategies as st

from app.core import Fleet, HeuristicCache, VehicleProfile, WarehouseMap, grid_map
from tests.support.core_helpers import PAPER_PROFILE, UNIT_PROFILE

EPS = 1e-6
DT = 0.25
INF = math.inf
PROFILES = {"paper": PAPER_PROFILE, "unit": UNIT_PROFILE}
COMMON = {
    "deadline": None,
    "derandomize": True,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}


def fleet(wmap: WarehouseMap, profile: VehicleProfile,
          cache: HeuristicCache | None = None) -> Fleet:
    """A fleet with its own heuristic cache: the shared one of core_helpers is keyed by
    ``id(map)``, which a garbage-collected map's successor may reuse (see
    test_heuristic_cache_survives_a_reused_map_id)."""
    return Fleet("test", wmap, profile, cache if cache is not None else HeuristicCache())


def quarters(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Multiples of 0.25 in [lo, hi]."""
    return st.integers(round(lo / DT), round(hi / DT)).map(lambda k: k * DT)


# ------------------------------------------------------------------------------- maps


@dataclass(frozen=True)
class MapSpec:
    rows: int
    cols: int
    blocked: tuple[int, ...]
    one_way: tuple[tuple[int, int], ...]
    cut: tuple[tuple[int, int], ...]

    def build(self) -> Any:
        return grid_map(self.rows, self.cols, blocked_nodes=self.blocked,
                        one_way_arcs=self.one_way, blocked_arcs=self.cut)

    @property
    def free(self) -> list[int]:
        return [n for n in range(1, self.rows * self.cols + 1) if n not in self.blocked]


def _neighbour_pairs(rows: int, cols: int, free: set[int]) -> list[tuple[int, int]]:
    pairs = []
    for n in sorted(free):
        r, c = divmod(n - 1, cols)
        if c + 1 < cols and n + 1 in free:
            pairs.append((n, n + 1))
        if r + 1 < rows and n + cols in free:
            pairs.append((n, n + cols))
    return pairs


@st.composite
def map_specs(draw: st.DrawFn, min_side: int = 4, max_side: int = 6) -> MapSpec:
    kind = draw(st.sampled_from(["grid", "grid", "corridor"]))
    if kind == "corridor":
        # A 1-wide corridor (row 1) with 0-2 one-node sidings above or below it: where two
        # vehicles meet head-on, one must wait in a siding or behind the other.
        rows, cols = 3, draw(st.integers(4, 7))
        corridor = {cols + c + 1 for c in range(cols)}
        sidings = draw(st.sets(st.sampled_from(
            [c + 1 for c in range(cols)] + [2 * cols + c + 1 for c in range(cols)]),
            max_size=2))
        free = corridor | sidings
        blocked = tuple(n for n in range(1, rows * cols + 1) if n not in free)
        return MapSpec(rows, cols, blocked, (), ())
    rows = draw(st.integers(min_side, max_side))
    cols = draw(st.integers(min_side, max_side))
    n = rows * cols
    blocked = draw(st.sets(st.integers(1, n), max_size=n // 3))
    free = set(range(1, n + 1)) - blocked
    if not free:
        free = {1}
        blocked.discard(1)
    pairs = _neighbour_pairs(rows, cols, free)
    special: list[tuple[int, int]] = []
    if pairs:
        special = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=5))
    one_way: list[tuple[int, int]] = []
    cut: list[tuple[int, int]] = []
    for a, b in special:
        how = draw(st.sampled_from(["forward", "backward", "cut"]))
        if how == "forward":
            one_way.append((a, b))
        elif how == "backward":
            one_way.append((b, a))
        else:
            cut.append((a, b))
    return MapSpec(rows, cols, tuple(sorted(blocked)), tuple(one_way), tuple(cut))


def snapshot(fl: Fleet) -> tuple[Any, ...]:
    nodes = sorted((w.id, w.kind, w.holder, w.node, w.start, w.end, w.step)
                   for w in fl.table.node_windows())
    lanes = sorted((w.id, w.holder, w.arc, w.start, w.end, w.step)
                   for w in fl.table.lane_windows())
    routes = sorted((agv, id(r)) for agv, r in fl.routes.items())
    idle = sorted((agv, i.node, i.since, i.window_id) for agv, i in fl.idle.items())
    return nodes, lanes, routes, idle, len(fl.table)


def overlap(s1: float, e1: float, s2: float, e2: float) -> bool:
    """§4: open intervals, 1e-6 s tolerance."""
    return s1 < e2 - EPS and s2 < e1 - EPS


def reversed_order(s1: float, e1: float, s2: float, e2: float) -> bool:
    """Same lane, same direction: one enters first and leaves last (overtaking)."""
    return (s1 < s2 - EPS and e1 > e2 + EPS) or (s2 < s1 - EPS and e2 > e1 + EPS)


def table_conflicts(fl: Fleet) -> list[str]:
    """Every §4 conflict between windows of distinct holders in the fleet's table."""
    found: list[str] = []
    by_node: dict[int, list[Any]] = defaultdict(list)
    for w in fl.table.node_windows():
        by_node[w.node].append(w)
    for ws in by_node.values():
        for a, b in combinations(ws, 2):
            if a.holder != b.holder and overlap(a.start, a.end, b.start, b.end) and not (
                    a.kind == b.kind == "closure") and not any(  # both close it
                    w.kind == "closure" and w.end <= w.start + EPS for w in (a, b)):
                # (a closure part over before what it waited for had passed: empty)
                found.append(f"node {fl.map.node_ids[a.node]}: {a} vs {b}")
    by_lane: dict[frozenset[int], list[tuple[int, int, Any]]] = defaultdict(list)
    for w in fl.table.lane_windows():
        arc = fl.map.arcs[w.arc]
        by_lane[frozenset((arc.tail, arc.head))].append((arc.tail, arc.head, w))
    for ws in by_lane.values():
        for (u1, v1, a), (u2, v2, b) in combinations(ws, 2):
            if a.holder == b.holder or a.direction == b.direction == 0:
                continue  # two closures of a lane (direction 0) both close it
            if any(w.direction == 0 and w.end <= w.start + EPS for w in (a, b)):
                continue  # a closure part that was over before the lane was free: empty
            if (u1, v1) == (v2, u2) and overlap(a.start, a.end, b.start, b.end):
                found.append(f"head-on: {a} vs {b}")
            if (u1, v1) == (u2, v2) and reversed_order(a.start, a.end, b.start, b.end):
                found.append(f"overtaking: {a} vs {b}")
    return found + closed_lane_conflicts(fl)


def closed_lane_conflicts(fl: Fleet) -> list[str]:
    """Traversals still to come that run a closed lane (a closure's lane window, direction
    0) while it is closed, either way — confirmed maps have no lane windows of routes, so
    this reads the routes' steps."""
    found: list[str] = []
    closed = [w for w in fl.table.lane_windows()
              if w.direction == 0 and w.end > w.start + EPS]  # an empty part closes nothing
    for route in fl.routes.values():
        last = len(route.steps) if route.blocked_from is None else route.blocked_from + 1
        for k in range(route.reported + 1, last):
            step, before = route.steps[k], route.steps[k - 1]
            if step.arc_in is None or before.dtime is None:
                continue
            lane = fl.map.arcs[step.arc_in].lane
            for w in closed:
                if w.lane == lane and overlap(before.dtime, step.atime, w.start, w.end):
                    found.append(f"{route.agv_id} step {k} runs closed lane {w}")
    return found
