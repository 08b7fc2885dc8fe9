"""The live side of the events stream: one subscription per open connection.

The core's event log calls listeners in the thread that changed the map (a planning
thread, under the map's lock), so a listener only hands the event to the connection's
event loop. Subscriptions end when the client goes, when the map is deleted, and when the
service shuts down (`close_all`), so that no stream holds a shutdown up.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from dataclasses import dataclass, field

from app.core.events import Event, EventLog

__all__ = ["CLOSED", "EventStreams", "Subscription"]

#: Put on a subscription's queue to end its stream.
CLOSED = None
#: Events queued for one slow client before it is told to refetch (`reset`).
MAX_QUEUED = 5000


@dataclass(eq=False)
class Subscription:
    map_id: str
    log: EventLog
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue[Event | None] = field(default_factory=asyncio.Queue)
    overflowed: bool = False

    def _deliver(self, item: Event | None) -> None:  # in the loop
        if item is not None and self.queue.qsize() >= MAX_QUEUED:
            self.overflowed = True  # the stream fills the gap from the log, or resets
            return
        self.queue.put_nowait(item)

    def push(self, item: Event | None) -> None:  # from any thread
        # A closed loop: nobody is listening any more.
        with contextlib.suppress(RuntimeError):
            self.loop.call_soon_threadsafe(self._deliver, item)


class EventStreams:
    def __init__(self) -> None:
        self._subs: set[Subscription] = set()
        self._lock = threading.Lock()
        self.closed = False

    def subscribe(self, map_id: str, log: EventLog) -> Subscription:
        sub = Subscription(map_id, log, asyncio.get_running_loop())
        with self._lock:
            self._subs.add(sub)
            if self.closed:
                sub.push(CLOSED)
        log.subscribe(sub.push)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        sub.log.unsubscribe(sub.push)
        with self._lock:
            self._subs.discard(sub)

    def close_map(self, map_id: str) -> None:
        with self._lock:
            subs = [s for s in self._subs if s.map_id == map_id]
        for sub in subs:
            sub.push(CLOSED)

    def close_all(self) -> None:
        with self._lock:
            self.closed = True
            subs = list(self._subs)
        for sub in subs:
            sub.push(CLOSED)

    def __len__(self) -> int:
        with self._lock:
            return len(self._subs)
