"""Snapshots as versioned data through the API (app/core/snapshot.py, issue 24 item 4):
a state file written by the release before (pickled snapshots, format 3, with journal
operations after them; tests/fixtures/, made by tests/support/make_snapshot_fixture.py)
loads and answers every GET and event as it did then, in SQLite and in PostgreSQL; its
pickles are read once (SQLite: rewritten as format-4 JSON at that start; PostgreSQL: at
each map's next snapshot) and the JSON restores the same; a snapshot it cannot read stops
the service with a message naming the file and the map, and leaves the file as it was.

Compared exactly: no field is left out. Nothing in the fixture depends on the wall clock
(every time was given in its requests; a route's `planning_ms` is kept as recorded), so
no field is time-dependent here."""

from __future__ import annotations

import hashlib
import json
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.core import snapshot
from app.pg_store import PostgresStore
from app.storage import StateUnreadable
from tests.api.test_durability import busy
from tests.api.test_durability import everything as all_gets
from tests.support.apps import make_app
from tests.support.make_snapshot_fixture import FIXTURES, NAME, SETTINGS, compact_all, everything

FIXTURE = FIXTURES / f"{NAME}.sqlite"


def expected() -> dict[str, Any]:
    out: dict[str, Any] = json.loads((FIXTURES / f"{NAME}.expected.json").read_text())
    return out


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def old_file(tmp_path: Path) -> Path:
    """A copy of the fixture (the service writes to its file; the fixture stays as made)."""
    path = tmp_path / "state.sqlite"
    shutil.copyfile(FIXTURE, path)
    return path


def formats(path: Path) -> list[int]:
    with sqlite3.connect(path) as db:
        return sorted(f for (f,) in db.execute("SELECT format FROM snapshots"))


def test_the_fixture_was_written_by_the_pickling_release() -> None:
    with sqlite3.connect(f"file:{FIXTURE}?mode=ro", uri=True) as db:
        rows = db.execute("SELECT format, state FROM snapshots").fetchall()
        ops = db.execute("SELECT COUNT(*) FROM ops").fetchone()[0]
    assert len(rows) == 4 and ops > 0
    assert all(fmt == 3 and bytes(blob)[:1] == b"\x80" for fmt, blob in rows)  # pickles


def test_a_file_of_the_release_before_answers_every_get_as_it_did(old_file: Path) -> None:
    before = digest(FIXTURE)
    with TestClient(make_app(state_path=str(old_file), **SETTINGS)) as c:
        assert everything(c) == expected()
    assert digest(FIXTURE) == before


