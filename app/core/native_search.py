"""The glue of the compiled SIPP search (native/, module app.core._engine): what the
planner calls for `sipp` when its request's engine is `native` (engine.PlanningEngine;
the other, `python`, is app/core/sipp.py over search.astar, the reference).

A native request hands over arrays only: the map's and the profile's arc times (built once
per map and profile, below), the heuristic table's typed arrays as they are, and the
reservation table's flat copy (native_arrays.WindowArrays); the search runs with the GIL
released and returns the route's steps and its statistics.

The engine reads the reservation table's arrays in place while it searches, under a
shared lock of the arrays' own (native/table.hpp) that every change takes exclusively:
so the fleet can run the search outside its own lock (fleet.Fleet.plan) — reads and other
searches go on meanwhile, changes wait for it — and commits only if nothing changed.
"""

from __future__ import annotations

import math
import time
from array import array
from collections.abc import Sequence
from typing import Any

try:
    from app.core import _engine
except ImportError:  # not built: the Python engine only
    _engine = None  # type: ignore[assignment]
from app.core.environment import PlanRequest
from app.core.errors import PlanningBudgetExceeded
from app.core.heuristics import CoordinateTable, ExactTable, HeuristicTable
from app.core.native_arrays import map_arrays
from app.core.route import Step
from app.core.search import NoPath
from app.core.search_stats import SearchStats

__all__ = ["search"]

_TIE_BUDGET = 2000  # search.astar's default
_NO_COUNTS = array("H")
_NO_VALUES = array("d")
_NAN = math.nan


def _buffer(values: Sequence[float] | Sequence[int], code: str) -> array[Any]:
    if isinstance(values, array) and values.typecode == code:
        return values
    return array(code, values)


# -- one request ------------------------------------------------------------------------
def search(request: PlanRequest, h: HeuristicTable, start_latest: float,
           counter: SearchStats) -> list[Step]:
    """The route's steps, as SippEnvironment.steps gives them for astar's path. Raises
    NoPath, or PlanningBudgetExceeded (after the counter's probe, as a long Python search
    would have run it); the counter gets the search's statistics."""
    assert _engine is not None
    native = request.table.native
    assert native is not None, "the reservation table has no native arrays"
    exact = h if isinstance(h, ExactTable) else None
    nodes = h.nodes if isinstance(h, CoordinateTable) else _NO_VALUES
    budget = counter.budget
    heading = request.start_heading
    status, steps, popped, expanded, generated, reopened = _engine.search(
        map_arrays(request.map, request.profile, request.lane_class), native.native,
        _buffer(h.stop, "d"), _buffer(h.passing, "d"),
        _NO_VALUES if exact is None else _buffer(exact.departure, "d"),
        _buffer(nodes, "d"), _NO_COUNTS if exact is None else exact.stop_turns.flat,
        request.start, request.goal, request.start_time,
        _NAN if heading is None else heading,
        start_latest, native.holder_index(request.agv_id),
        budget.max_expansions,
        budget.max_seconds - (time.perf_counter() - counter.started), _TIE_BUDGET,
    )
    # Run cursors are advanced, the rest expanded (as search.astar's hooks count them).
    counter.expanded, counter.advanced = expanded, popped - expanded
    counter.generated, counter.reopened = generated, reopened
    if status != 0 and popped >= counter.probe_after and counter.probe is not None:
        counter.probe()  # may end it as NoRoute: the goal is walled off for good
    if status == 2:
        elapsed = counter.elapsed_ms()
        raise PlanningBudgetExceeded(
            f"the search gave up after expanding {popped} states in {elapsed:.0f} ms "
            f"(budget: {budget.max_expansions} states, {budget.max_seconds} s); "
            "nothing was committed: try a later start time or another goal",
            popped,
            elapsed,
        )
    if status == 1:
        raise NoPath
    return [Step(node, atime, None if dtime != dtime else dtime, tnode,
                 None if h_in != h_in else h_in, None if h_out != h_out else h_out,
                 None if arc_in < 0 else arc_in)
            for node, atime, dtime, tnode, h_in, h_out, arc_in in steps]
