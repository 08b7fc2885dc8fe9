"""Several instances on one database, for real: a PostgreSQL server (tests/support/
postgres.py) and two `agv-planner serve` processes on it.

- The leader killed with SIGKILL while 4 client threads commit and release routes through
  the typed client (both URLs): the follower takes the writes; every answered change is
  there; each request was done exactly once (the route.committed / route.released events
  per AGV are exactly the requests made); the independent checker finds no conflict; an
  event stream resumes on the new leader with Last-Event-ID without a gap.
- A leader frozen with SIGSTOP (its sockets stay open, as on a dead machine) is replaced
  (its sessions ended once its heartbeat is 3 s old), and when it wakes it writes nothing
  and comes back as a follower.
- The database restarted under the leader: it stops taking writes, then takes them again.

No timed assertions: every wait is for a state, with a generous deadline.
"""

from __future__ import annotations

import asyncio
import contextlib
import random
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import psycopg
import pytest

from app.client import AgvClient, ApiError, AsyncAgvClient
from tests.e2e.test_durability import _check_conflicts
from tests.support.postgres import PgServer
from tests.support.serving import ServiceProcess, free_port

pytestmark = pytest.mark.slow

SIZE = 12
MAP_ID = "hall"
THREADS = 4


def instance(pg_url: str) -> ServiceProcess:
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    from tests.support.apps import server_env

    env = server_env(AGV_PORT=str(port), AGV_HOST="127.0.0.1", AGV_LOG_LEVEL="warning",
                     AGV_STATE_URL=pg_url, AGV_ADVERTISE_URL=url, AGV_DEMO_MAP="false",
                     AGV_PLANNING_MAX_SECONDS="60")
    return ServiceProcess(["agv-planner", "serve"], port=port, base_env=env)


def until(what: Callable[[], bool], timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not what():
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout} s: {what.__doc__ or what}")
        time.sleep(0.05)


def role(url: str) -> str | None:
    with contextlib.suppress(httpx.HTTPError, ValueError):
        r = httpx.get(f"{url}/readyz", timeout=2)
        if r.status_code == 200:
            return str(r.json()["role"])
    return None


@contextlib.contextmanager
def two_instances(pg_url: str) -> Iterator[tuple[ServiceProcess, ServiceProcess]]:
    with instance(pg_url) as a:
        a.wait(60)
        until(lambda: role(a.url) == "leader")
        with instance(pg_url) as b:
            b.wait(60)
            until(lambda: role(b.url) == "follower")
            yield a, b


def test_a_follower_sends_writes_to_the_leader_and_serves_reads(pg_url: str) -> None:
    with two_instances(pg_url) as (a, b):
        r = httpx.post(f"{b.url}/v1/maps", json={"id": MAP_ID, "grid": {"rows": 4,
                                                                        "cols": 4}})
        assert r.status_code == 307 and r.headers["location"] == f"{a.url}/v1/maps"
        r = httpx.get(f"{b.url}/v1/maps/x/routes/y/order?after_update=2")
        assert r.status_code == 307
        assert r.headers["location"] == f"{a.url}/v1/maps/x/routes/y/order?after_update=2"
        ready = httpx.get(f"{b.url}/readyz").json()
        assert ready["role"] == "follower" and ready["leader"] == a.url
        assert httpx.get(f"{a.url}/readyz").json()["leader"] == a.url
        with AgvClient([b.url, a.url]) as agv:
            agv.create_map({"id": MAP_ID, "grid": {"rows": 4, "cols": 4}})
            agv.plan_route(MAP_ID, "A", start=1, goal=16, start_time=0.0)
        # The follower has it as soon as it applied the journal.
        until(lambda: httpx.get(f"{b.url}/v1/maps/{MAP_ID}/routes/A").status_code == 200)
        assert httpx.get(f"{b.url}/v1/maps/{MAP_ID}/routes/A").json() == \
            httpx.get(f"{a.url}/v1/maps/{MAP_ID}/routes/A").json()
        # The async client the same way (the follower first: 307 to the leader).
        async def hold() -> str:
            async with AsyncAgvClient([b.url, a.url]) as agv:
                return (await agv.create_hold(MAP_ID, "crew", node=5, start=0.0,
                                              end=1.0)).id

        held = asyncio.run(hold())
        assert httpx.get(f"{a.url}/v1/maps/{MAP_ID}/reservations/{held}").status_code == 200
        metrics = httpx.get(f"{b.url}/metrics").text
        assert 'agv_role{role="follower"} 1.0' in metrics
        assert "agv_journal_lag_seconds" in metrics


