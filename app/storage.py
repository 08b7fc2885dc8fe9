"""The service's state on disk: an embedded SQLite file (WAL, synchronous=FULL).

Memory stays the working store; planning never reads the file. The file holds, per map,
its last snapshot (the fleet's state, pickled, with the sequence number of the last
operation in it) and the operations recorded since (JSON, in the order they happened,
`app/core/journal.py`). A change is one transaction, committed (and so on disk) before its
answer goes out: a crash at any instant leaves every answered change there and any other
either there wholly or not at all. Once a map has `compact_every` operations past its
snapshot, a new snapshot replaces them (same transaction), so the file does not grow
without end. Removing a map deletes its rows.

On start the file is first opened read-only and read whole (integrity check, snapshots,
operations): a file that is not ours, damaged or of another snapshot format stops the
service with `StateUnreadable`, and nothing is ever written to it then.

    StorageError
    ├── StateUnreadable   the file cannot be read back: the service does not start
    └── StoreFailed       a write failed: the change was not answered as done, and no
                          later change is accepted until the service restarts
"""

from __future__ import annotations

import json
import pickle
import sqlite3
import threading
import time
from collections.abc import Callable
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.core.journal import SNAPSHOT_FORMAT, FleetState

__all__ = [
    "REQUEST_KEY",
    "MapRecord",
    "SqliteStore",
    "StateUnreadable",
    "StorageError",
    "StoreFailed",
    "StoredAnswer",
]

#: The idempotency key (scoped) and body hash of the request being served, set by the
#: idempotency middleware: its first change records the key in the same transaction, so a
#: retry can never commit it twice, even if the service stops before the answer is stored.
REQUEST_KEY: ContextVar[tuple[str, str] | None] = ContextVar("request_key", default=None)


