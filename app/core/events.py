"""A per-map log of changes, for the events stream: ids increase, the last N are kept."""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

__all__ = ["Event", "EventLog"]


@dataclass(frozen=True, slots=True)
class Event:
    id: int
    type: str  # route.committed, route.released, progress, hold.added, ...
    data: object  # a Route, a NodeWindow, an IdleAgv or a plain dict (progress)


class EventLog:
    """Thread-safe; listeners are called (outside the lock) after each append."""

    def __init__(self, keep: int = 1000) -> None:
        self._events: deque[Event] = deque(maxlen=keep)
        self._next = 1
        self._lock = threading.Lock()
        self._listeners: list[Callable[[Event], None]] = []
        #: Events of a change still being made (`held`): nobody sees them yet.
        self._held: list[Event] | None = None

    @property
    def last_id(self) -> int:
        return self._next - 1

    @property
    def keep(self) -> int:
        return self._events.maxlen or 0

    def export(self) -> tuple[list[Event], int]:
        """The events kept and the next id: `restored` gives the same log (no listeners)."""
        with self._lock:
            return list(self._events), self._next

    @classmethod
    def restored(cls, events: list[Event], next_id: int, keep: int) -> EventLog:
        log = cls(keep)
        log._events.extend(events)
        log._next = next_id
        return log

    def append(self, type_: str, data: object) -> Event:
        with self._lock:
            event = Event(self._next, type_, data)
            self._next += 1
            if self._held is not None:
                self._held.append(event)
                return event
            self._events.append(event)
            listeners = list(self._listeners)
        for listener in listeners:
            listener(event)
        return event

    @contextmanager
    def held(self) -> Iterator[None]:
        """Hold back the events appended inside: they are published when the block ends,
        and dropped (their ids given back) if it raises — a change that fails and is
        rolled back announced nothing. Not nested; the caller's lock keeps others out."""
        with self._lock:
            first = self._next
            self._held = []
        try:
            yield
        except BaseException:
            with self._lock:
                self._held = None
                self._next = first
            raise
        with self._lock:
            held, self._held = self._held, None
            self._events.extend(held)
            listeners = list(self._listeners)
        for event in held:
            for listener in listeners:
                listener(event)

    def since(self, last_id: int) -> list[Event] | None:
        """Events after `last_id`, or None if some of them are no longer kept."""
        with self._lock:
            if last_id >= self._next - 1:
                return []
            oldest = self._events[0].id if self._events else self._next
            if last_id + 1 < oldest:
                return None
            return [e for e in self._events if e.id > last_id]

    def subscribe(self, listener: Callable[[Event], None]) -> None:
        with self._lock:
            self._listeners.append(listener)

    def unsubscribe(self, listener: Callable[[Event], None]) -> None:
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)