class Events:
    """An event stream of the map, resumed with Last-Event-ID on whichever URL answers."""

    def __init__(self, urls: list[str]) -> None:
        self.urls = urls
        self.got: list[tuple[int, str, Any]] = []
        self.connects = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        i = 0
        while not self.stop.is_set():
            url = self.urls[i % len(self.urls)]
            i += 1
            last = self.got[-1][0] if self.got else None
            try:
                with AgvClient(url, retry_for=0) as c:
                    self.connects += 1
                    # Closed here, not by the garbage collector in some later test.
                    with contextlib.closing(c.stream_events(MAP_ID, last_event_id=last,
                                                            timeout=5)) as stream:
                        for event in stream:
                            if self.stop.is_set():
                                return
                            if event.id is not None:
                                self.got.append((event.id, event.type, event.data))
            except (httpx.HTTPError, ApiError):
                time.sleep(0.2)


def test_kill_9_of_the_leader_the_follower_takes_over(pg_url: str) -> None:
    rng = random.Random(26)
    with two_instances(pg_url) as (a, b):
        urls = [a.url, b.url]
        with AgvClient(urls) as agv:
            agv.create_map({"id": MAP_ID, "grid": {"rows": SIZE, "cols": SIZE}})
        events = Events(urls)
        events.thread.start()
        until(lambda: events.connects >= 1)
        time.sleep(0.5)  # (the stream's first comment has gone out: it is subscribed)
        asked: Counter[tuple[str, str]] = Counter()
        committed: dict[str, dict[str, Any]] = {}
        released: set[str] = set()
        unknown: list[str] = []
        done = threading.Event()
        count = [0]

        def work(t: int) -> None:
            nodes = list(range(1, SIZE * SIZE + 1))
            with AgvClient(urls, timeout=10, retry_for=30) as c:
                for i in range(30):
                    agv_id = f"t{t}-{i}"
                    start, goal = rng.sample(nodes, 2)
                    asked[(agv_id, "route.committed")] += 1
                    try:
                        route = c.plan_route(MAP_ID, agv_id, start=start, goal=goal,
                                             start_time=float(i))
                        committed[agv_id] = route.model_dump(mode="json", by_alias=True)
                    except ApiError as e:
                        if e.kind == "idempotent-answer-lost":
                            unknown.append(agv_id)  # done, answer lost with the leader
                        else:
                            asked[(agv_id, "route.committed")] -= 1  # refused: no change
                            assert e.kind in ("no-route", "conflict"), e
                    if i >= 2 and f"t{t}-{i - 2}" in committed:
                        old = f"t{t}-{i - 2}"
                        asked[(old, "route.released")] += 1
                        try:
                            c.release_route(MAP_ID, old)
                        except ApiError as e:  # done; its answer went with the leader
                            assert e.kind == "idempotent-answer-lost", e
                            unknown.append(old)
                        released.add(old)
                    count[0] += 1
                    if done.is_set():
                        return

        threads = [threading.Thread(target=work, args=(t,)) for t in range(THREADS)]
        for t in threads:
            t.start()
        until(lambda: count[0] >= 30)
        a.proc.send_signal(signal.SIGKILL)
        a.proc.wait(timeout=30)
        for t in threads:
            t.join(timeout=300)
        assert not any(t.is_alive() for t in threads)
        until(lambda: role(b.url) == "leader")
        with AgvClient([b.url]) as c:
            routes = {r.agv_id: r.model_dump(mode="json", by_alias=True)
                      for r in c.list_routes(MAP_ID)}
            geometry = httpx.get(f"{b.url}/v1/maps/{MAP_ID}?include=geometry").json()
            last_id = httpx.get(f"{b.url}/v1/maps/{MAP_ID}/clock").status_code  # (alive)
            assert last_id == 200
            # One last change: the stream must see it on the new leader.
            c.plan_route(MAP_ID, "last", start=1, goal=2, start_time=500.0)
        # Every answered change is there: committed routes not released since, as answered.
        for agv_id, route in committed.items():
            if agv_id in released:
                assert agv_id not in routes, agv_id
            else:
                assert routes[agv_id]["steps"] == route["steps"], agv_id
        until(lambda: any(e[2] and e[2].get("agv_id") == "last" for e in events.got
                          if isinstance(e[2], dict)))
        events.stop.set()
        events.thread.join(timeout=30)
        # No gap, nothing twice: ids go 1, 2, 3, ... across the failover.
        ids = [e[0] for e in events.got]
        assert ids == list(range(ids[0], ids[0] + len(ids))), "a gap or a repeat"
        assert events.connects >= 2
        assert all(e[1] != "reset" for e in events.got)
        # Exactly once: each request shows as one event (the retried in-flight ones too).
        seen = Counter((e[2]["agv_id"], e[1]) for e in events.got
                       if e[1] in ("route.committed", "route.released")
                       and e[2]["agv_id"] != "last")
        assert seen == +asked, (seen - asked, asked - seen)
    _check_conflicts(geometry, list(routes.values()))