@dataclass(frozen=True)
class StoredAnswer:
    """A request's answer kept under its idempotency key (`status` None: its change was
    committed but the service stopped before the answer was stored)."""

    body_hash: str
    created: float
    status: int | None
    headers: dict[str, str]
    body: bytes

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS ops (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    map_id TEXT NOT NULL,
    op TEXT NOT NULL,
    args TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS ops_by_map ON ops (map_id, seq);
CREATE TABLE IF NOT EXISTS maps (map_id TEXT PRIMARY KEY, added INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS idempotency (
    key TEXT PRIMARY KEY,
    body_hash TEXT NOT NULL,
    created REAL NOT NULL,
    status INTEGER,
    headers TEXT,
    body BLOB
);
CREATE TABLE IF NOT EXISTS snapshots (
    map_id TEXT PRIMARY KEY,
    seq INTEGER NOT NULL,
    format INTEGER NOT NULL,
    state BLOB NOT NULL
);
"""
_APPLICATION = "agv-planner state"


class StorageError(Exception):
    pass


class StateUnreadable(StorageError):
    def __init__(self, path: str, reason: str) -> None:
        super().__init__(
            f"the state file {path} cannot be read back ({reason}); the service does not "
            "start and leaves the file as it is: restore it from a backup, move it away to "
            "start empty, or point AGV_STATE_PATH elsewhere")


class StoreFailed(StorageError):
    pass


@dataclass
class MapRecord:
    """What the file holds for one map: its snapshot (None: none yet) and the operations
    after it, oldest first. The first operation of a map never snapshotted is its
    `map.add`."""

    map_id: str
    snapshot: FleetState | None
    ops: list[tuple[str, dict[str, Any]]] = field(default_factory=list)


class SqliteStore:
    """The journal of every fleet (`record`), and the maps read back at start (`load`)."""

    def __init__(self, path: str | Path, compact_every: int = 5000) -> None:
        self.path = str(path)
        self.compact_every = compact_every
        self._lock = threading.Lock()
        self._failed: str | None = None
        #: Operations recorded per map since its snapshot, and how to take a new one.
        self._pending: dict[str, int] = {}
        self._capture: dict[str, Callable[[], FleetState]] = {}
        self._loaded = self._read() if Path(self.path).exists() else []
        Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.executescript(_SCHEMA)
        self._db.execute("INSERT OR IGNORE INTO meta VALUES ('application', ?)",
                         (_APPLICATION,))
        for record in self._loaded:
            self._pending[record.map_id] = len(record.ops)

    # -- start ------------------------------------------------------------------------------
    def load(self) -> list[MapRecord]:
        """Every map in the file, in the order they were first recorded (handed over once:
        the store keeps no copy of the state it read)."""
        loaded, self._loaded = self._loaded, []
        return loaded

    def _read(self) -> list[MapRecord]:
        try:
            db = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)
        except sqlite3.Error as exc:
            raise StateUnreadable(self.path, str(exc)) from exc
        try:
            check = db.execute("PRAGMA quick_check").fetchone()
            if check is None or check[0] != "ok":
                raise StateUnreadable(self.path, f"integrity check: {check}")
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
            if not tables:
                return []  # an empty database (e.g. created and never written)
            if not {"meta", "maps", "ops", "snapshots"} <= tables:
                raise StateUnreadable(self.path, "not an agv-planner state file")
            records: dict[str, MapRecord] = {}
            snapshots = db.execute("SELECT map_id, seq, format, state FROM snapshots")
            since: dict[str, int] = {}
            for map_id, seq, fmt, blob in snapshots:
                if fmt != SNAPSHOT_FORMAT:
                    raise StateUnreadable(self.path, f"map {map_id!r} was saved in snapshot "
                                          f"format {fmt}, this version reads "
                                          f"{SNAPSHOT_FORMAT}")
                records[map_id] = MapRecord(map_id, pickle.loads(blob))
                since[map_id] = seq
            for seq, map_id, op, args in db.execute(
                    "SELECT seq, map_id, op, args FROM ops ORDER BY seq"):
                if seq <= since.get(map_id, 0):
                    continue  # already in the snapshot
                record = records.setdefault(map_id, MapRecord(map_id, None))
                record.ops.append((op, json.loads(args)))
            order = {m: i for i, (m,) in enumerate(
                db.execute("SELECT map_id FROM maps ORDER BY added"))}
            if set(order) != set(records):
                raise StateUnreadable(self.path, "its list of maps does not match its rows")
            for record in records.values():
                if record.snapshot is None and (not record.ops
                                                or record.ops[0][0] != "map.add"):
                    raise StateUnreadable(self.path, f"map {record.map_id!r} has neither a "
                                          "snapshot nor its registration")
            return sorted(records.values(), key=lambda r: order[r.map_id])
        except StateUnreadable:
            raise
        except Exception as exc:  # sqlite3.DatabaseError, a bad pickle or JSON, ...
            raise StateUnreadable(self.path, f"{type(exc).__name__}: {exc}") from exc
        finally:
            db.close()

    # -- journal ----------------------------------------------------------------------------
    def attach(self, map_id: str, capture: Callable[[], FleetState]) -> None:
        """How to snapshot a map (its fleet's `capture`) when its operations pile up."""
        with self._lock:
            self._capture[map_id] = capture
            self._pending.setdefault(map_id, 0)

    def record(self, map_id: str, op: str, args: dict[str, Any]) -> None:
        """Commit one operation (called under the map's lock, so in the map's order)."""
        text = json.dumps(args, separators=(",", ":"))
        request = REQUEST_KEY.get()

        def write() -> None:
            cur = self._db.execute("INSERT INTO ops (map_id, op, args) VALUES (?, ?, ?)",
                                   (map_id, op, text))
            if request is not None:
                self._db.execute("INSERT OR IGNORE INTO idempotency (key, body_hash, created) "
                                 "VALUES (?, ?, ?)", (*request, time.time()))
            if op == "map.add":  # the maps are restored in the order they came
                self._db.execute("INSERT INTO maps VALUES (?, ?)", (map_id, cur.lastrowid))

        with self._lock:
            self._transaction(write)
            self._pending[map_id] = self._pending.get(map_id, 0) + 1
            due = self._pending[map_id] >= self.compact_every
            capture = self._capture.get(map_id)
        if due and capture is not None:
            self.compact(map_id, capture)

    def compact(self, map_id: str, capture: Callable[[], FleetState]) -> None:
        """Replace the map's operations by a snapshot of its state. The caller holds the
        map's lock (or nobody changes the map): no operation of it comes in between."""
        blob = pickle.dumps(capture(), protocol=pickle.HIGHEST_PROTOCOL)
        with self._lock:
            def write() -> None:
                row = self._db.execute("SELECT MAX(seq) FROM ops WHERE map_id = ?",
                                       (map_id,)).fetchone()
                seq = row[0] or 0
                self._db.execute("INSERT OR REPLACE INTO snapshots VALUES (?, ?, ?, ?)",
                                 (map_id, seq, SNAPSHOT_FORMAT, blob))
                self._db.execute("DELETE FROM ops WHERE map_id = ? AND seq <= ?", (map_id, seq))
            self._transaction(write)
            self._pending[map_id] = 0

    def forget(self, map_id: str) -> None:
        """The map was removed: its rows go (one transaction)."""
        with self._lock:
            def write() -> None:
                for table in ("ops", "snapshots", "maps"):
                    self._db.execute(f"DELETE FROM {table} WHERE map_id = ?", (map_id,))
            self._transaction(write)
            self._pending.pop(map_id, None)
            self._capture.pop(map_id, None)

    # -- idempotency keys -----------------------------------------------------------------
    def answer(self, key: str) -> StoredAnswer | None:
        with self._lock:
            row = self._db.execute("SELECT body_hash, created, status, headers, body FROM "
                                   "idempotency WHERE key = ?", (key,)).fetchone()
        if row is None:
            return None
        return StoredAnswer(row[0], row[1], row[2], json.loads(row[3] or "{}"),
                            bytes(row[4] or b""))

    def keep_answer(self, key: str, answer: StoredAnswer, older_than: float) -> None:
        """Store a request's answer, and forget answers created before `older_than`."""
        with self._lock:
            def write() -> None:
                self._db.execute("INSERT OR REPLACE INTO idempotency VALUES (?, ?, ?, ?, ?, ?)",
                                 (key, answer.body_hash, answer.created, answer.status,
                                  json.dumps(answer.headers), answer.body))
                self._db.execute("DELETE FROM idempotency WHERE created < ?", (older_than,))
            self._transaction(write)

    def _transaction(self, body: Callable[[], object]) -> None:
        """`body`'s statements as one transaction: all of them on disk, or none."""
        def write() -> None:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                body()
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        self._write(write)

    def _write(self, write: Callable[[], object]) -> None:
        if self._failed is not None:
            raise StoreFailed(f"the state file stopped taking changes ({self._failed}): "
                              "restart the service")
        try:
            write()
        except sqlite3.Error as exc:
            self._failed = f"{type(exc).__name__}: {exc}"
            raise StoreFailed(f"the change could not be saved ({self._failed}) and is not "
                              "answered as done; restart the service") from exc

    def close(self) -> None:
        """Close the file; a later change fails (StoreFailed), as after a write error."""
        with self._lock:
            if self._failed is None:
                self._failed = "the service is stopping"
            self._db.close()
