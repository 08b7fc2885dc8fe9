"""The planning engine: which search plans the default `sipp` algorithm, as a value.

Two engines plan `sipp`, with the same routes: `native`, the compiled search of
native/sipp.cpp (native_search.py is its glue; the default where it is built), and
`python`, app/core/sipp.py over search.astar, the reference the tests hold the native one
to. An engine is chosen where the service is assembled — `MapRegistry(engine=…)`, from
the setting `AGV_PLANNING_ENGINE=native|python` — and handed down: the registry gives it
to each map's `Fleet`, the fleet puts it in every `PlanRequest`, and the planner and the
heuristic cache read it there. Nothing in the core holds a process-wide choice, so two
registries (or two fleets) with different engines run side by side in one process, which
is how the tests compare them.

An engine is a frozen value: what planning needs to know from it is derived from its name.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.core.native_arrays import native_built

__all__ = ["ENGINES", "PlanningEngine", "native_built"]

#: The engines' names, the values `AGV_PLANNING_ENGINE` takes.
ENGINES = ("native", "python")


@dataclass(frozen=True, slots=True)
class PlanningEngine:
    """One of ENGINES (`native` only where the extension is built: ValueError else)."""

    name: str

    def __post_init__(self) -> None:
        if self.name not in ENGINES:
            raise ValueError(f"the planning engine must be one of {', '.join(ENGINES)}, "
                             f"got {self.name!r}")
        if self.name == "native" and not native_built():
            raise ValueError("the native planning engine is not built (pip install the "
                             "package)")

    @classmethod
    def native(cls) -> PlanningEngine:
        return cls("native")

    @classmethod
    def python(cls) -> PlanningEngine:
        return cls("python")

    @classmethod
    def default(cls) -> PlanningEngine:
        """The compiled engine where it is built, else the Python one."""
        return cls("native" if native_built() else "python")

    @classmethod
    def named(cls, name: str | None) -> PlanningEngine:
        """The engine a setting names (None or empty: the default)."""
        return cls(name.strip().lower()) if name and name.strip() else cls.default()

    @property
    def native_search(self) -> bool:
        """Whether `sipp` runs the compiled search (native_search.search), and a
        planned route's windows pass the compiled conflict check before the Python one."""
        return self.name == "native"

    @property
    def native_heuristics(self) -> bool:
        """Whether the exact heuristic's tables come from the compiled Dijkstra rather
        than scipy's (the same tables), and a map's arc arrays are built at registration."""
        return self.name == "native"

    @property
    def plans_outside_lock(self) -> bool:
        """Whether a fleet may run the search outside its lock: the compiled search reads
        the table's window arrays under their own lock (native/table.hpp), so they cannot
        change under it; the Python search reads the table's objects, and plans under the
        fleet's lock."""
        return self.native_search

    def __str__(self) -> str:
        return self.name
