"""The events stream (api-contract.md, Events) against a real uvicorn, read with httpx.

Events arrive in order with increasing ids; a client that reconnects with `Last-Event-ID`
gets every event it missed from the last 1,000 kept per map, and one `reset` event when
its id is older than that.
"""

from __future__ import annotations

import itertools
import json
import queue
import threading
import time
import uuid
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.support.serving import ServiceProcess

ROOT = Path(__file__).resolve().parents[2]
KEPT = 1000  # events kept per map (the contract's "last 1,000")


# -- a real server ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def base_url() -> Iterator[str]:
    with ServiceProcess() as service:
        yield service.wait()


@pytest.fixture
def api(base_url: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=base_url, timeout=10) as client:
        yield client


@pytest.fixture
def map_id(api: httpx.Client) -> Iterator[str]:
    """A fresh 6×6 grid of its own, so each test sees only its own events."""
    mid = f"sse-{uuid.uuid4().hex[:8]}"
    r = api.post("/v1/maps", json={"id": mid, "grid": {"rows": 6, "cols": 6}})
    assert r.status_code == 201, r.text
    yield mid
    api.delete(f"/v1/maps/{mid}")


# -- an SSE client ------------------------------------------------------------------------------
class EventStream:
    """Reads `text/event-stream` in a thread and parses it as the HTML spec says."""

    def __init__(self, url: str, last_event_id: int | None = None) -> None:
        headers = {"Accept": "text/event-stream"}
        if last_event_id is not None:
            headers["Last-Event-ID"] = str(last_event_id)
        self._events: queue.Queue[dict[str, Any] | BaseException] = queue.Queue()
        self._client = httpx.Client(timeout=httpx.Timeout(10, read=None))
        self._response: httpx.Response | None = None
        self.status: int | None = None
        self.content_type = ""
        self._open = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(url, headers), daemon=True)
        self._thread.start()
        if not self._open.wait(10):
            raise AssertionError(f"the events stream {url} did not answer within 10 s")
        assert self.status == 200, f"GET {url} answered {self.status}"
        # The response head is out; give the server a moment to subscribe before anything
        # happens that the test expects to see (the stream only promises *new* events).
        time.sleep(0.3)

    def _run(self, url: str, headers: dict[str, str]) -> None:
        try:
            with self._client.stream("GET", url, headers=headers) as r:
                self._response = r
                self.status = r.status_code
                self.content_type = r.headers.get("content-type", "")
                self._open.set()
                event: dict[str, Any] = {}
                data: list[str] = []
                for line in r.iter_lines():
                    if line == "":
                        if data:
                            event["data"] = "\n".join(data)
                            self._events.put(event)
                        event, data = {}, []
                        continue
                    if line.startswith(":"):
                        continue
                    name, _, value = line.partition(":")
                    value = value[1:] if value.startswith(" ") else value
                    if name == "data":
                        data.append(value)
                    elif name in ("id", "event", "retry"):
                        event[name] = value
        except BaseException as exc:  # closed by the test, or a real failure
            self._open.set()
            self._events.put(exc)

    def next(self, timeout: float = 5.0) -> dict[str, Any]:
        try:
            item = self._events.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError(f"no event within {timeout} s") from None
        if isinstance(item, BaseException):
            raise AssertionError(f"the stream ended: {item!r}")
        item["type"] = item.get("event", "message")
        item["json"] = json.loads(item["data"])
        return item

    def take(self, n: int, timeout: float = 5.0) -> list[dict[str, Any]]:
        return [self.next(timeout) for _ in range(n)]

    def close(self) -> None:
        if self._response is not None:
            self._response.close()
        self._client.close()

    def __enter__(self) -> EventStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: Second-wave events that come between the v1 ones (releases as routes are committed).
EXECUTION = {"route.advanced", "route.retimed", "route.blocked", "hold.active", "delay"}


def ids(events: list[dict[str, Any]]) -> list[int]:
    return [int(e["id"]) for e in events]


def idle(api: httpx.Client, map_id: str, agv: str, node: int) -> None:
    """One event per call: the AGV stands idle at `node` (agv.idle)."""
    r = api.put(f"/v1/maps/{map_id}/agvs/{agv}", json={"node": node})
    assert r.status_code == 200, r.text