def ops_of_epoch(pg_url: str, epoch: int) -> int:
    with psycopg.connect(pg_url) as db:
        row = db.execute("SELECT count(*) FROM agv_ops WHERE epoch = %s", (epoch,)).fetchone()
        return int(row[0]) if row else 0


def epoch(pg_url: str) -> int:
    with psycopg.connect(pg_url) as db:
        row = db.execute("SELECT epoch FROM agv_leader").fetchone()
        return int(row[0]) if row else 0


def test_a_frozen_leader_is_replaced_and_writes_nothing_when_it_wakes(pg_url: str) -> None:
    with two_instances(pg_url) as (a, b):
        with AgvClient([a.url, b.url]) as agv:
            agv.create_map({"id": MAP_ID, "grid": {"rows": 4, "cols": 4}})
        old = epoch(pg_url)
        before = ops_of_epoch(pg_url, old)
        a.proc.send_signal(signal.SIGSTOP)
        try:
            # Sent to the frozen leader first: no answer within the timeout, then B.
            with AgvClient([a.url, b.url], timeout=2, retry_for=60) as agv:
                agv.plan_route(MAP_ID, "A", start=1, goal=16, start_time=0.0)
            assert role(b.url) == "leader" and epoch(pg_url) > old
        finally:
            a.proc.send_signal(signal.SIGCONT)
        # Awake, A finds its sessions ended: it writes nothing, and follows.
        until(lambda: role(a.url) == "follower")
        assert ops_of_epoch(pg_url, old) == before
        until(lambda: httpx.get(f"{a.url}/v1/maps/{MAP_ID}/routes/A").status_code == 200)


def test_the_database_restarted_under_the_leader(pg_url: str, pg_server: PgServer) -> None:
    with instance(pg_url) as a:
        a.wait(60)
        until(lambda: role(a.url) == "leader")
        with AgvClient([a.url], retry_for=0) as agv:
            agv.create_map({"id": MAP_ID, "grid": {"rows": 4, "cols": 4}})
            pg_server.stop()
            try:
                with pytest.raises(ApiError) as refused:
                    agv.plan_route(MAP_ID, "A", start=1, goal=16, start_time=0.0)
                assert refused.value.status == 503
                until(lambda: httpx.get(f"{a.url}/readyz").status_code == 503)
            finally:
                pg_server.start()
            until(lambda: role(a.url) == "leader")
            route = agv.plan_route(MAP_ID, "B", start=1, goal=16, start_time=0.0)
            assert agv.get_route(MAP_ID, "B").steps == route.steps
            with pytest.raises(ApiError):  # the refused change was not kept
                agv.get_route(MAP_ID, "A")


def test_a_follower_restarted_while_the_leader_writes_catches_up(pg_url: str) -> None:
    with two_instances(pg_url) as (a, b), AgvClient([a.url]) as agv:
        agv.create_map({"id": MAP_ID, "grid": {"rows": SIZE, "cols": SIZE}})
        for i in range(10):
            agv.create_hold(MAP_ID, f"crew-{i}", node=i + 1, start=float(i),
                            end=float(i) + 1)
        b.proc.send_signal(signal.SIGKILL)
        b.proc.wait(timeout=30)
        for i in range(10, 20):
            agv.create_hold(MAP_ID, f"crew-{i}", node=i + 1, start=float(i),
                            end=float(i) + 1)
        with instance(pg_url) as again:
            again.wait(60)
            for i in range(20, 30):
                agv.create_hold(MAP_ID, f"crew-{i}", node=i + 1, start=float(i),
                                end=float(i) + 1)
            until(lambda: role(again.url) == "follower")
            want = httpx.get(f"{a.url}/v1/maps/{MAP_ID}/reservations").json()
            until(lambda: httpx.get(f"{again.url}/v1/maps/{MAP_ID}/reservations"
                                    ).json() == want)
            assert len(want["items"]) == 30
