"""The state in PostgreSQL (AGV_STATE_URL=postgresql://…): the journal, snapshots and
idempotency keys of storage.py's SqliteStore, in a database several instances share.

The promise is SQLite's: every change is one transaction committed on the server before
its answer goes out (`synchronous_commit=on` is set on our sessions, whatever the server's
default). What a shared database adds is the leader (app/replica.py decides who it is):

- The **lease** is a session-level advisory lock on this store's writing connection: it
  ends with that session, so a dead process (or one whose connection the server ended)
  holds nothing.
- The **epoch** in `agv_leader` is raised by each new leader. Every write reads it
  `FOR SHARE` in its own transaction and refuses to go on (NotLeader) if it is not ours,
  and the new leader's raise waits for every such transaction in flight: after it, an old
  leader can never commit again, even one that woke up from a freeze still thinking it
  leads. Operations are keyed by (map, sequence number), so two writers could never both
  append the same step either.
- Every append notifies `agv_journal` (delivered at commit) so followers read it at once.

Our sessions use TCP keepalives and `tcp_user_timeout` of 3 s on both ends, so a server or
network that vanished fails a statement within seconds, and the server ends the sessions
(and the lock) of a machine that vanished, instead of at TCP's own give-up time.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit, urlunsplit

import psycopg

from app.core.journal import SNAPSHOT_FORMAT
from app.storage import (
    JournalStore,
    MapRecord,
    NotLeader,
    StateUnreadable,
    StoredAnswer,
    StoreFailed,
    assemble,
)

__all__ = ["SCHEMA_VERSION", "LeaderRow", "PostgresStore", "redact"]

#: The schema this code writes. A database of a higher version (a newer service wrote it)
#: is refused at start rather than misread; a lower one is upgraded by `_MIGRATIONS`.
SCHEMA_VERSION = 1
#: Advisory lock keys (any two numbers no other application on the database uses).
LEASE_KEY = 0x61677601
_SCHEMA_KEY = 0x61677602
CHANNEL = "agv_journal"

#: Every session of ours: commits durable on the server before they return, and the
#: server's side of the socket given up on within 3 s too (its defaults wait hours), so a
#: dead machine's lock does not outlive it by TCP's own timeouts.
_SESSION_OPTIONS = ("-c synchronous_commit=on -c tcp_keepalives_idle=1 "
                    "-c tcp_keepalives_interval=1 -c tcp_keepalives_count=2 "
                    "-c tcp_user_timeout=3000")

#: Statements that bring the schema from version i to i + 1 (index i).
_MIGRATIONS: list[str] = ["""
CREATE TABLE agv_leader (
    id integer PRIMARY KEY CHECK (id = 1),
    epoch bigint NOT NULL,
    instance text,
    url text,
    heartbeat timestamptz
);
INSERT INTO agv_leader VALUES (1, 0, NULL, NULL, NULL);
CREATE SEQUENCE agv_map_added;
CREATE TABLE agv_maps (map_id text PRIMARY KEY, added bigint NOT NULL);
CREATE TABLE agv_ops (
    map_id text NOT NULL,
    seq bigint NOT NULL,
    epoch bigint NOT NULL,
    op text NOT NULL,
    args text NOT NULL,
    idempotency_key text,
    at timestamptz NOT NULL DEFAULT now(),
    PRIMARY KEY (map_id, seq)
);
CREATE TABLE agv_snapshots (
    map_id text PRIMARY KEY,
    seq bigint NOT NULL,
    format integer NOT NULL,
    state bytea NOT NULL
);
CREATE TABLE agv_idempotency (
    key text PRIMARY KEY,
    body_hash text NOT NULL,
    created double precision NOT NULL,
    status integer,
    headers text,
    body bytea
);
"""]


def redact(url: str) -> str:
    """The URL without its password (for messages and logs)."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    netloc = parts.netloc.rsplit("@", 1)[-1]
    user = parts.username or ""
    return urlunsplit(parts._replace(netloc=f"{user}:***@{netloc}"))


@dataclass(frozen=True)
class LeaderRow:
    """`agv_leader` as a follower sees it: the epoch, who holds it, and how old its last
    heartbeat is on the server's clock (None: no leader yet)."""

    epoch: int
    instance: str | None
    url: str | None
    age_s: float | None