# -- the tests ----------------------------------------------------------------------------------
def test_events_arrive_in_order_with_increasing_ids(base_url: str, api: httpx.Client,
                                                    map_id: str) -> None:
    m = f"/v1/maps/{map_id}"
    with EventStream(f"{base_url}{m}/events") as stream:
        assert stream.content_type.startswith("text/event-stream")
        r = api.post(f"{m}/routes", json={"agv_id": "A1", "start": 1, "goal": 6,
                                          "start_time": 0.0})
        assert r.status_code == 201, r.text
        r = api.post(f"{m}/reservations", json={"agv_id": "forklift-3", "node": 36,
                                                "start": 10.0, "end": 20.0})
        assert r.status_code == 201, r.text
        hold_id = r.json()["id"]
        assert api.post(f"{m}/agvs/A1/progress", json={"node": 3}).status_code == 200
        assert api.delete(f"{m}/reservations/{hold_id}").status_code == 204
        idle(api, map_id, "B7", 31)
        assert api.delete(f"{m}/routes/A1").status_code == 204
        assert api.delete(f"{m}/agvs/B7").status_code in (200, 204)

        everything = stream.take(7)
        while len(events := [e for e in everything if e["type"] not in EXECUTION]) < 7:
            everything.append(stream.next(5.0))
    assert all(b > a for a, b in itertools.pairwise(ids(everything)))
    assert [e["type"] for e in events] == [
        "route.committed", "hold.added", "progress", "hold.removed", "agv.idle",
        "route.released", "agv.removed",
    ]
    got = ids(everything)
    assert got == list(range(got[0], got[0] + len(got))), f"ids are not consecutive: {got}"

    committed, hold, progress = (e["json"] for e in events[:3])
    assert committed["agv_id"] == "A1" and committed["steps"][0]["node"] == 1
    assert committed["steps"][-1]["node"] == 6
    assert hold["id"] == hold_id and hold["node"] == 36 and hold["kind"] == "hold"
    assert progress["agv_id"] == "A1" and progress["node"] == 3
    assert isinstance(progress["released"], int) and progress["released"] > 0
    assert events[4]["json"]["agv_id"] == "B7"
    assert events[5]["json"]["agv_id"] == "A1"


def test_a_new_connection_gets_only_new_events(base_url: str, api: httpx.Client,
                                               map_id: str) -> None:
    for node in (1, 2, 3):
        idle(api, map_id, "C1", node)
    with EventStream(f"{base_url}/v1/maps/{map_id}/events") as stream:
        idle(api, map_id, "C1", 4)
        event = stream.next()
        assert event["type"] == "agv.idle" and event["json"]["node"] == 4
        assert int(event["id"]) == 4  # the fourth event of this map, and none of the first three


def test_reconnect_with_last_event_id_gets_every_missed_event(base_url: str, api: httpx.Client,
                                                              map_id: str) -> None:
    url = f"{base_url}/v1/maps/{map_id}/events"
    with EventStream(url) as stream:
        for node in (1, 2, 3):
            idle(api, map_id, "D1", node)
        seen = stream.take(3)
    last = int(seen[-1]["id"])

    # Disconnected: 25 changes happen meanwhile.
    for i in range(25):
        idle(api, map_id, "D1", 4 + i % 30)

    with EventStream(url, last_event_id=last) as again:
        missed = again.take(25)
        assert ids(missed) == list(range(last + 1, last + 26))
        assert [e["json"]["node"] for e in missed] == [4 + i % 30 for i in range(25)]
        # ... and then it goes on live, without repeating anything.
        idle(api, map_id, "D1", 36)
        live = again.next()
        assert int(live["id"]) == last + 26 and live["json"]["node"] == 36


def test_reconnect_gets_all_of_the_last_1000_and_a_reset_beyond(base_url: str,
                                                                api: httpx.Client,
                                                                map_id: str) -> None:
    url = f"{base_url}/v1/maps/{map_id}/events"
    # Ids 1 … 1001 on a fresh map; the log keeps the last 1,000 (2 … 1001). Eight at a time:
    # their order does not matter here, only that the server numbered them.
    with ThreadPoolExecutor(8) as pool:
        # AGV Ek moves among its own four nodes, so no two AGVs ever want the same one.
        list(pool.map(lambda i: idle(api, map_id, f"E{i % 8}", 1 + (i % 8) * 4 + i // 8 % 4),
                      range(KEPT + 1)))

    with EventStream(url, last_event_id=1) as stream:
        missed = stream.take(KEPT, timeout=10)
        assert ids(missed) == list(range(2, KEPT + 2))
        assert all(e["type"] == "agv.idle" for e in missed)
        idle(api, map_id, "E9", 36)
        assert int(stream.next()["id"]) == KEPT + 2

    # Event 1 is gone: a client that last saw id 0 is told to refetch, then goes on live.
    with EventStream(url, last_event_id=0) as stream:
        first = stream.next()
        assert first["type"] == "reset", first
        idle(api, map_id, "E9", 35)
        nxt = stream.next()
        assert nxt["type"] == "agv.idle" and int(nxt["id"]) == KEPT + 3
