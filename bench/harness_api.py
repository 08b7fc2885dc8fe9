"""What both lifelong harnesses (lifelong.py, league.py) say to the service over HTTP: a
counting client, the kind of a refusal, the robot's copy of its route."""

from __future__ import annotations

import re
import time
from collections import Counter
from typing import Any

import httpx

__all__ = ["Api", "refusal_kind", "route_copy"]


class Api:
    """One keep-alive httpx client (or one given: FastAPI's TestClient is one); counts
    every request by operation and status."""

    def __init__(self, url: str | None = None, http: httpx.Client | None = None) -> None:
        if http is None:
            if url is None:
                raise ValueError("give a url or an httpx.Client")
            http = httpx.Client(base_url=url, timeout=120.0)
            self.owned = True
        else:
            self.owned = False
        self.http = http
        self.counts: Counter[str] = Counter()
        self.op_seconds: dict[str, float] = {}
        self.seconds = 0.0
        self.errors: list[str] = []

    def call(self, method: str, path: str, op: str, body: Any = None) -> httpx.Response:
        t = time.perf_counter()
        r = self.http.request(method, path, json=body)
        dt = time.perf_counter() - t
        self.seconds += dt
        self.counts[f"{op} {r.status_code}"] += 1
        key = f"{op} {r.status_code}"
        self.op_seconds[key] = self.op_seconds.get(key, 0.0) + dt
        return r

    def unexpected(self, op: str, r: httpx.Response) -> None:
        if len(self.errors) < 20:
            self.errors.append(f"{op}: {r.status_code} {r.text[:300]}")

    def close(self) -> None:
        if self.owned:
            self.http.close()


def refusal_kind(detail: str) -> str:
    """A refusal's detail with its numbers and quoted names taken out, to count kinds."""
    return re.sub(r"'[^']*'|-?\d+(\.\d+)?", "…", detail)[:160]


def route_copy(route: dict[str, Any]) -> dict[str, Any]:
    """The fields of a route resource a robot drives by."""
    return {k: route.get(k) for k in ("start_time", "goal", "steps", "released_until",
                                      "waiting_for", "blocked")}