class PostgresStore(JournalStore):
    errors = (psycopg.Error,)

    def __init__(self, url: str, compact_every: int = 5000, instance: str = "",
                 advertise_url: str = "") -> None:
        super().__init__(compact_every)
        self.url = url
        self.name = f"the state database {redact(url)}"
        self.instance = instance
        self.advertise_url = advertise_url
        #: Our epoch while we lead (None: we do not).
        self.epoch: int | None = None
        #: The last sequence number of each map (ours to assign while we lead).
        self._seq: dict[str, int] = {}
        #: Reads (followers' catch-up, idempotency answers) on a connection of their own,
        #: so that they never wait behind a write.
        self._read_lock = threading.Lock()
        opened: list[psycopg.Connection[Any]] = []
        try:
            self._db = self.connect()
            opened.append(self._db)
            self._reader = self.connect()
            opened.append(self._reader)
            self._migrate()
            self._loaded_from(self.read_all())
        except BaseException as exc:
            for conn in opened:
                conn.close()
            if isinstance(exc, psycopg.OperationalError):
                raise StateUnreadable(url, str(exc), message=(
                    f"cannot reach the state database {redact(url)} ({_first_line(exc)}); "
                    "the service does not start: check AGV_STATE_URL and that the server "
                    "runs")) from exc
            raise

    def connect(self) -> psycopg.Connection[Any]:
        """A session of this instance (named, so another instance can end it)."""
        return psycopg.connect(
            self.url, autocommit=True, connect_timeout=3,
            application_name=f"agv-planner {self.instance}"[:63],
            keepalives=1, keepalives_idle=1, keepalives_interval=1, keepalives_count=2,
            tcp_user_timeout=3000, options=_SESSION_OPTIONS)

    def _migrate(self) -> None:
        """Create the schema, or bring it up to this code's version (under a lock: two
        instances starting at once do it once)."""
        with self._db.transaction():
            self._db.execute("SELECT pg_advisory_xact_lock(%s)", (_SCHEMA_KEY,))
            self._db.execute("CREATE TABLE IF NOT EXISTS agv_meta "
                             "(key text PRIMARY KEY, value text NOT NULL)")
            row = self._db.execute("SELECT value FROM agv_meta WHERE key = 'schema'"
                                   ).fetchone()
            version = int(row[0]) if row else 0
            if version > SCHEMA_VERSION:
                raise StateUnreadable(self.url, "", message=(
                    f"the state database {redact(self.url)} has schema version {version}; "
                    f"this version of agv-planner knows up to {SCHEMA_VERSION}: run the "
                    "newer agv-planner that wrote it (nothing was changed)"))
            for step in _MIGRATIONS[version:]:
                self._db.execute(step.encode())
            self._db.execute("INSERT INTO agv_meta VALUES ('schema', %s) ON CONFLICT (key) "
                             "DO UPDATE SET value = EXCLUDED.value", (str(SCHEMA_VERSION),))

    # -- reading (every instance) ---------------------------------------------------------
    def _read(self, sql: str, args: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
        with self._read_lock:
            return list(self._reader.execute(sql.encode(), args).fetchall())

    def answer(self, key: str) -> StoredAnswer | None:
        try:
            rows = self._read("SELECT body_hash, created, status, headers, body FROM "
                              "agv_idempotency WHERE key = %s", (key,))
        except psycopg.Error as exc:  # (a read: nothing to latch)
            raise StoreFailed(f"{self.name} is unreachable ({_first_line(exc)})") from exc
        if not rows:
            return None
        h, created, status, headers, body = rows[0]
        return StoredAnswer(h, created, status, json.loads(headers or "{}"),
                            bytes(body or b""))

    def read_all(self) -> list[MapRecord]:
        """Every map as the database holds it (one consistent snapshot of it)."""
        with self._read_lock, self._reader.transaction():
            self._reader.execute("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ")
            snapshots = self._reader.execute(
                "SELECT map_id, seq, format, state FROM agv_snapshots").fetchall()
            ops = self._reader.execute(
                "SELECT seq, map_id, op, args FROM agv_ops ORDER BY map_id, seq").fetchall()
            added = dict(self._reader.execute(
                "SELECT map_id, added FROM agv_maps ORDER BY added").fetchall())
        records = assemble(self.name, [(m, s, f, bytes(b)) for m, s, f, b in snapshots],
                           ops, list(added))
        for record in records:
            record.added = int(added[record.map_id])
        return records

    def read_map(self, map_id: str) -> MapRecord | None:
        """One map's snapshot and operations (None: the map is not there)."""
        with self._read_lock, self._reader.transaction():
            self._reader.execute("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ")
            known = self._reader.execute("SELECT added FROM agv_maps WHERE map_id = %s",
                                         (map_id,)).fetchone()
            snapshots = self._reader.execute(
                "SELECT map_id, seq, format, state FROM agv_snapshots WHERE map_id = %s",
                (map_id,)).fetchall()
            ops = self._reader.execute("SELECT seq, map_id, op, args FROM agv_ops WHERE "
                                       "map_id = %s ORDER BY seq", (map_id,)).fetchall()
        if known is None:
            return None
        found = assemble(self.name, [(m, s, f, bytes(b)) for m, s, f, b in snapshots],
                         ops, [map_id])
        found[0].added = int(known[0])
        return found[0]

    def heads(self) -> dict[str, tuple[int, int]]:
        """Each map's incarnation (a number new at each `map.add` of its id) and last
        sequence number."""
        rows = self._read(
            "SELECT m.map_id, m.added, GREATEST(COALESCE((SELECT max(seq) FROM agv_ops o "
            "WHERE o.map_id = m.map_id), 0), COALESCE((SELECT seq FROM agv_snapshots s "
            "WHERE s.map_id = m.map_id), 0)) FROM agv_maps m")
        return {m: (int(added), int(seq)) for m, added, seq in rows}

    def ops_after(self, map_id: str, seq: int) -> list[tuple[int, str, dict[str, Any]]]:
        rows = self._read("SELECT seq, op, args FROM agv_ops WHERE map_id = %s AND seq > %s "
                          "ORDER BY seq", (map_id, seq))
        return [(int(s), op, json.loads(args)) for s, op, args in rows]

    def leader(self) -> LeaderRow:
        rows = self._read("SELECT epoch, instance, url, "
                          "EXTRACT(EPOCH FROM now() - heartbeat) FROM agv_leader")
        epoch, instance, url, age = rows[0]
        return LeaderRow(int(epoch), instance, url, None if age is None else float(age))

    # -- the lease ----------------------------------------------------------------------------
    def try_lead(self) -> bool:
        """Take the lease if it is free, raise the epoch and become the writer. The raise
        waits for an old leader's transactions still in flight, which then commit (they
        were answered or will be) before we read the journal's end."""
        with self._lock:
            got = self._db.execute("SELECT pg_try_advisory_lock(%s)", (LEASE_KEY,)).fetchone()
            if not got or not got[0]:
                return False
            with self._db.transaction():
                row = self._db.execute(
                    "UPDATE agv_leader SET epoch = epoch + 1, instance = %s, url = %s, "
                    "heartbeat = now() WHERE id = 1 RETURNING epoch",
                    (self.instance, self.advertise_url or None)).fetchone()
            assert row is not None
            self.epoch = int(row[0])
            self._seq = {}
            for map_id, seq in self._db.execute(
                    "SELECT map_id, max(seq) FROM (SELECT map_id, seq FROM agv_ops UNION ALL "
                    "SELECT map_id, seq FROM agv_snapshots) AS s GROUP BY map_id"):
                self._seq[map_id] = int(seq)
            return True

    def heartbeat(self) -> None:
        """Renew the leader's heartbeat (NotLeader, latched, if the epoch moved on)."""
        with self._lock:
            self._write(self._beat)

    def _beat(self) -> None:
        cur = self._db.execute("UPDATE agv_leader SET heartbeat = now() WHERE id = 1 AND "
                               "epoch = %s", (self.epoch,))
        if cur.rowcount != 1:
            raise NotLeader("another instance took the lead")

    def end_sessions(self, instance: str) -> int:
        """End every session of another instance (a leader whose heartbeat stopped: its
        machine may be gone without closing its sockets)."""
        rows = self._read("SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
                          "WHERE application_name = %s AND pid <> pg_backend_pid()",
                          (f"agv-planner {instance}"[:63],))
        return int(rows[0][0])

    @property
    def failed(self) -> str | None:
        return self._failed

    def reopen(self) -> None:
        """New sessions after the old ones were lost (the database restarted, or ended
        them): a follower again, with nothing latched. The caller reads the state back."""
        with self._lock, self._read_lock:
            for conn in (self._db, self._reader):
                conn.close()
            self.epoch = None
            self._db = self.connect()
            self._reader = self.connect()
            self._failed = None

    # -- statements (the leader's) -----------------------------------------------------------
    def _fenced(self) -> None:
        """In the write's transaction: go on only under our own epoch."""
        if self.epoch is None:
            raise NotLeader("this instance is not the leader")
        row = self._db.execute("SELECT epoch FROM agv_leader WHERE id = 1 FOR SHARE"
                               ).fetchone()
        if row is None or int(row[0]) != self.epoch:
            raise NotLeader(f"the leader's epoch is {row and row[0]}, ours was {self.epoch}")

    def _append(self, map_id: str, op: str, args: str,
                request: tuple[str, str] | None) -> None:
        seq = 1 if op == "map.add" else self._seq.get(map_id, 0) + 1
        with self._db.transaction():
            self._fenced()
            self._db.execute("INSERT INTO agv_ops (map_id, seq, epoch, op, args, "
                             "idempotency_key) VALUES (%s, %s, %s, %s, %s, %s)",
                             (map_id, seq, self.epoch, op, args,
                              None if request is None else request[0]))
            if request is not None:
                self._db.execute("INSERT INTO agv_idempotency (key, body_hash, created) "
                                 "VALUES (%s, %s, %s) ON CONFLICT DO NOTHING",
                                 (*request, time.time()))
            if op == "map.add":
                self._db.execute("INSERT INTO agv_maps VALUES (%s, nextval('agv_map_added'))",
                                 (map_id,))
            self._db.execute("SELECT pg_notify(%s, %s)", (CHANNEL, map_id))
        self._seq[map_id] = seq

    def _snapshot(self, map_id: str, blob: bytes) -> None:
        seq = self._seq.get(map_id, 0)
        with self._db.transaction():
            self._fenced()
            self._db.execute("INSERT INTO agv_snapshots VALUES (%s, %s, %s, %s) ON CONFLICT "
                             "(map_id) DO UPDATE SET seq = EXCLUDED.seq, format = "
                             "EXCLUDED.format, state = EXCLUDED.state",
                             (map_id, seq, SNAPSHOT_FORMAT, blob))
            self._db.execute("DELETE FROM agv_ops WHERE map_id = %s AND seq <= %s",
                             (map_id, seq))

    def _delete_map(self, map_id: str) -> None:
        with self._db.transaction():
            self._fenced()
            for table in ("agv_ops", "agv_snapshots", "agv_maps"):
                self._db.execute(f"DELETE FROM {table} WHERE map_id = %s".encode(), (map_id,))
            self._db.execute("SELECT pg_notify(%s, %s)", (CHANNEL, map_id))
        self._seq.pop(map_id, None)

    def _keep(self, key: str, answer: StoredAnswer, older_than: float) -> None:
        with self._db.transaction():
            self._fenced()
            self._db.execute(
                "INSERT INTO agv_idempotency VALUES (%s, %s, %s, %s, %s, %s) ON CONFLICT "
                "(key) DO UPDATE SET body_hash = EXCLUDED.body_hash, created = "
                "EXCLUDED.created, status = EXCLUDED.status, headers = EXCLUDED.headers, "
                "body = EXCLUDED.body",
                (key, answer.body_hash, answer.created, answer.status,
                 json.dumps(answer.headers), answer.body))
            self._db.execute("DELETE FROM agv_idempotency WHERE created < %s", (older_than,))

    def _close(self) -> None:
        for conn in (self._db, self._reader):
            conn.close()


def _first_line(exc: BaseException) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__

