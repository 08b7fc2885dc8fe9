"""Who writes: one instance alone (`SingleInstance`, the SQLite or memory store), or one
leader and its followers on one PostgreSQL database (`Replica`, app/pg_store.py).

A `Replica` runs one thread:

- As a **follower** it applies the journal as the leader writes it: it wakes on the
  leader's notifications, and at least every `POLL_S` anyway, and reads each map's
  operations past the last one it applied (so a lost notification loses nothing; a map
  compacted past that point, or removed and added again, is read back whole). Between
  reads it tries to take the lease; a leader whose heartbeat is `STALE_S` old (a frozen
  process, a dead machine whose sockets the server still thinks open) has its sessions
  ended first, so its lock goes.
- As the **leader** it renews the heartbeat every `HEARTBEAT_S`. A write that fails or is
  fenced latches the store (storage.JournalStore): the instance stops taking writes at
  once, opens new sessions when the database answers again, reads the whole state back
  (memory may hold the change that failed) and goes on as a follower — which takes the
  lead again if it is free.

Replaying another instance's operation goes through the fleet's own methods with the
journal off (replay.apply), under the fleet's lock, so readers see a change whole and event
ids go on as the leader numbered them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Protocol

import psycopg

from app.api.streams import EventStreams
from app.core import MapRegistry
from app.core import replay as replaying
from app.core.journal import NO_JOURNAL
from app.pg_store import CHANNEL, LeaderRow, PostgresStore
from app.storage import MapRecord, StorageError

__all__ = ["HEARTBEAT_S", "STALE_S", "Replica", "ReplicaStatus", "SingleInstance"]

log = logging.getLogger("app.replica")

HEARTBEAT_S = 1.0
#: A leader's heartbeat this old: its sessions are ended (the contract's 3 s).
STALE_S = 3.0
POLL_S = 0.25
#: A follower further behind than this is not ready (/readyz 503).
READY_LAG_S = 1.0


class ReplicaStatus(Protocol):
    """What /readyz, /metrics and the leader middleware read."""

    @property
    def role(self) -> str: ...

    def leader_url(self) -> str | None: ...

    def lag_s(self) -> float: ...

    def writable(self) -> bool: ...

    def ready(self) -> bool: ...

    def stop(self) -> None: ...


class SingleInstance:
    """The only instance: always the leader (SQLite or memory)."""

    role = "leader"

    def __init__(self, advertise_url: str | None) -> None:
        self._url = advertise_url

    def leader_url(self) -> str | None:
        return self._url

    def lag_s(self) -> float:
        return 0.0

    def writable(self) -> bool:
        return True

    def ready(self) -> bool:
        return True

    def stop(self) -> None:
        return None


class Replica:
    def __init__(self, store: PostgresStore, registry: MapRegistry, streams: EventStreams,
                 on_lead: Callable[[], None] = lambda: None) -> None:
        self.store = store
        self.registry = registry
        self.streams = streams
        self.on_lead = on_lead
        self._role = "follower"
        #: Per map: its incarnation and the last sequence number applied here.
        self._applied: dict[str, tuple[int, int]] = {}
        self._leader: LeaderRow | None = None
        self._synced = time.monotonic()
        self._online = True
        self._stop = threading.Event()
        self._listener: psycopg.Connection[object] | None = None
        self._thread = threading.Thread(target=self._run, name="replica", daemon=True)

    # -- status ---------------------------------------------------------------------------
    @property
    def role(self) -> str:
        return self._role

    def leader_url(self) -> str | None:
        if self._role == "leader":
            return self.store.advertise_url or None
        row = self._leader
        if row is None or row.instance == self.store.instance or row.age_s is None \
                or row.age_s >= STALE_S:
            return None  # none, or one that stopped beating: do not send clients there
        return row.url

    def lag_s(self) -> float:
        if self._role == "leader":
            return 0.0
        return max(0.0, time.monotonic() - self._synced)

    def writable(self) -> bool:
        return self._role == "leader" and self.store.failed is None

    def ready(self) -> bool:
        if self._role == "leader":
            return self.writable()
        return self._online and self.lag_s() <= READY_LAG_S

    # -- start and stop -------------------------------------------------------------------
    def start(self, loaded: dict[str, tuple[int, int]]) -> None:
        """`loaded`: the maps the registry was restored with (incarnation, last seq). The
        lease is tried once before serving, so a lone instance starts as the leader."""
        self._applied = dict(loaded)
        self._listen()
        self._try_lead()
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        if self._listener is not None:
            self._listener.close()

    # -- the loop -------------------------------------------------------------------------
    def _run(self) -> None:
        beat = time.monotonic()
        while not self._stop.is_set():
            try:
                if not self._online:
                    self._recover()
                elif self._role == "leader":
                    if self.store.failed is not None:
                        self._demote(self.store.failed)
                        continue
                    if time.monotonic() - beat >= HEARTBEAT_S:
                        self.store.heartbeat()
                        beat = time.monotonic()
                    self._stop.wait(POLL_S)
                else:
                    self._wait_for_news()
                    self.catch_up()
                    self._try_lead()
                    beat = time.monotonic()
            except (psycopg.Error, StorageError, OSError) as exc:
                self._demote(f"{type(exc).__name__}: {exc}")

    def _demote(self, why: str) -> None:
        if self._role == "leader":
            log.error("leader: lost the database session or the lead (%s): taking no "
                      "writes; reading the state back once the database answers", why)
        else:
            log.warning("follower: the database is unreachable (%s)", why)
        self._role = "follower"
        self._online = False
        self._stop.wait(POLL_S)

    def _recover(self) -> None:
        """New sessions, and the whole state read back: memory may hold a change that
        failed, and the journal may have moved on without us."""
        try:
            self.store.reopen()
            if self._listener is not None:
                self._listener.close()
            self._listen()
            records = self.store.read_all()
        except (psycopg.Error, StorageError, OSError) as exc:
            log.debug("database still unreachable: %s", exc)
            self._stop.wait(2 * POLL_S)
            return
        present = {r.map_id for r in records}
        for fleet in self.registry.all():
            if fleet.map_id not in present:
                self._drop(fleet.map_id)
        self._applied = {}
        for record in records:
            self._install(record.map_id, record)
        self._online = True
        self._synced = time.monotonic()
        log.info("follower: read %d maps back from the database", len(records))
        self._try_lead()

    def _listen(self) -> None:
        self._listener = self.store.connect()
        self._listener.execute(f"LISTEN {CHANNEL}".encode())

    def _wait_for_news(self) -> None:
        assert self._listener is not None
        # Any notification (or none within POLL_S): read what is new.
        for _ in self._listener.notifies(timeout=POLL_S, stop_after=1):
            pass

    def _try_lead(self) -> None:
        row = self.store.leader()
        self._leader = row
        if row.instance != self.store.instance and row.age_s is not None \
                and row.age_s >= STALE_S:
            ended = self.store.end_sessions(row.instance or "")
            if ended:
                log.warning("follower: the leader %s (%s) stopped beating %.1f s ago: "
                            "ended its %d sessions", row.instance, row.url, row.age_s, ended)
        if not self.store.try_lead():
            return
        # The lease and a new epoch are ours: no one else can write. Apply the rest.
        self.catch_up()
        self._role = "leader"
        self._leader = self.store.leader()
        log.info("leader: took the lead (epoch %s)", self.store.epoch)
        self.on_lead()

    # -- applying the journal ---------------------------------------------------------------
    def catch_up(self) -> None:
        began = time.monotonic()
        heads = self.store.heads()
        for fleet in self.registry.all():
            if fleet.map_id not in heads:
                self._drop(fleet.map_id)
        for map_id, (added, seq) in heads.items():
            known = self._applied.get(map_id)
            if known is None or known[0] != added:
                self._load(map_id)
            elif seq > known[1]:
                self._apply(map_id, added, known[1])
        self._synced = began

    def _apply(self, map_id: str, added: int, after: int) -> None:
        ops = self.store.ops_after(map_id, after)
        if not ops or ops[0][0] != after + 1:
            self._load(map_id)  # compacted past what we applied: read it whole
            return
        fleet = self.registry.get(map_id)
        with fleet._lock:
            journal, fleet.journal = fleet.journal, NO_JOURNAL
            try:
                for seq, op, args in ops:
                    replaying.apply(fleet, op, args)
                    self._applied[map_id] = (added, seq)
            except Exception:
                log.exception("follower: map %r: operation %s does not replay; reading "
                              "the map back whole", map_id, seq)
                fleet.journal = journal
                self._load(map_id)
                return
            finally:
                fleet.journal = journal

    def _load(self, map_id: str) -> None:
        record = self.store.read_map(map_id)
        if record is None:
            self._drop(map_id)
        else:
            self._install(map_id, record)

    def _install(self, map_id: str, record: MapRecord) -> None:
        if self.registry.discard(map_id) is not None:
            self.streams.close_map(map_id)  # (its clients resume with Last-Event-ID)
        self.registry.restore([(record.map_id, record.snapshot, record.ops)])
        self._applied[map_id] = (record.added, record.seq)

    def _drop(self, map_id: str) -> None:
        self._applied.pop(map_id, None)
        if self.registry.discard(map_id) is not None:
            self.streams.close_map(map_id)