def test_its_pickles_are_read_once_and_rewritten_as_json(
        old_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    reads: list[int] = []
    real = snapshot._from_pickle

    def counted(blob: bytes) -> dict[str, Any]:
        reads.append(1)
        return real(blob)

    monkeypatch.setattr(snapshot, "_from_pickle", counted)
    with sqlite3.connect(old_file) as db:
        ops = db.execute("SELECT COUNT(*) FROM ops").fetchone()[0]
    with TestClient(make_app(state_path=str(old_file), **SETTINGS)) as c:
        assert everything(c) == expected()
    assert len(reads) == 4  # once per map
    assert formats(old_file) == [4, 4, 4, 4]  # rewritten at the start, with the ops in
    with sqlite3.connect(old_file) as db:
        assert db.execute("SELECT COUNT(*) FROM ops").fetchone()[0] == 0 < ops
        for (blob,) in db.execute("SELECT state FROM snapshots"):
            assert json.loads(blob)["format"] == 4
    with TestClient(make_app(state_path=str(old_file), **SETTINGS)) as c:
        assert everything(c) == expected()
        assert len(reads) == 4  # not again
        # And it goes on: a change, a restart, the same answers.
        r = c.post("/v1/maps/hall-a/routes", json={"agv_id": "E", "start": 5, "goal": 6,
                                                   "start_time": 300.0})
        assert r.status_code == 201, r.text
        after = everything(c)
    with TestClient(make_app(state_path=str(old_file), **SETTINGS)) as c:
        assert everything(c) == after


def copy_into_postgres(path: Path, url: str) -> None:
    """The fixture's rows as a PostgreSQL database of the release before would hold them
    (the same snapshots, pickled, and operations; the schema the store creates)."""
    PostgresStore(url).close()
    import psycopg

    with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as lite, \
            psycopg.connect(url) as pg:
        for map_id, added in lite.execute("SELECT map_id, added FROM maps"):
            pg.execute("INSERT INTO agv_maps VALUES (%s, %s)", (map_id, added))
        for seq, map_id, op, args in lite.execute("SELECT seq, map_id, op, args FROM ops"):
            pg.execute("INSERT INTO agv_ops (map_id, seq, epoch, op, args) VALUES "
                       "(%s, %s, 0, %s, %s)", (map_id, seq, op, args))
        for row in lite.execute("SELECT map_id, seq, format, state FROM snapshots"):
            pg.execute("INSERT INTO agv_snapshots VALUES (%s, %s, %s, %s)", row)
        pg.execute("SELECT setval('agv_map_added', 100)")


def test_postgresql_reads_the_pickles_and_writes_the_same_json(pg_url: str) -> None:
    copy_into_postgres(FIXTURE, pg_url)
    with TestClient(make_app(state_url=pg_url, **SETTINGS)) as c:
        assert everything(c) == expected()
        compact_all(c)
    import psycopg

    with psycopg.connect(pg_url) as pg:
        rows = pg.execute("SELECT format, state FROM agv_snapshots").fetchall()
    assert sorted(fmt for fmt, _ in rows) == [4, 4, 4, 4]
    assert all(json.loads(bytes(state))["format"] == 4 for _, state in rows)
    with TestClient(make_app(state_url=pg_url, **SETTINGS)) as c:
        assert everything(c) == expected()


def test_both_stores_write_the_same_documents(tmp_path: Path, pg_url: str) -> None:
    """The same changes, snapshotted after every third one, leave the same snapshot
    documents in a SQLite file and in PostgreSQL (one encoding: JournalStore.compact)."""
    docs: list[dict[str, Any]] = []
    for store in ({"state_path": str(tmp_path / "state.db")}, {"state_url": pg_url}):
        with TestClient(make_app(**store, state_compact_ops=3)) as c:
            busy(c)
            before = all_gets(c)
        with TestClient(make_app(**store, state_compact_ops=3)) as c:
            assert all_gets(c) == before
        docs.append(snapshot_documents(store))
    assert docs[0] == docs[1] and len(docs[0]) >= 2
    assert all(d["format"] == 4 for d in docs[0].values())


def snapshot_documents(store: dict[str, str]) -> dict[str, Any]:
    """Each map's snapshot document, without the routes' planning statistics (the time a
    search took, and whether its heuristic table was warm, differ from run to run)."""
    if "state_path" in store:
        with sqlite3.connect(store["state_path"]) as db:
            rows = db.execute("SELECT map_id, state FROM snapshots").fetchall()
    else:
        import psycopg

        with psycopg.connect(store["state_url"]) as pg:
            rows = pg.execute("SELECT map_id, state FROM agv_snapshots").fetchall()
    out: dict[str, Any] = {}
    for map_id, blob in rows:
        doc = json.loads(bytes(blob))
        for route in doc["routes"].values():
            route.pop("stats")
        for event in doc["events"]:
            event["data"].get("route", {}).pop("stats", None)
        out[map_id] = doc
    return out


@pytest.mark.parametrize(("map_id", "fmt", "state", "reason"), [
    ("line", 3, b"\x80\x05\x95garbage", "damaged pickled snapshot"),
    ("hall-a", 4, b'{"format": 4, "spec": ', "not a JSON snapshot"),
    ("depot", 4, b'{"format": 4, "windows": []}', "missing or malformed field"),
    ("aisle", 7, b"{}", "snapshot format 7 is unknown"),
])
def test_a_snapshot_it_cannot_read_stops_the_service_and_loses_nothing(
        old_file: Path, map_id: str, fmt: int, state: bytes, reason: str) -> None:
    with sqlite3.connect(old_file) as db:
        db.execute("UPDATE snapshots SET format = ?, state = ? WHERE map_id = ?",
                   (fmt, state, map_id))
    db.close()
    before = digest(old_file)
    with pytest.raises(StateUnreadable) as info:
        make_app(state_path=str(old_file), **SETTINGS)
    message = str(info.value)
    assert str(old_file) in message and f"map {map_id!r}" in message
    assert reason in message and "cannot be read back" in message
    assert digest(old_file) == before  # not a byte written
    assert not Path(f"{old_file}-wal").exists()
    # Every other map's snapshot and every operation are still there, as they were.
    with sqlite3.connect(f"file:{old_file}?mode=ro", uri=True) as db, \
            sqlite3.connect(f"file:{FIXTURE}?mode=ro", uri=True) as orig:
        for table in ("ops", "maps"):
            assert (db.execute(f"SELECT * FROM {table} ORDER BY 1").fetchall()
                    == orig.execute(f"SELECT * FROM {table} ORDER BY 1").fetchall())
        query = "SELECT * FROM snapshots WHERE map_id != ? ORDER BY 1"
        assert (db.execute(query, (map_id,)).fetchall()
                == orig.execute(query, (map_id,)).fetchall())
