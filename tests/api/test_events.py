"""`GET /v1/maps/{map_id}/events` against a real uvicorn (in a thread of this process):
order and ids, resuming with Last-Event-ID, `reset`, keep-alive comments, and the stream
ending when the client goes, when the map is deleted and when the server shuts down."""

from __future__ import annotations

import contextlib
import json
import queue
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import uvicorn

from app.cli import Server
from app.client import AgvClient
from tests.support.apps import free_port, make_app, threaded_server, wait_healthy

MAP = "/v1/maps/paper-8x8"


class SseReader:
    """Reads a stream's lines in a thread; `events()` parses them as they come."""

    def __init__(self, url: str, headers: dict[str, str] | None = None) -> None:
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.status: int | None = None
        self._client = httpx.Client(timeout=httpx.Timeout(30.0, connect=5.0))
        self._opened = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(url, headers or {}),
                                        daemon=True)
        self._thread.start()
        assert self._opened.wait(10), "no answer"

    def _run(self, url: str, headers: dict[str, str]) -> None:
        try:
            with self._client.stream("GET", url, headers=headers) as response:
                self.status = response.status_code
                self._opened.set()
                for line in response.iter_lines():
                    self.lines.put(line)
        except (httpx.HTTPError, RuntimeError, ValueError):
            pass
        finally:
            self._opened.set()
            self.lines.put(None)  # the end of the stream

    def wait_for(self, prefix: str, timeout: float = 10.0) -> str:
        deadline = time.monotonic() + timeout
        while True:
            line = self.lines.get(timeout=max(0.01, deadline - time.monotonic()))
            if line is None:
                raise AssertionError(f"the stream ended before {prefix!r}")
            if line.startswith(prefix):
                return line

    def event(self, timeout: float = 10.0) -> dict[str, Any]:
        """The next event: {"id", "event", "data"}."""
        fields: dict[str, Any] = {}
        deadline = time.monotonic() + timeout
        while True:
            line = self.lines.get(timeout=max(0.01, deadline - time.monotonic()))
            if line is None:
                raise AssertionError("the stream ended")
            if line == "":
                if "data" in fields:
                    fields["data"] = json.loads(fields["data"])
                    fields["id"] = int(fields["id"])
                    return fields
                fields = {}
            elif not line.startswith(":"):
                name, _, value = line.partition(": ")
                fields[name] = value

    def ended(self, timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                if self.lines.get(timeout=max(0.01, deadline - time.monotonic())) is None:
                    return True
            except queue.Empty:
                return False
        return False

    def close(self) -> None:
        self._client.close()
        self._thread.join(timeout=5)


@contextlib.contextmanager
def reader(url: str, **headers: str) -> Iterator[SseReader]:
    r = SseReader(url, headers)
    try:
        r.wait_for(": events of map")  # subscribed from here on
        yield r
    finally:
        r.close()


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[str, Any]]:
    app = make_app(events_keepalive_seconds=0.3)
    with threaded_server(app) as url:
        yield url, app


@pytest.fixture
def api(server: tuple[str, Any]) -> Iterator[AgvClient]:
    url, _ = server
    with AgvClient(url) as client:
        # A fresh map per test, so ids start at 1.
        name = f"ev-{time.monotonic_ns()}"
        client.create_map({"id": name, "grid": {"rows": 8, "cols": 8}})
        client.map_id = name  # type: ignore[attr-defined]
        yield client


EXECUTION_EVENTS = {"route.advanced", "route.retimed", "route.blocked", "hold.active", "delay"}


def test_events_in_order_with_their_data(server: tuple[str, Any], api: AgvClient) -> None:
    url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    with reader(f"{url}/v1/maps/{m}/events") as sse:
        route = api.plan_route(m, "A", 1, 8, start_time=0.0, start_heading="E")
        api.report_progress(m, "A", node=5)
        hold = api.create_hold(m, "crew", 30, 0.0, 5.0)
        api.delete_hold(m, hold.id)
        idle = api.set_agv_idle(m, "I", 40, heading="N")
        api.remove_agv(m, "I")
        api.release_route(m, "A")
        seen = []
        while len([e for e in seen if e["event"] not in EXECUTION_EVENTS]) < 7:
            seen.append(sse.event())
    # The execution events (releases) come in between, in the same id sequence.
    assert [e["id"] for e in seen] == list(range(1, len(seen) + 1))
    assert {e["event"] for e in seen} - {"route.committed", "progress", "hold.added",
                                         "hold.removed", "agv.idle", "agv.removed",
                                         "route.released"} <= EXECUTION_EVENTS
    assert any(e["event"] == "route.advanced" for e in seen)
    got = [e for e in seen if e["event"] not in EXECUTION_EVENTS]
    assert [e["event"] for e in got] == ["route.committed", "progress", "hold.added",
                                         "hold.removed", "agv.idle", "agv.removed",
                                         "route.released"]
    # The event carries the route resource (the answer adds the make-way routes: none).
    assert got[0]["data"] == route.model_dump(mode="json", exclude={"made_way"})
    assert got[1]["data"]["agv_id"] == "A" and got[1]["data"]["node"] == 5
    assert got[1]["data"]["released"] >= 4
    assert got[2]["data"] == hold.model_dump(mode="json") == got[3]["data"]
    assert got[4]["data"] == idle.model_dump(mode="json")
    assert got[5]["data"] == {"agv_id": "I"}
    assert got[6]["data"]["agv_id"] == "A" and got[6]["data"]["steps"]


