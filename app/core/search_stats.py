"""Search statistics and the planning budget, as search hooks (never code in the loop)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from app.core.errors import PlanningBudgetExceeded

__all__ = ["PlanningBudget", "SearchStats"]


@dataclass(frozen=True, slots=True)
class PlanningBudget:
    """A search that pops more states, or runs longer, than this gives up."""

    max_expansions: int = 200_000
    max_seconds: float = 5.0


class SearchStats:
    """The search hooks of one planning request: they count expanded states (and how many
    were reopened), advanced cursors and generated entries, and end the search when the
    budget is spent (every entry taken from the open list counts against it)."""

    def __init__(
        self, budget: PlanningBudget, probe: Callable[[], None] | None = None,
        probe_after: int = 3000,
    ) -> None:
        self.budget = budget
        # A check that may end a long search early (it raises), run once after
        # `probe_after` pops: cheap searches never pay for it.
        self.probe = probe
        self.probe_after = probe_after
        self.started = time.perf_counter()
        self.expanded = 0
        self.advanced = 0
        self.generated = 0
        self.reopened = 0

    @property
    def popped(self) -> int:
        return self.expanded + self.advanced

    def elapsed_ms(self) -> float:
        return (time.perf_counter() - self.started) * 1000.0

    def on_expand(self, key: object, g: float, reopened: bool) -> None:
        self.expanded += 1
        self.reopened += reopened
        self._spend()

    def on_advance(self, key: object, g: float) -> None:
        self.advanced += 1
        self._spend()

    def on_generate(self, key: object, g: float) -> None:
        self.generated += 1

    def _spend(self) -> None:
        popped = self.expanded + self.advanced
        if popped == self.probe_after and self.probe is not None:
            self.probe()
        if popped > self.budget.max_expansions or (
            popped % 256 == 0 and self.elapsed_ms() > 1000 * self.budget.max_seconds
        ):
            elapsed = self.elapsed_ms()
            raise PlanningBudgetExceeded(
                f"the search gave up after expanding {popped} states in {elapsed:.0f} ms "
                f"(budget: {self.budget.max_expansions} states, {self.budget.max_seconds} s); "
                "nothing was committed: try a later start time or another goal",
                popped,
                elapsed,
            )
