"""The reservation table's windows as the compiled engine reads them: flat sorted arrays
per node (lo, hi, holder) and per lane (start, end, direction, holder), owned by the
extension and kept in step by `ReservationTable.add` / `remove` (every change of a window
goes through those two), so a request hands the engine its table as it is, with nothing
rebuilt. Holders are numbered here, once each, for the engine's int comparisons.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

try:
    from app.core import _engine
except ImportError:  # not built (a source tree without `pip install`): Python engine only
    _engine = None  # type: ignore[assignment]

if TYPE_CHECKING:
    from app.core.reservations import LaneWindow, NodeWindow

__all__ = ["WindowArrays", "native_built"]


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

    def remove(self, window_id: str) -> None:
        is_node, index, lo, hi, direction, holder = self._added.pop(window_id)
        if is_node:
            found = self.native.remove_node(index, lo, hi, holder)
        else:
            found = self.native.remove_lane(index, lo, hi, direction, holder)
        assert found, f"window {window_id} was not in the engine's table"
