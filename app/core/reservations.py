"""The reservation table (planning model §4): who holds which node and lane, when.

Node windows are kept per node, lane windows per lane, each in a list sorted by start, so
that a lookup is a bisection. Safe intervals of a node (the times a vehicle may be there)
are derived from its windows and cached until they change. Every window has an id, a kind
(`route`, `idle`, `hold`, `closure`) and a holder (the AGV or the client that placed the hold).
"""

from __future__ import annotations

import math
from bisect import bisect_left, insort_right
from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import Any

from app.core.conflicts import FREE, TIME_EPS, SafeIntervals, free_intervals, overlaps
from app.core.native_arrays import WindowArrays, native_built
from app.core.windows import LaneWindow, NodeWindow

__all__ = ["LaneWindow", "NodeWindow", "ReservationTable"]

INF = math.inf


#: One logged change of a tracked table: ("added", id), ("removed", a copy of the window)
#: or ("orders", what a renumbering changed).
_Step = tuple[str, "str | NodeWindow | LaneWindow | Renumbered"]


def _start_key(window: NodeWindow | LaneWindow) -> float:
    return window.start


# A node's or lane's windows: a plain list kept sorted by start. Most hold a handful, and
# a sorted container of its own per node cost more to make and fill than the bisections
# it saves (a commit adds a window at each node and lane of its route).
Bucket = list[Any]


def _insert(bucket: Bucket, window: NodeWindow | LaneWindow) -> None:
    insort_right(bucket, window, key=_start_key)


def _take_out(bucket: Bucket, window: NodeWindow | LaneWindow) -> None:
    """Remove this very window (not an equal one) from its bucket."""
    i = bisect_left(bucket, window.start, key=_start_key)
    while i < len(bucket) and bucket[i].start == window.start:
        if bucket[i] is window:
            del bucket[i]
            return
        i += 1
    raise ValueError(f"window {window.id} is not where its start puts it")


#: Orders a renumbering changed: (window id, its order before), for an undo.
Renumbered = list[tuple[str, float | None]]


def _place(bucket: Bucket, window: NodeWindow | LaneWindow, log: Renumbered) -> None:
    """Give a new window its place in the order of its node or lane: after every window
    that starts no later, before every one that starts later, as a number between those
    orders (its own start when that fits, so orders stay close to times).

    The bounds are read from the orders themselves, not from the windows' neighbours by
    start: while a window is blocked it keeps the start it had (its end is unknown), so
    starts and orders may disagree there, and a window put between two neighbours by
    start could land behind a window it passes first (a passing-order cycle)."""
    lo, hi = _bounds(bucket, window.start)
    if lo < window.start < hi or (window.start == -INF and lo == -INF and hi > -INF):
        window.order = window.start
        return
    if lo < hi and _between(lo, hi) is None:
        _renumber(bucket, log)  # no float left between the two
        lo, hi = _bounds(bucket, window.start)
    if lo >= hi:
        # Not a settled order (a window that starts later is ordered before one that
        # starts earlier): after those that start no later, as their times say.
        hi = min((o for w in bucket if (o := _order_key(w)) > lo), default=INF)
    order = _between(lo, hi)
    window.order = window.start if order is None else order


def _bounds(bucket: Bucket, start: float) -> tuple[float, float]:
    """The highest order of the windows that start no later than `start`, the lowest of
    those that start later (±∞ where there are none)."""
    lo, hi = -INF, INF
    for w in bucket:
        order = _order_key(w)
        if w.start <= start:
            lo = max(lo, order)
        else:
            hi = min(hi, order)
    return lo, hi


def _renumber(bucket: Iterable[NodeWindow | LaneWindow], log: Renumbered) -> None:
    """Number a whole order again, 0, 1, 2, …, keeping it (the old numbers go to `log`)."""
    for n, w in enumerate(sorted(bucket, key=_order_key)):
        log.append((w.id, w.order))
        w.order = float(n)


