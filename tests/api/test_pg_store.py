"""The PostgreSQL store (app/pg_store.py) against a real server: what it refuses at start
(a server it cannot reach, a schema newer than the code), the fence that keeps an old
leader from ever writing again, and the follower's side of the journal in one process
(two apps on one database)."""

from __future__ import annotations

import time

import psycopg
import pytest
from fastapi.testclient import TestClient

from app.pg_store import SCHEMA_VERSION, PostgresStore
from app.storage import NotLeader, StateUnreadable, StoreFailed
from tests.support.api import HALL_A
from tests.support.apps import make_app
from tests.support.serving import free_port


def test_an_unreachable_server_stops_the_service_with_a_clear_error() -> None:
    url = f"postgresql://agv:secret@127.0.0.1:{free_port()}/agv"
    with pytest.raises(StateUnreadable, match="cannot reach the state database") as e:
        PostgresStore(url)
    assert "secret" not in str(e.value) and "AGV_STATE_URL" in str(e.value)


def test_a_schema_newer_than_the_code_is_refused_and_left_alone(pg_url: str) -> None:
    PostgresStore(pg_url).close()  # creates the schema
    with psycopg.connect(pg_url, autocommit=True) as db:
        db.execute("UPDATE agv_meta SET value = %s WHERE key = 'schema'",
                   (str(SCHEMA_VERSION + 1),))
    with pytest.raises(StateUnreadable, match=f"schema version {SCHEMA_VERSION + 1}"):
        PostgresStore(pg_url)
    with psycopg.connect(pg_url) as db:
        row = db.execute("SELECT value FROM agv_meta WHERE key = 'schema'").fetchone()
    assert row == (str(SCHEMA_VERSION + 1),)


def test_only_the_holder_of_the_lease_writes_and_a_new_epoch_fences_the_old(
        pg_url: str) -> None:
    first = PostgresStore(pg_url, instance="first")
    second = PostgresStore(pg_url, instance="second")
    stray = PostgresStore(pg_url, instance="stray")
    stores = [first, second, stray]
    try:
        fenced(pg_url, first, second, stray)
    finally:
        for store in stores:
            store.close()


def fenced(pg_url: str, first: PostgresStore, second: PostgresStore,
           stray: PostgresStore) -> None:
    with pytest.raises(NotLeader):
        stray.record("m", "map.add", {})  # not the leader: refused, nothing written
    with pytest.raises(StoreFailed, match="stopped taking changes"):
        stray.record("m", "map.add", {})  # (latched: memory may hold that change)
    assert first.try_lead() and not second.try_lead()
    first.record("m", "map.add", {"id": "m"})
    # The lease lost (its session ended) while the instance still thinks it leads.
    assert second.end_sessions("first") >= 1
    deadline = time.monotonic() + 30
    while not second.try_lead():
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert second.epoch == (first.epoch or 0) + 1
    with pytest.raises(StoreFailed):
        first.record("m", "clock", {"time": 1.0})
    second.record("m", "clock", {"time": 2.0})
    assert second.ops_after("m", 0) == [(1, "map.add", {"id": "m"}),
                                         (2, "clock", {"time": 2.0})]
    # A session that survived but whose epoch is old is fenced too.
    third = PostgresStore(pg_url, instance="third")
    try:
        third.epoch = first.epoch
        with pytest.raises(NotLeader, match="epoch"):
            third.record("m", "clock", {"time": 3.0})
    finally:
        third.close()
    assert [op for _, op, _ in second.ops_after("m", 0)] == ["map.add", "clock"]


def test_a_follower_app_applies_the_leaders_journal_and_redirects_writes(
        pg_url: str) -> None:
    leader = make_app(state_url=pg_url, advertise_url="http://leader:1")
    follower = make_app(state_url=pg_url, advertise_url="http://follower:2")
    with TestClient(leader) as a, TestClient(follower) as b:
        assert a.get("/readyz").json()["role"] == "leader"
        assert a.post("/v1/maps", json=HALL_A).status_code == 201
        r = a.post("/v1/maps/hall-a/routes", json={"agv_id": "A", "start": 1, "goal": 57,
                                                   "start_time": 0.0})
        assert r.status_code == 201
        deadline = time.monotonic() + 30
        while b.get("/v1/maps/hall-a/routes/A").status_code != 200:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert b.get("/v1/maps/hall-a/routes/A").json() == a.get("/v1/maps/hall-a/routes/A").json()
        moved = b.post("/v1/maps/hall-a/routes?dry_run=1", json={}, follow_redirects=False)
        assert moved.status_code == 307
        assert moved.headers["location"] == "http://leader:1/v1/maps/hall-a/routes?dry_run=1"
        ready = b.get("/readyz").json()
        assert ready["role"] == "follower" and ready["leader"] == "http://leader:1"
        # Removed on the leader: gone on the follower.
        assert a.delete("/v1/maps/hall-a").status_code == 204
        while b.get("/v1/maps/hall-a").status_code != 404:
            assert time.monotonic() < deadline
            time.sleep(0.05)


def test_serve_stops_with_exit_code_2_when_the_database_is_unreachable() -> None:
    import subprocess

    from tests.support.apps import server_env

    url = f"postgresql://agv@127.0.0.1:{free_port()}/agv"
    done = subprocess.run(["agv-planner", "serve", "--port", str(free_port())],
                          env=server_env(AGV_STATE_URL=url), capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert f"cannot reach the state database {url}" in done.stderr