def test_a_new_connection_gets_only_new_events(server: tuple[str, Any],
                                               api: AgvClient) -> None:
    url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    api.set_agv_idle(m, "old", 1)
    with reader(f"{url}/v1/maps/{m}/events") as sse:
        api.set_agv_idle(m, "new", 2)
        event = sse.event()
    assert event["id"] == 2 and event["data"]["agv_id"] == "new"


def test_resume_with_last_event_id(server: tuple[str, Any], api: AgvClient) -> None:
    url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    for i in range(3):
        api.set_agv_idle(m, f"agv{i}", i + 1)
    # Missed 2 and 3 (and 4, 5 made while connecting): resume after 1.
    with reader(f"{url}/v1/maps/{m}/events", **{"Last-Event-ID": "1"}) as sse:
        first = [sse.event() for _ in range(2)]
        api.set_agv_idle(m, "agv9", 10)
        live = sse.event()
    assert [e["id"] for e in first] == [2, 3] and live["id"] == 4
    with reader(f"{url}/v1/maps/{m}/events?last_event_id=3") as sse:
        assert sse.event()["id"] == 4
    with reader(f"{url}/v1/maps/{m}/events?last_event_id=4") as sse:  # nothing missed
        api.set_agv_idle(m, "agv8", 11)
        assert sse.event()["id"] == 5


def test_resume_from_the_last_thousand_else_reset(server: tuple[str, Any],
                                                  api: AgvClient) -> None:
    url, app = server
    m: str = api.map_id  # type: ignore[attr-defined]
    fleet = app.state.agv.registry.get(m)
    for _ in range(600):  # 1200 events, straight through the core (fast)
        fleet.remove_hold(fleet.add_hold("crew", 5, 0.0, 1.0).id)
    assert fleet.events.last_id == 1200
    with reader(f"{url}/v1/maps/{m}/events", **{"Last-Event-ID": "200"}) as sse:
        events = [sse.event() for _ in range(1000)]
    assert [e["id"] for e in events] == list(range(201, 1201))
    with reader(f"{url}/v1/maps/{m}/events", **{"Last-Event-ID": "199"}) as sse:
        reset = sse.event()
        api.set_agv_idle(m, "late", 9)
        live = sse.event()
    assert reset["event"] == "reset" and reset["id"] == 1200
    assert reset["data"]["last_event_id"] == 1200 and "refetch" in reset["data"]["reason"]
    assert live["id"] == 1201 and live["event"] == "agv.idle"
    # An id this server never gave (it restarted): reset too.
    with reader(f"{url}/v1/maps/{m}/events", **{"Last-Event-ID": "99999"}) as sse:
        assert sse.event()["event"] == "reset"


def test_keep_alive_comments(server: tuple[str, Any], api: AgvClient) -> None:
    url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    with reader(f"{url}/v1/maps/{m}/events") as sse:
        assert sse.wait_for(": keep-alive", timeout=3)


def test_the_stream_ends_when_the_client_goes(server: tuple[str, Any],
                                              api: AgvClient) -> None:
    url, app = server
    m: str = api.map_id  # type: ignore[attr-defined]
    streams = app.state.agv.streams
    before = len(streams)
    with reader(f"{url}/v1/maps/{m}/events"):
        assert len(streams) == before + 1
    deadline = time.monotonic() + 5
    while len(streams) > before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(streams) == before
    assert not app.state.agv.registry.get(m).events._listeners


def test_the_stream_ends_when_the_map_is_deleted(server: tuple[str, Any],
                                                 api: AgvClient) -> None:
    url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    with reader(f"{url}/v1/maps/{m}/events") as sse:
        api.delete_map(m)
        assert sse.ended(5)


def test_unknown_map(server: tuple[str, Any]) -> None:
    url, _ = server
    r = httpx.get(f"{url}/v1/maps/nope/events")
    assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"


def test_typed_client_stream(server: tuple[str, Any], api: AgvClient) -> None:
    _url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    api.set_agv_idle(m, "a", 1)
    stream = api.stream_events(m, last_event_id=0, timeout=10)
    event = next(stream)
    stream.close()  # type: ignore[attr-defined]
    assert (event.id, event.type, event.data["agv_id"]) == (1, "agv.idle", "a")


def test_access_token_and_shutdown_ends_streams() -> None:
    app = make_app(api_keys="k1", events_keepalive_seconds=30)
    port = free_port()
    server = Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"),
                    app)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    wait_healthy(url)
    try:
        denied = SseReader(f"{url}{MAP}/events")
        assert denied.status == 401
        denied.close()
        with reader(f"{url}{MAP}/events?access_token=k1") as sse:
            header = SseReader(f"{url}{MAP}/events", {"Authorization": "Bearer k1"})
            header.wait_for(": events of map")
            started = time.monotonic()
            server.should_exit = True
            assert sse.ended(5) and header.ended(5)
            thread.join(timeout=10)
            assert not thread.is_alive()
            assert time.monotonic() - started < 5
            header.close()
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def test_async_client_stream(server: tuple[str, Any], api: AgvClient) -> None:
    import asyncio

    from app.client import AsyncAgvClient

    url, _ = server
    m: str = api.map_id  # type: ignore[attr-defined]
    api.set_agv_idle(m, "a", 1)
    api.set_agv_idle(m, "b", 2)

    async def main() -> list[tuple[int | None, str]]:
        async with AsyncAgvClient(url) as agv:
            got = []
            async for event in agv.stream_events(m, last_event_id=0, timeout=10):
                got.append((event.id, event.type))
                if len(got) == 2:
                    break
            return got

    assert asyncio.run(main()) == [(1, "agv.idle"), (2, "agv.idle")]