def _between(lo: float, hi: float) -> float | None:
    if lo == -INF:
        x = hi - 1.0 if hi < INF else 0.0
    elif hi == INF:
        x = lo + 1.0
    else:
        x = lo + (hi - lo) / 2
    return x if lo < x < hi else None


def _order_key(window: NodeWindow | LaneWindow) -> float:
    assert window.order is not None
    return window.order


class ReservationTable:
    """Node and lane windows of one map. Not thread-safe by itself: the fleet's lock guards it."""

    def __init__(self, clearance: float) -> None:
        self.clearance = clearance
        self._nodes: dict[int, Bucket] = {}
        self._lanes: dict[int, Bucket] = {}
        self._lane_longest: dict[int, float] = {}
        self._by_id: dict[str, NodeWindow | LaneWindow] = {}
        self._by_holder: dict[str, set[str]] = {}
        self._holder_nodes: dict[str, dict[int, int]] = {}
        self._safe_cache: dict[int, SafeIntervals] = {}
        self._endless: dict[str, NodeWindow] = {}  # node windows with no end, by id
        #: How often the windows of each node / lane changed: a reader that remembers
        #: what it saw there can tell it is still so (the dispatcher's release memo).
        self.node_version: dict[int, int] = {}
        self.lane_version: dict[int, int] = {}
        self._next_id = 1
        #: The same windows as flat arrays for the compiled engine (None: not built).
        self.native = WindowArrays(clearance) if native_built() else None
        #: While a change is tracked (`track`): how to take back each step of it.
        self._undo: list[_Step] | None = None

    # -- adding and removing ---------------------------------------------------------------
    def next_id(self) -> str:
        self._next_id += 1
        return f"r-{self._next_id - 1}"

    def export(self) -> tuple[list[NodeWindow | LaneWindow], int]:
        """Copies of every window, in the order they were (last) added, and the next id
        number: `restored` builds the same table from them."""
        return [replace(w) for w in self._by_id.values()], self._next_id

    @classmethod
    def restored(cls, clearance: float, windows: Iterable[NodeWindow | LaneWindow],
                 next_id: int) -> ReservationTable:
        table = cls(clearance)
        for window in windows:  # each keeps its place in the passing order (`order`)
            table.add(window)
        table._next_id = next_id
        return table

    # -- taking a change back ----------------------------------------------------------------
    def track(self) -> int:
        """Log every change from now on (`undo` takes them back; `untrack` forgets them);
        returns the next id number, for `undo`."""
        self._undo = []
        return self._next_id

    def untrack(self) -> None:
        self._undo = None

    def undo(self, next_id: int) -> None:
        """Take back every change since `track`, last first: the same windows with the
        same fields and places in their orders, and the same next id."""
        steps, self._undo = self._undo or [], None
        for kind, what in reversed(steps):
            if kind == "added":
                assert isinstance(what, str)
                self.remove(what)
            elif kind == "removed":
                assert isinstance(what, (NodeWindow, LaneWindow))
                self.add(what)  # keeps its order
            else:
                assert isinstance(what, list)
                for window_id, order in reversed(what):
                    self._by_id[window_id].order = order
        self._next_id = next_id

    def _place(self, bucket: Bucket, window: NodeWindow | LaneWindow) -> None:
        log: Renumbered = []
        _place(bucket, window, log)
        if log and self._undo is not None:
            self._undo.append(("orders", log))

    def add(self, window: NodeWindow | LaneWindow) -> None:
        # Every commit adds a route's windows one by one: no container is made unless it
        # is missing (setdefault would build one per call).
        if self._undo is not None:
            self._undo.append(("added", window.id))
        self._by_id[window.id] = window
        ids = self._by_holder.get(window.holder)
        if ids is None:
            ids = self._by_holder[window.holder] = set()
        ids.add(window.id)
        if isinstance(window, NodeWindow):
            node = window.node
            self.node_version[node] = self.node_version.get(node, 0) + 1
            bucket = self._nodes.get(node)
            if bucket is None:
                bucket = self._nodes[node] = []
            if window.order is None:
                self._place(bucket, window)
            _insert(bucket, window)
            counts = self._holder_nodes.get(window.holder)
            if counts is None:
                counts = self._holder_nodes[window.holder] = {}
            counts[node] = counts.get(node, 0) + 1
            self._safe_cache.pop(node, None)
            if window.hi == INF:
                self._endless[window.id] = window
            if self.native is not None:
                self.native.add_node(window)
        else:
            lane = window.lane
            self.lane_version[lane] = self.lane_version.get(lane, 0) + 1
            lanes = self._lanes.get(lane)
            if lanes is None:
                lanes = self._lanes[lane] = []
            if window.order is None:
                self._place(lanes, window)
            _insert(lanes, window)
            longest = self._lane_longest.get(lane, 0.0)
            self._lane_longest[lane] = max(longest, window.end - window.start)
            if self.native is not None:
                self.native.add_lane(window)

    def order_after(self, node: int, after: float) -> float:
        """A place in the node's passing order just after `after` (an order number, or
        −∞: first) and before the next window's: for a window that does not go where its
        start falls (a closure part goes after what it waits for)."""
        bucket = self._nodes.get(node, ())
        orders = sorted(_order_key(w) for w in bucket)
        following = [o for o in orders if o > after]
        hi = following[0] if following else INF
        order = _between(after, hi)
        if order is None:  # no float left between them
            log: Renumbered = []
            _renumber(bucket, log)
            if self._undo is not None:
                self._undo.append(("orders", log))
            return self.order_after(node, float(sum(o <= after for o in orders)) - 1.0)
        return order

    def remove(self, window_id: str) -> NodeWindow | LaneWindow:
        window = self._by_id.pop(window_id)
        if self._undo is not None:  # a copy: `update` changes the object itself
            self._undo.append(("removed", replace(window)))
        self._endless.pop(window_id, None)
        if self.native is not None:
            self.native.remove(window_id)
        ids = self._by_holder[window.holder]
        ids.discard(window_id)
        if not ids:
            del self._by_holder[window.holder]
        if isinstance(window, NodeWindow):
            self.node_version[window.node] += 1
            bucket = self._nodes[window.node]
            _take_out(bucket, window)
            if not bucket:
                del self._nodes[window.node]
            counts = self._holder_nodes[window.holder]
            counts[window.node] -= 1
            if not counts[window.node]:
                del counts[window.node]
                if not counts:
                    del self._holder_nodes[window.holder]
            self._safe_cache.pop(window.node, None)
        else:
            self.lane_version[window.lane] += 1
            lane_bucket = self._lanes[window.lane]
            _take_out(lane_bucket, window)
            if not lane_bucket:
                del self._lanes[window.lane]
                del self._lane_longest[window.lane]
        return window

    def set_end(self, window_id: str, end: float) -> None:
        """Shorten (or lengthen) a node window in place, e.g. a parking window that a new
        route replaces from its start on."""
        self.update(window_id, end=end)

    def update(self, window_id: str, **fields: object) -> None:
        """Change a window's times or flags in place (same id): re-timing, release."""
        window = self._by_id[window_id]
        self.remove(window_id)
        for name, value in fields.items():
            setattr(window, name, value)
        self.add(window)

    def release_holder(self, holder: str) -> list[NodeWindow | LaneWindow]:
        return [self.remove(i) for i in sorted(self._by_holder.get(holder, ()))]

    def prune(self, before: float) -> int:
        """Drop every window that ended before `before`: keeps a long-running table small."""
        old = [w.id for w in self._by_id.values() if w.end < before - TIME_EPS]
        for window_id in old:
            self.remove(window_id)
        return len(old)

    # -- queries -----------------------------------------------------------------------------
    def get(self, window_id: str) -> NodeWindow | LaneWindow | None:
        return self._by_id.get(window_id)

    def __len__(self) -> int:
        return len(self._by_id)

    def endless_windows(self) -> Iterable[NodeWindow]:
        """The node windows with no end (parked, idle, open holds), in no order."""
        return self._endless.values()

    def holder_windows(self, holder: str) -> list[NodeWindow | LaneWindow]:
        return [self._by_id[i] for i in self._by_holder.get(holder, ())]

    def holds_node(self, holder: str, node: int) -> bool:
        return node in self._holder_nodes.get(holder, ())

    def node_windows(
        self,
        node: int | None = None,
        holder: str | None = None,
        start: float | None = None,
        end: float | None = None,
    ) -> Iterator[NodeWindow]:
        """Node windows filtered by node, holder and overlap with [start, end]."""
        lo = -INF if start is None else start
        hi = INF if end is None else end
        if holder is not None:
            found: Iterable[NodeWindow] = (
                w for i in self._by_holder.get(holder, ())
                if isinstance(w := self._by_id[i], NodeWindow)
            )
        elif node is not None:
            found = iter(self._nodes.get(node, ()))
        else:
            found = (w for bucket in self._nodes.values() for w in bucket)
        for w in found:
            if node is not None and w.node != node:
                continue
            if (start is None and end is None) or _overlaps_closed(w.start, w.end, lo, hi):
                yield w

    def lane_windows(self, holder: str | None = None) -> Iterator[LaneWindow]:
        if holder is not None:
            for i in self._by_holder.get(holder, ()):
                if isinstance(w := self._by_id[i], LaneWindow):
                    yield w
        else:
            for bucket in self._lanes.values():
                yield from bucket

    def node_blockers(
        self, node: int, start: float, end: float, exclude: str | None = None
    ) -> list[NodeWindow]:
        """Windows of other holders at `node` that overlap [start, end] (open, §4)."""
        return [
            w
            for w in self._nodes.get(node, ())
            if w.holder != exclude and overlaps(w.lo, w.hi, start, end)
        ]

    def lane_blockers(
        self, lane: int, start: float, end: float, exclude: str | None = None
    ) -> Iterator[LaneWindow]:
        """Lane windows of other holders whose span may touch [start, end]."""
        return self.lane_windows_from(lane, start, exclude, end + TIME_EPS)

    def lane_windows_from(
        self, lane: int, start: float, exclude: str | None = None,
        starting_by: float | None = None,
    ) -> Iterator[LaneWindow]:
        """Lane windows of other holders that end after `start` (and start no later than
        `starting_by`, if given), by their start."""
        bucket = self._lanes.get(lane)
        if bucket is None:
            return
        # No window is longer than the lane's longest: none starting before this ends late.
        earliest = start - self._lane_longest[lane] - TIME_EPS
        for i in range(bisect_left(bucket, earliest, key=_start_key), len(bucket)):
            w = bucket[i]
            if starting_by is not None and w.start > starting_by:
                break
            if w.holder != exclude and w.end > start - TIME_EPS:
                yield w

    def has_lane_windows(self, lane: int) -> bool:
        return lane in self._lanes

    def has_node_windows(self, node: int) -> bool:
        return node in self._nodes

    def safe_intervals(self, node: int, exclude: str | None = None) -> SafeIntervals:
        """Presence intervals at `node` for a vehicle that is not `exclude`'s own windows."""
        if node not in self._nodes:
            return FREE
        own = exclude is not None and self.holds_node(exclude, node)
        if not own:
            cached = self._safe_cache.get(node)
            if cached is not None:
                return cached
        blocked = sorted(
            (w.lo, w.hi) for w in self._nodes[node] if not own or w.holder != exclude
        )
        intervals = free_intervals(blocked, self.clearance)
        if not own:
            self._safe_cache[node] = intervals
        return intervals


def _overlaps_closed(s1: float, e1: float, s2: float, e2: float) -> bool:
    # Query filters select windows that overlap or touch the asked span.
    return s1 <= e2 and s2 <= e1
