"""Which engine plans `sipp`: `native` (the compiled one, the default once built) or
`python` (the reference). A leaf: the modules that ask (planner, fleet, heuristics) import
it without importing the engine's glue (engine.py), which imports them.

`AGV_PLANNING_ENGINE=native|python` picks one at start, `set_engine` or `use` in code; the
choice is the process's (the engine a service runs is one of its settings).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from app.core.native_arrays import native_built

__all__ = ["ENGINES", "selected", "set_engine", "use"]

ENGINES = ("native", "python")


def _from_environment() -> str:
    name = os.environ.get("AGV_PLANNING_ENGINE", "").strip().lower()
    if not name:
        return "native" if native_built() else "python"
    if name not in ENGINES:
        raise ValueError(f"AGV_PLANNING_ENGINE must be one of {', '.join(ENGINES)}, "
                         f"got {name!r}")
    return name


_selected = _from_environment()


def selected() -> str:
    """The engine `plan_route` runs for `sipp`: native only where it is built."""
    return _selected if native_built() else "python"


def set_engine(name: str) -> None:
    global _selected
    if name not in ENGINES:
        raise ValueError(f"the planning engine must be one of {', '.join(ENGINES)}")
    if name == "native" and not native_built():
        raise ValueError("the native planning engine is not built (pip install the package)")
    _selected = name


@contextmanager
def use(name: str) -> Iterator[None]:
    """Run the block with another engine (tests and benchmarks; not thread-local)."""
    before = _selected
    set_engine(name)
    try:
        yield
    finally:
        set_engine(before)
