"""Types of the compiled planning engine (native/bindings.cpp), which native_search.py and
native_arrays.py call."""

import numpy as np
import numpy.typing as npt
from typing_extensions import Buffer

class WindowTable:
    def __init__(self, clearance: float) -> None: ...
    def add_node(self, node: int, lo: float, hi: float, holder: int) -> None: ...
    def remove_node(self, node: int, lo: float, hi: float, holder: int) -> bool: ...
    def add_lane(self, lane: int, start: float, end: float, direction: int,
                 holder: int) -> None: ...
    def remove_lane(self, lane: int, start: float, end: float, direction: int,
                    holder: int) -> bool: ...
    def clear(self) -> None: ...
    @property
    def clearance(self) -> float: ...
    @property
    def node_window_count(self) -> int: ...
    @property
    def lane_window_count(self) -> int: ...
    def safe_intervals(self, node: int, exclude: int) -> tuple[list[float], list[float]]: ...
    def first_conflict(self, nodes: Buffer, starts: Buffer, ends: Buffer, lanes: Buffer,
                       lane_starts: Buffer, lane_ends: Buffer, directions: Buffer,
                       exclude: int) -> int: ...

class MapArrays:
    def __init__(
        self,
        tail: npt.NDArray[np.int32], head: npt.NDArray[np.int32],
        lane: npt.NDArray[np.int32], direction: npt.NDArray[np.int32],
        heading: npt.NDArray[np.float64],
        out_off: npt.NDArray[np.int32], out_arcs: npt.NDArray[np.int32],
        in_off: npt.NDArray[np.int32], in_arcs: npt.NDArray[np.int32],
        straight_off: npt.NDArray[np.int32], straight: npt.NDArray[np.int32],
        t_ss: npt.NDArray[np.float64], t_sg: npt.NDArray[np.float64],
        t_gs: npt.NDArray[np.float64], t_gg: npt.NDArray[np.float64],
        rotation_time: float,
    ) -> None: ...
    @property
    def node_count(self) -> int: ...
    @property
    def arc_count(self) -> int: ...

#: (node, atime, dtime or NaN, tnode, heading_in or NaN, heading_out or NaN, arc_in or -1)
StepTuple = tuple[int, float, float, bool, float, float, int]

def search(
    map: MapArrays, table: WindowTable, stop: Buffer, passing: Buffer, departure: Buffer,
    nodes: Buffer, counts: Buffer, start: int, goal: int, start_time: float,
    start_heading: float, start_latest: float, agv: int, max_pops: int,
    max_seconds: float, tie_budget: int,
) -> tuple[int, list[StepTuple], int, int, int, int]:
    """(status: 0 found, 1 no path, 2 budget spent; steps; popped, expanded, generated,
    reopened), searched with the GIL released."""

def exact_tables(map: MapArrays, target: int) -> tuple[bytes, bytes, bytes, bytes]:
    """The exact heuristic's stop, passing, departure (float64) and counts (uint16) to
    `target`, as raw arrays; computed with the GIL released."""

def turn_angle(heading_from: float, heading_to: float) -> float: ...
