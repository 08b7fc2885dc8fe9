"""Warehouse maps (planning model §1): directed lanes between nodes with coordinates.

Nodes are addressed by their external id (int or str) at the edges of the core and by a
dense index inside it. Arcs `a → b` and `b → a` share one *lane*: the lane is what
head-on and overtaking conflicts are about. Every arc has a heading, the direction of
travel in degrees counter-clockwise from +x.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from app.core.errors import InvalidMap, InvalidRequest, UnknownNode
from app.core.kinematics import LENGTH_EPS, STRAIGHT_DEGREES, turn_angle

__all__ = ["GRID_HEADINGS", "Arc", "ArcSpec", "NodeId", "NodeSpec", "WarehouseMap"]

NodeId = int | str

#: Grid headings by name, degrees counter-clockwise from +x (east). N points to row 0.
GRID_HEADINGS: dict[str, float] = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}
_MAP_UIDS = itertools.count(1)  # never reused, unlike id()


@dataclass(frozen=True, slots=True)
class NodeSpec:
    id: NodeId
    x: float
    y: float


@dataclass(frozen=True, slots=True)
class ArcSpec:
    """An arc as a client gives it: `two_way` adds the reverse arc on the same lane."""

    source: NodeId
    target: NodeId
    length: float | None = None
    two_way: bool = True


@dataclass(frozen=True, slots=True)
class Arc:
    index: int
    tail: int
    head: int
    length: float
    heading: float
    lane: int
    #: +1 if the arc runs from the lane's lower node index to its higher one, else -1.
    direction: int


@dataclass(eq=False)
class WarehouseMap:
    """An immutable directed graph of nodes and lanes. Build it with `from_specs`,
    `app.core.grids.grid_map` or `app.core.grids.load_movingai`."""

    node_ids: list[NodeId]
    xs: list[float]
    ys: list[float]
    arcs: list[Arc]
    kind: str = "graph"
    rows: int | None = None
    cols: int | None = None
    spacing: float | None = None
    blocked_nodes: frozenset[int] = frozenset()
    index_of: dict[NodeId, int] = field(init=False)
    out_arcs: list[list[int]] = field(init=False)
    in_arcs: list[list[int]] = field(init=False)
    #: For each arc, the arcs leaving its head straight on (heading change under 1°).
    straight_next: list[list[int]] = field(init=False)
    lane_count: int = field(init=False)
    axis_aligned: bool = field(init=False)
    min_arc_length: float = field(init=False)
    #: Unique for the life of the process: caches key on it.
    uid: int = field(init=False)

    def __post_init__(self) -> None:
        self.uid = next(_MAP_UIDS)
        self.index_of = {node_id: i for i, node_id in enumerate(self.node_ids)}
        n = len(self.node_ids)
        self.out_arcs = [[] for _ in range(n)]
        self.in_arcs = [[] for _ in range(n)]
        for arc in self.arcs:
            self.out_arcs[arc.tail].append(arc.index)
            self.in_arcs[arc.head].append(arc.index)
        self.straight_next = [
            [
                nxt
                for nxt in self.out_arcs[arc.head]
                if turn_angle(arc.heading, self.arcs[nxt].heading) == 0.0
            ]
            for arc in self.arcs
        ]
        self.lane_count = 1 + max((arc.lane for arc in self.arcs), default=-1)
        self.axis_aligned = all(
            abs(self.xs[a.tail] - self.xs[a.head]) < LENGTH_EPS
            or abs(self.ys[a.tail] - self.ys[a.head]) < LENGTH_EPS
            for a in self.arcs
        )
        self.min_arc_length = min((a.length for a in self.arcs), default=math.inf)

    # -- construction --------------------------------------------------------------------
    @classmethod
    def from_specs(
        cls,
        nodes: Sequence[NodeSpec],
        arcs: Iterable[ArcSpec],
        **grid_info: object,
    ) -> WarehouseMap:
        """Validate a node/arc description and build the map; raises `InvalidMap`."""
        if not nodes:
            raise InvalidMap("a map needs at least one node")
        ids: list[NodeId] = []
        index: dict[NodeId, int] = {}
        for spec in nodes:
            if isinstance(spec.id, bool) or not isinstance(spec.id, int | str):
                raise InvalidMap(f"node id {spec.id!r} must be an integer or a string")
            if spec.id in index:
                raise InvalidMap(f"duplicate node id {spec.id!r}")
            if not (math.isfinite(spec.x) and math.isfinite(spec.y)):
                raise InvalidMap(f"node {spec.id!r} has a non-finite coordinate")
            index[spec.id] = len(ids)
            ids.append(spec.id)
        xs = [float(s.x) for s in nodes]
        ys = [float(s.y) for s in nodes]

        lanes: dict[tuple[int, int], int] = {}
        seen: dict[tuple[int, int], float] = {}
        built: list[Arc] = []

        def add(tail: int, head: int, length: float) -> None:
            if (tail, head) in seen:
                if abs(seen[(tail, head)] - length) > LENGTH_EPS:
                    raise InvalidMap(
                        f"arc {ids[tail]!r} → {ids[head]!r} is given twice with different "
                        f"lengths ({seen[(tail, head)]} and {length})"
                    )
                return
            seen[(tail, head)] = length
            key = (min(tail, head), max(tail, head))
            lane = lanes.setdefault(key, len(lanes))
            heading = math.degrees(math.atan2(ys[head] - ys[tail], xs[head] - xs[tail])) % 360.0
            built.append(
                Arc(len(built), tail, head, length, heading, lane, 1 if tail < head else -1)
            )

        for link in arcs:
            for end in (link.source, link.target):
                if end not in index:
                    raise InvalidMap(
                        f"arc {link.source!r} → {link.target!r} names node {end!r}, "
                        "which is not on the map"
                    )
            tail, head = index[link.source], index[link.target]
            if tail == head:
                raise InvalidMap(f"arc {link.source!r} → {link.target!r} is a loop")
            straight = math.hypot(xs[head] - xs[tail], ys[head] - ys[tail])
            if straight <= 0:
                raise InvalidMap(
                    f"arc {link.source!r} → {link.target!r} joins two nodes at the same "
                    "place"
                )
            length = straight if link.length is None else float(link.length)
            if not (math.isfinite(length) and length > 0):
                raise InvalidMap(
                    f"arc {link.source!r} → {link.target!r}: length must be positive, got "
                    f"{link.length}"
                )
            if length < straight - LENGTH_EPS:
                raise InvalidMap(
                    f"arc {link.source!r} → {link.target!r}: length {length} is shorter "
                    f"than the straight line between its nodes ({straight:.6g}); give at least that"
                )
            add(tail, head, length)
            if link.two_way:
                add(head, tail, length)
        return cls(ids, xs, ys, built, **grid_info)  # type: ignore[arg-type]

    # -- lookups ---------------------------------------------------------------------------
    @cached_property
    def arc_heads(self) -> np.ndarray:
        """The head node of every arc, as one index array (for vectorised tables)."""
        return np.fromiter((a.head for a in self.arcs), dtype=np.int64, count=len(self.arcs))

    @property
    def node_count(self) -> int:
        return len(self.node_ids)

    @property
    def arc_count(self) -> int:
        return len(self.arcs)

    def index(self, node_id: NodeId) -> int:
        """Dense index of a node id; on a grid, "12" and 12 name the same node."""
        found = self.index_of.get(node_id)
        if found is None and isinstance(node_id, str) and self.kind == "grid":
            try:
                found = self.index_of.get(int(node_id))
            except ValueError:
                found = None
        if found is None:
            if isinstance(node_id, int) and not isinstance(node_id, bool):
                grid_index = node_id - 1
                if grid_index in self.blocked_nodes:
                    raise UnknownNode(f"node {node_id} is blocked on this map")
            raise UnknownNode(f"node {node_id!r} is not on this map")
        return found

    def resolve(self, raw: NodeId) -> NodeId:
        """The map's own id for a node as a client spells it: exactly, else `"12"` ↔ `12`
        (query strings carry only text; JSON may carry either), spaces around it ignored.
        Raises UnknownNode in `index`'s words."""
        if raw in self.index_of:
            return raw
        if isinstance(raw, str):
            text = raw.strip()
            if text in self.index_of:
                return text
            if len(text) <= 20:  # int() of a huge string is slow; no node id is that long
                try:
                    number = int(text)
                except ValueError:
                    number = None
                if number is not None and number in self.index_of:
                    return number
        elif str(raw) in self.index_of:
            return str(raw)
        return self.node_ids[self.index(raw)]

    def arc_between(self, tail: int, head: int) -> Arc | None:
        for a in self.out_arcs[tail]:
            if self.arcs[a].head == head:
                return self.arcs[a]
        return None

    def parse_heading(self, heading: str | float | None) -> float | None:
        """A client's heading: N/E/S/W on a grid, degrees on any map, None for free."""
        if heading is None:
            return None
        if isinstance(heading, str):
            key = heading.strip().upper()
            if key in GRID_HEADINGS:
                return GRID_HEADINGS[key]
            try:
                heading = float(heading)
            except ValueError:
                raise InvalidMapHeading(heading) from None
        if not math.isfinite(heading):
            raise InvalidMapHeading(heading)
        return float(heading) % 360.0

    def format_heading(self, heading: float | None) -> str | float | None:
        """N/E/S/W on a grid (where the heading is one of them), else degrees."""
        if heading is None:
            return None
        if self.kind == "grid":
            for name, degrees in GRID_HEADINGS.items():
                if turn_angle(degrees, heading) < STRAIGHT_DEGREES / 2:
                    return name
        return round(heading, 6)


class InvalidMapHeading(InvalidRequest):
    """A heading that is neither N/E/S/W nor a number of degrees."""

    def __init__(self, heading: object) -> None:
        super().__init__(
            f"heading {heading!r} is not understood: use N, E, S, W or degrees "
            "counter-clockwise from +x"
        )
