"""The typed client's way to several instances (app/client.py): a list of base URLs, the
`307` of a follower followed to the leader, and a write whose answer did not come (the
connection was lost, or `503`: no leader yet, a leader that lost its database) sent again
— to the next URL — with the same `Idempotency-Key`, so it is done exactly once however
often it is sent.

The policy is plain code without I/O (`Attempts`), used by the sync and the async client
alike: each asks it where to send next and tells it what came back.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field

import httpx

__all__ = ["WRITES", "Attempts", "Targets", "split_urls"]

WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})
#: 503s that another try (or instance) may answer; an exhausted planning budget would
#: only be exhausted again.
_FINAL_503 = ("/problems/planning-budget-exceeded",)
_MAX_REDIRECTS = 5
#: The longest wait between tries, whatever Retry-After says: a takeover takes seconds.
_MAX_PAUSE_S = 1.0


def split_urls(base_url: str | Sequence[str]) -> list[str]:
    urls = base_url.split(",") if isinstance(base_url, str) else list(base_url)
    found = [u.strip().rstrip("/") for u in urls if u.strip()]
    if not found:
        raise ValueError("give at least one base URL")
    return found


@dataclass
class Targets:
    """The instances a client knows, and the one it sends to now (the last that
    answered, so a client sticks to the leader once it found it)."""

    urls: list[str]
    current: int = 0

    def base(self) -> str:
        return self.urls[self.current]

    def next(self) -> None:
        self.current = (self.current + 1) % len(self.urls)

    def found(self, url: str) -> None:
        """A redirect named `url`: use its instance from now on if it is one we know."""
        origin = str(httpx.URL(url).copy_with(path="/", query=None, fragment=None)
                     ).rstrip("/")
        if origin in self.urls:
            self.current = self.urls.index(origin)


@dataclass
class Attempts:
    """One call's tries: where to send (`url`), and after an answer or a lost connection
    whether to try again (`again`, with the pause before it)."""

    targets: Targets
    method: str
    path: str
    retry_for: float
    started: float = field(default_factory=time.monotonic)
    redirect: str | None = None
    redirects: int = 0
    #: The key every try of a write carries (one per call).
    key: str = field(default_factory=lambda: str(uuid.uuid4()))

    def headers(self, given: dict[str, str] | None = None) -> dict[str, str]:
        out = dict(given or {})
        if self.method in WRITES:
            out.setdefault("Idempotency-Key", self.key)
        return out

    def url(self) -> str:
        return self.redirect or self.targets.base() + self.path

    def with_params(self) -> bool:
        """A redirect's Location already carries the query."""
        return self.redirect is None

    def _in_time(self) -> bool:
        return time.monotonic() - self.started < self.retry_for

    def lost(self) -> float | None:
        """The connection failed: the pause before the next instance, or None (give up)."""
        self.redirect = None
        if not self._in_time():
            return None
        self.targets.next()
        return 0.1

    def answered(self, response: httpx.Response) -> float | None:
        """The pause before another try, or None: `response` is the answer."""
        if response.status_code == 307 and "location" in response.headers \
                and self.redirects < _MAX_REDIRECTS:
            self.redirects += 1
            self.redirect = response.headers["location"]
            self.targets.found(self.redirect)
            return 0.0
        if response.status_code == 503 and self._in_time() and not any(
                kind in response.text for kind in _FINAL_503):
            self.redirect = None
            self.targets.next()
            try:
                pause = float(response.headers.get("retry-after", "1"))
            except ValueError:
                pause = 1.0
            return min(max(pause, 0.05), _MAX_PAUSE_S)
        if self.redirect is not None:
            self.targets.found(self.redirect)
        return None
