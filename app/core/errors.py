"""Errors raised by the planner core.

The API layer maps each one to an HTTP problem type; the core never knows about HTTP.

    CoreError
    ├── InvalidMap            the map description is inconsistent (names the problem)
    ├── InvalidProfile        the vehicle profile breaks a rule of the model (says what works)
    ├── InvalidRequest        a request names something that does not exist or is not allowed
    │   └── UnknownNode       a node id that is not on the map
    ├── NotFound              no such AGV, route or reservation
    ├── Conflict              the request collides with what is already held
    │   ├── NoRoute           no conflict-free route exists (nothing committed)
    │   ├── RouteRejected     a planned route failed validation (the `paper` algorithm)
    │   ├── AgvBound          the AGV is bound elsewhere (its route or idle node)
    │   └── ClosureRefused    a closure's affected routes cannot all be re-planned
    ├── LimitReached          a configured limit (maps, AGVs) is reached
    └── PlanningBudgetExceeded  the search ran out of its budget (nothing committed)
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

__all__ = [
    "AgvBound",
    "ClosureRefused",
    "Conflict",
    "CoreError",
    "InvalidMap",
    "InvalidProfile",
    "InvalidRequest",
    "LimitReached",
    "NoRoute",
    "NotFound",
    "PlanningBudgetExceeded",
    "RouteRejected",
    "UnknownNode",
    "format_span",
]


class CoreError(Exception):
    """Base class of every error the core raises on purpose. `detail` says what is wrong
    in the domain's words; `remedy` names what the client can do about it (a key such as
    "remove-map"), which the API layer turns into advice in its own terms (an HTTP
    method and path)."""

    def __init__(self, detail: str, remedy: str | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.remedy = remedy


class InvalidMap(CoreError):
    """The map description is inconsistent: dangling arc, duplicate node, bad length ..."""


class InvalidProfile(CoreError):
    """The vehicle profile breaks a rule of the model (§2)."""


class InvalidRequest(CoreError):
    """A request that cannot be carried out as asked (bad node, bad heading, bad time)."""


class UnknownNode(InvalidRequest):
    """A node id that the map does not have."""


class NotFound(CoreError):
    """No such AGV, route or reservation."""


class Conflict(CoreError):
    """The request collides with what is already held."""


class NoRoute(Conflict):
    """No conflict-free route exists against the windows already held."""


class RouteRejected(Conflict):
    """A planned route would conflict with a held window: refused before commit."""


class AgvBound(Conflict):
    """The AGV is bound to a node (its route's goal or its idle node) and cannot start elsewhere."""


class ClosureRefused(Conflict):
    """A closure with `replan`: some affected routes cannot be re-planned around it
    (`agv_ids`); nothing changed."""

    def __init__(self, detail: str, agv_ids: list[str]) -> None:
        super().__init__(detail)
        self.agv_ids = agv_ids


class LimitReached(CoreError):
    """A configured limit (number of maps, AGVs) is reached."""


class PlanningBudgetExceeded(CoreError):
    """The search expanded more states, or ran longer, than its budget allows."""

    def __init__(self, detail: str, expanded: int, elapsed_ms: float) -> None:
        super().__init__(detail)
        self.expanded = expanded
        self.elapsed_ms = elapsed_ms


#: Times above this are Unix seconds (a bridge-driven map's clock), not seconds from 0.
UNIX_TIMES = 1e8


def format_time(at: float) -> str:
    """A point in time for a message a person reads: "12.5 s" on a map whose clock starts
    at 0, the clock time in UTC on one that keeps Unix seconds ("23:40:05.276 UTC", not
    "1.79807e+09 s")."""
    if math.isfinite(at) and abs(at) > UNIX_TIMES:
        stamp = datetime.fromtimestamp(at, UTC)
        return stamp.strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"
    return f"{at:.6g} s"


def format_span(start: float, end: float) -> str:
    """A window's times for a message: "[12.5, 30] s", with −∞ (always) and ∞ (no end);
    Unix times as clock times."""
    if any(math.isfinite(t) and abs(t) > UNIX_TIMES for t in (start, end)):
        lo = "always" if start == -math.inf else format_time(start)
        hi = "no end" if end == math.inf else format_time(end)
        return f"[{lo}, {hi}]"
    lo = "−∞" if start == -math.inf else f"{start:.6g}"
    hi = "∞" if end == math.inf else f"{end:.6g}"
    return f"[{lo}, {hi}] s"
