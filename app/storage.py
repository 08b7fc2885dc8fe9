"""The service's state on disk: an embedded SQLite file (WAL, synchronous=FULL), or a
PostgreSQL database (app/pg_store.py, AGV_STATE_URL) that several instances share.

Memory stays the working store; planning never reads the file. The file holds, per map,
its last snapshot (the fleet's state as a versioned JSON document, `app/core/snapshot.py`,
with the sequence number of the last operation in it) and the operations recorded since
(JSON, in the order they happened, `app/core/journal.py`). A change is one transaction,
committed (and so on disk) before its answer goes out: a crash at any instant leaves every
answered change there and any other either there wholly or not at all. Once a map has
`compact_every` operations past its snapshot, a new snapshot replaces them (same
transaction), so the file does not grow without end. Removing a map deletes its rows.

On start the file is first opened read-only and read whole (integrity check, snapshots,
operations): a file that is not ours, damaged or of a snapshot format this code does not
know (a newer one) stops the service with `StateUnreadable`, and nothing is ever written
to it then. Snapshots of an older format (the pickles of releases before format 4) are
upgraded as they are read (`app/core/snapshot.py`), and written anew in the current one
by `rewrite_upgraded` once every map is restored (SQLite, at start; PostgreSQL at each
map's next snapshot).

`JournalStore` is what both stores share: the count of operations since each map's
snapshot, when to take a new one, and the latch that refuses every change after a failed
write; a store adds only its own statements.

    StorageError
    ├── StateUnreadable   the state cannot be read back (or, PostgreSQL, reached, or its
    │                     schema is newer than this code): the service does not start
    └── StoreFailed       a write failed: the change was not answered as done, and no
        │                 later change is accepted until the service restarts
        └── NotLeader     (PostgreSQL) this instance does not hold the leader's lease
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.core import snapshot
from app.core.journal import SNAPSHOT_FORMAT, FleetState

__all__ = [
    "REQUEST_KEY",
    "JournalStore",
    "MapRecord",
    "NotLeader",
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
    def __init__(self, path: str, reason: str, message: str | None = None) -> None:
        super().__init__(message or (
            f"the state file {path} cannot be read back ({reason}); the service does not "
            "start and leaves the file as it is: restore it from a backup, move it away to "
            "start empty, or point AGV_STATE_PATH elsewhere"))


class StoreFailed(StorageError):
    pass


class NotLeader(StoreFailed):
    """A write on an instance that is not (or no longer) the leader: nothing was written."""


@dataclass
class MapRecord:
    """What the store holds for one map: its snapshot (None: none yet) and the operations
    after it, oldest first, with the sequence number of the last one (`seq`). The first
    operation of a map never snapshotted is its `map.add`. `added` (PostgreSQL) tells one
    incarnation of a map id from a later one (removed and added again). `upgraded`: the
    snapshot was read from an older format (`rewrite_upgraded` writes it anew)."""

    map_id: str
    snapshot: FleetState | None
    ops: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    seq: int = 0
    added: int = 0
    upgraded: bool = False


def assemble(where: str, snapshots: Iterable[tuple[str, int, int, bytes]],
             ops: Iterable[tuple[int, str, str, str]], order: list[str]) -> list[MapRecord]:
    """Maps from a store's rows: snapshots (map, seq, format, state), operations (seq, map,
    op, JSON args) in sequence order, and the map ids in the order they were added.
    Raises StateUnreadable where the rows do not make a state this code can rebuild."""
    records: dict[str, MapRecord] = {}
    since: dict[str, int] = {}
    for map_id, seq, fmt, blob in snapshots:
        try:
            state = snapshot.decode(blob, fmt)
        except snapshot.SnapshotUnreadable as exc:
            raise StateUnreadable(where, f"the snapshot of map {map_id!r}: {exc}") from exc
        records[map_id] = MapRecord(map_id, state, seq=seq,
                                    upgraded=fmt < SNAPSHOT_FORMAT)
        since[map_id] = seq
    for seq, map_id, op, args in ops:
        if seq <= since.get(map_id, 0):
            continue  # already in the snapshot
        record = records.setdefault(map_id, MapRecord(map_id, None))
        record.ops.append((op, json.loads(args)))
        record.seq = seq
    rank = {m: i for i, m in enumerate(order)}
    if set(rank) != set(records):
        raise StateUnreadable(where, "its list of maps does not match its rows")
    for record in records.values():
        if record.snapshot is None and (not record.ops or record.ops[0][0] != "map.add"):
            raise StateUnreadable(where, f"map {record.map_id!r} has neither a snapshot "
                                  "nor its registration")
    return sorted(records.values(), key=lambda r: rank[r.map_id])


class JournalStore(ABC):
    """The journal of every fleet (`record`), the maps read back at start (`load`), and
    the answers kept under idempotency keys: what SQLite and PostgreSQL share. A store
    supplies its statements (`_append`, `_snapshot`, `_delete_map`, `answer`, `_keep`)
    and its error type; every write goes through `_write`, which latches the first
    failure: memory already holds the change that failed, so nothing later may be
    recorded on top of it until the service has read the state back."""

    #: The database errors of this store (a failure of one of them latches the store).
    errors: tuple[type[BaseException], ...] = ()
    #: What the store is, for messages ("the state file x.sqlite").
    name = "the state store"

    def __init__(self, compact_every: int) -> None:
        self.compact_every = compact_every
        self._lock = threading.Lock()
        self._failed: str | None = None
        #: Operations recorded per map since its snapshot, and how to take a new one.
        self._pending: dict[str, int] = {}
        self._capture: dict[str, Callable[[], FleetState]] = {}
        self._loaded: list[MapRecord] = []
        self._upgraded: list[str] = []

    def _loaded_from(self, records: list[MapRecord]) -> None:
        self._loaded = records
        for record in records:
            self._pending[record.map_id] = len(record.ops)
        self._upgraded = [r.map_id for r in records if r.upgraded]

    def load(self) -> list[MapRecord]:
        """Every map, in the order they were first recorded (handed over once: the store
        keeps no copy of the state it read)."""
        loaded, self._loaded = self._loaded, []
        return loaded

    # -- journal ----------------------------------------------------------------------------
    def attach(self, map_id: str, capture: Callable[[], FleetState]) -> None:
        """How to snapshot a map (its fleet's `capture`) when its operations pile up."""
        with self._lock:
            self._capture[map_id] = capture
            self._pending.setdefault(map_id, 0)

    def record(self, map_id: str, op: str, args: dict[str, Any]) -> None:
        """Commit one operation (called under the map's lock, so in the map's order), with
        the idempotency key of the request that made it (REQUEST_KEY)."""
        text = json.dumps(args, separators=(",", ":"))
        request = REQUEST_KEY.get()
        with self._lock:
            self._write(lambda: self._append(map_id, op, text, request))
            self._pending[map_id] = self._pending.get(map_id, 0) + 1
            due = self._pending[map_id] >= self.compact_every
            capture = self._capture.get(map_id)
        if due and capture is not None:
            self.compact(map_id, capture)

    def compact(self, map_id: str, capture: Callable[[], FleetState]) -> None:
        """Replace the map's operations by a snapshot of its state. The caller holds the
        map's lock (or nobody changes the map): no operation of it comes in between."""
        blob = snapshot.encode(capture())
        with self._lock:
            self._write(lambda: self._snapshot(map_id, blob))
            self._pending[map_id] = 0

    def rewrite_upgraded(self) -> list[str]:
        """Snapshot anew, in the current format, every map whose snapshot was read from an
        older one (a pickle), so that the old format is read once only; the maps' ids.
        Called once the registry has restored every map (a start that fails has written
        nothing) and before anything can change them."""
        done, self._upgraded = self._upgraded, []
        for map_id in done:
            capture = self._capture.get(map_id)
            if capture is not None:
                self.compact(map_id, capture)
        return done

    def forget(self, map_id: str) -> None:
        """The map was removed: its rows go (one transaction)."""
        with self._lock:
            self._write(lambda: self._delete_map(map_id))
            self._pending.pop(map_id, None)
            self._capture.pop(map_id, None)

    def keep_answer(self, key: str, answer: StoredAnswer, older_than: float) -> None:
        """Store a request's answer, and forget answers created before `older_than`."""
        with self._lock:
            self._write(lambda: self._keep(key, answer, older_than))

    @abstractmethod
    def answer(self, key: str) -> StoredAnswer | None: ...

    @abstractmethod
    def _append(self, map_id: str, op: str, args: str,
                request: tuple[str, str] | None) -> None:
        """One transaction: the operation, the request's key (kept with status None, so
        a retry never does it again), and for `map.add` the map's place in the order."""

    @abstractmethod
    def _snapshot(self, map_id: str, blob: bytes) -> None:
        """One transaction: the snapshot at the map's last operation, and the operations
        it holds deleted."""

    @abstractmethod
    def _delete_map(self, map_id: str) -> None: ...

    @abstractmethod
    def _keep(self, key: str, answer: StoredAnswer, older_than: float) -> None: ...

    def _write(self, write: Callable[[], object]) -> None:
        if self._failed is not None:
            raise StoreFailed(f"{self.name} stopped taking changes ({self._failed}): "
                              "restart the service")
        try:
            write()
        except NotLeader as exc:  # nothing was written, but memory holds the change
            self._failed = str(exc)
            raise
        except self.errors as exc:
            self._failed = f"{type(exc).__name__}: {exc}"
            raise StoreFailed(f"the change could not be saved ({self._failed}) and is not "
                              "answered as done; restart the service") from exc

    def close(self) -> None:
        """Close the store; a later change fails (StoreFailed), as after a write error."""
        with self._lock:
            if self._failed is None:
                self._failed = "the service is stopping"
            self._close()

    @abstractmethod
    def _close(self) -> None: ...


class SqliteStore(JournalStore):
    """The state in one SQLite file (WAL, synchronous=FULL): the single-machine store."""

    errors = (sqlite3.Error,)

    def __init__(self, path: str | Path, compact_every: int = 5000) -> None:
        super().__init__(compact_every)
        self.path = str(path)
        self.name = f"the state file {self.path}"
        self._loaded_from(self._read() if Path(self.path).exists() else [])
        Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.executescript(_SCHEMA)
        self._db.execute("INSERT OR IGNORE INTO meta VALUES ('application', ?)",
                         (_APPLICATION,))

    # -- start ------------------------------------------------------------------------------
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
            return assemble(
                self.path, db.execute("SELECT map_id, seq, format, state FROM snapshots"),
                db.execute("SELECT seq, map_id, op, args FROM ops ORDER BY seq"),
                [m for (m,) in db.execute("SELECT map_id FROM maps ORDER BY added")])
        except StateUnreadable:
            raise
        except Exception as exc:  # sqlite3.DatabaseError, an operation's bad JSON, ...
            raise StateUnreadable(self.path, f"{type(exc).__name__}: {exc}") from exc
        finally:
            db.close()

    # -- statements -------------------------------------------------------------------------
    def _append(self, map_id: str, op: str, args: str,
                request: tuple[str, str] | None) -> None:
        def write() -> None:
            cur = self._db.execute("INSERT INTO ops (map_id, op, args) VALUES (?, ?, ?)",
                                   (map_id, op, args))
            if request is not None:
                self._db.execute("INSERT OR IGNORE INTO idempotency (key, body_hash, created) "
                                 "VALUES (?, ?, ?)", (*request, time.time()))
            if op == "map.add":  # the maps are restored in the order they came
                self._db.execute("INSERT INTO maps VALUES (?, ?)", (map_id, cur.lastrowid))
        self._transaction(write)

    def _snapshot(self, map_id: str, blob: bytes) -> None:
        def write() -> None:
            row = self._db.execute("SELECT MAX(seq) FROM ops WHERE map_id = ?",
                                   (map_id,)).fetchone()
            seq = row[0] or 0
            self._db.execute("INSERT OR REPLACE INTO snapshots VALUES (?, ?, ?, ?)",
                             (map_id, seq, SNAPSHOT_FORMAT, blob))
            self._db.execute("DELETE FROM ops WHERE map_id = ? AND seq <= ?", (map_id, seq))
        self._transaction(write)

    def _delete_map(self, map_id: str) -> None:
        def write() -> None:
            for table in ("ops", "snapshots", "maps"):
                self._db.execute(f"DELETE FROM {table} WHERE map_id = ?", (map_id,))
        self._transaction(write)

    def answer(self, key: str) -> StoredAnswer | None:
        with self._lock:
            row = self._db.execute("SELECT body_hash, created, status, headers, body FROM "
                                   "idempotency WHERE key = ?", (key,)).fetchone()
        if row is None:
            return None
        return StoredAnswer(row[0], row[1], row[2], json.loads(row[3] or "{}"),
                            bytes(row[4] or b""))

    def _keep(self, key: str, answer: StoredAnswer, older_than: float) -> None:
        def write() -> None:
            self._db.execute("INSERT OR REPLACE INTO idempotency VALUES (?, ?, ?, ?, ?, ?)",
                             (key, answer.body_hash, answer.created, answer.status,
                              json.dumps(answer.headers), answer.body))
            self._db.execute("DELETE FROM idempotency WHERE created < ?", (older_than,))
        self._transaction(write)

    def _transaction(self, body: Callable[[], object]) -> None:
        """`body`'s statements as one transaction: all of them on disk, or none."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            body()
            self._db.execute("COMMIT")
        except BaseException:
            self._db.execute("ROLLBACK")
            raise

    def _close(self) -> None:
        self._db.close()
