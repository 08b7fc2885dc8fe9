"""Planning never blocks the event loop, and planning on one map never holds up another:
while a (deliberately slow) search runs on one map under that map's lock, /healthz and a
route request on another map answer at once, and a request on the same map waits."""

from __future__ import annotations

import threading
import time
from typing import Any

import httpx

from app.core import Fleet
from tests.support.apps import make_app, threaded_server


def test_a_slow_search_holds_only_its_own_map() -> None:
    app = make_app()
    registry = app.state.agv.registry
    with threaded_server(app) as url:
        httpx.post(f"{url}/v1/maps", json={"id": "other", "grid": {"rows": 8, "cols": 8}})
        slow: Fleet = registry.get("paper-8x8")
        original = slow.plan
        started = threading.Event()
        done: dict[str, float] = {}

        def slow_plan(*args: Any, **kwargs: Any) -> Any:
            # The search runs under the map's (private) lock, as the core's does.
            with slow._lock:
                started.set()
                time.sleep(2.0)
                route = original(*args, **kwargs)
                done["search"] = time.monotonic()
                return route

        slow.plan = slow_plan  # type: ignore[method-assign]
        body = {"agv_id": "S", "start": 1, "goal": 8, "start_time": 0.0}

        def request_slow() -> None:
            r = httpx.post(f"{url}/v1/maps/paper-8x8/routes", json=body, timeout=30)
            assert r.status_code == 201
            done["slow"] = time.monotonic()

        worker = threading.Thread(target=request_slow)
        worker.start()
        assert started.wait(10)
        t0 = time.monotonic()
        assert httpx.get(f"{url}/healthz", timeout=10).status_code == 200
        other = httpx.post(f"{url}/v1/maps/other/routes", json={**body, "agv_id": "O"},
                           timeout=10)
        assert other.status_code == 201
        assert httpx.get(f"{url}/v1/maps/other/reservations", timeout=10).status_code == 200
        elapsed = time.monotonic() - t0
        assert "search" not in done, "the slow search ended early: the test proves nothing"
        assert elapsed < 1.5, elapsed
        # The same map's table waits for the search (one map, one lock).
        same = httpx.get(f"{url}/v1/maps/paper-8x8/routes", timeout=30)
        assert same.status_code == 200 and time.monotonic() >= done["search"]
        assert [r["agv_id"] for r in same.json()["items"]] == ["S"]
        worker.join(10)
