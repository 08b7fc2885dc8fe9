"""`Idempotency-Key` on every write (`POST`, `PUT`, `PATCH`, `DELETE`): a retried request
gets its first answer again and commits nothing twice (with AGV_STATE_PATH or AGV_STATE_URL,
also after a restart, and with AGV_STATE_URL on whichever instance leads by then: the key
is journaled with the change it made).

Keys are scoped by the API key that sent them (a digest of it, never the key), the
method and the path, and kept `ttl` seconds (AGV_IDEMPOTENCY_TTL_HOURS). The first request
with a key runs and its answer is kept (2xx and 4xx: a 5xx, such as an exhausted planning
budget, may be retried for real); the same key and body again replays that answer with
`Idempotent-Replayed: true`; the same key with another body is `422`; the same key while
the first request still runs is `409`. The first change a request makes records its key in
the same transaction (storage.REQUEST_KEY), so even a service stopped between the change
and the kept answer never commits it twice: the retry then gets `409` saying so.
"""

from __future__ import annotations

import hashlib
import logging
import threading
import time
from typing import Protocol

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.errors import problem_response
from app.api.logs import key_id
from app.storage import REQUEST_KEY, StoredAnswer, StoreFailed

__all__ = ["AnswerStore", "IdempotencyMiddleware", "MemoryAnswers"]

log = logging.getLogger("app.idempotency")

HEADER = b"idempotency-key"
_WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})
_KEPT_HEADERS = (b"content-type", b"location", b"retry-after")
_MAX_KEY = 255


class AnswerStore(Protocol):
    def answer(self, key: str) -> StoredAnswer | None: ...

    def keep_answer(self, key: str, answer: StoredAnswer, older_than: float) -> None: ...


class MemoryAnswers:
    """Answers kept in memory (the service without AGV_STATE_PATH)."""

    def __init__(self) -> None:
        self._answers: dict[str, StoredAnswer] = {}
        self._lock = threading.Lock()

    def answer(self, key: str) -> StoredAnswer | None:
        with self._lock:
            return self._answers.get(key)

    def keep_answer(self, key: str, answer: StoredAnswer, older_than: float) -> None:
        with self._lock:
            self._answers[key] = answer
            for old in [k for k, a in self._answers.items() if a.created < older_than]:
                del self._answers[old]


class IdempotencyMiddleware:
    def __init__(self, app: ASGIApp, answers: AnswerStore, ttl_seconds: float) -> None:
        self.app = app
        self.answers = answers
        self.ttl = ttl_seconds
        self._running: set[str] = set()
        self._lock = threading.Lock()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        headers = dict(scope.get("headers", [])) if scope["type"] == "http" else {}
        raw_key = headers.get(HEADER)
        if scope.get("method") not in _WRITES or raw_key is None:
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "")
        given = raw_key.decode("latin-1").strip()
        if not 0 < len(given) <= _MAX_KEY or not given.isprintable():
            await problem_response(
                "validation-error", f"header Idempotency-Key: give 1 to {_MAX_KEY} printable "
                "characters (a UUID will do)", 422, path)(scope, receive, send)
            return
        messages, body = await _read_body(receive)
        digest = hashlib.sha256(body).hexdigest()
        # The method is part of the scope: a PUT and a DELETE of one path are two requests.
        method = scope.get("method", "")
        key = f"{key_id(headers.get(b'authorization', b''))}|{method} {path}|{given}"
        now = time.time()
        with self._lock:  # (never held across an await: it is a thread lock)
            running = key in self._running
            self._running.add(key)
        if running:
            await problem_response(
                "idempotency-key-in-use", "a request with this Idempotency-Key is still "
                "running: wait for its answer, then retry to get it again", 409,
                path)(scope, receive, send)
            return
        try:
            try:
                stored = self.answers.answer(key)
            except StoreFailed as exc:  # the database is unreachable: nothing is done
                await problem_response("state-store-failed", f"{exc}", 503, path, {
                    "Retry-After": "1"})(scope, receive, send)
                return
            if stored is not None and stored.created >= now - self.ttl:
                await self._replay(stored, digest, path, scope, receive, send)
                return
            await self._first(key, digest, messages, now, scope, send)
        finally:
            with self._lock:
                self._running.discard(key)

    async def _replay(self, stored: StoredAnswer, digest: str, path: str, scope: Scope,
                      receive: Receive, send: Send) -> None:
        if stored.body_hash != digest:
            await problem_response(
                "idempotency-key-reused", "this Idempotency-Key was used with another body: "
                "a new request needs a new key", 422, path)(scope, receive, send)
        elif stored.status is None:
            await problem_response(
                "idempotent-answer-lost", "the request with this Idempotency-Key was "
                "carried out, but the service stopped before its answer was kept: read the "
                "resource to see its result (nothing was done twice)", 409,
                path)(scope, receive, send)
        else:
            out = [(k.encode("latin-1"), v.encode("latin-1")) for k, v in stored.headers.items()]
            out.append((b"idempotent-replayed", b"true"))
            out.append((b"content-length", str(len(stored.body)).encode()))
            await send({"type": "http.response.start", "status": stored.status, "headers": out})
            await send({"type": "http.response.body", "body": stored.body})

    async def _first(self, key: str, digest: str, messages: list[Message], now: float,
                     scope: Scope, send: Send) -> None:
        status = 500
        kept: dict[str, str] = {}
        body = bytearray()

        async def replayed() -> Message:
            return messages.pop(0) if messages else {"type": "http.disconnect"}

        async def capture(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                for name, value in message.get("headers", []):
                    if name.lower() in _KEPT_HEADERS:
                        kept[name.decode("latin-1")] = value.decode("latin-1")
            elif message["type"] == "http.response.body":
                body.extend(message.get("body", b""))
            await send(message)

        token = REQUEST_KEY.set((key, digest))
        try:
            await self.app(scope, replayed, capture)
        finally:
            REQUEST_KEY.reset(token)
        if status < 500:
            try:
                self.answers.keep_answer(key, StoredAnswer(digest, now, status, kept,
                                                           bytes(body)), now - self.ttl)
            except StoreFailed as exc:
                # Answered already; a retry gets 409 idempotent-answer-lost, never a redo.
                log.warning("the answer to %s was not kept: %s", scope.get("path"), exc)


async def _read_body(receive: Receive) -> tuple[list[Message], bytes]:
    """Every message of the request body (to hand on) and the body itself (to hash)."""
    messages: list[Message] = []
    body = bytearray()
    while True:
        message = await receive()
        messages.append(message)
        if message["type"] != "http.request":
            break
        body.extend(message.get("body", b""))
        if not message.get("more_body", False):
            break
    return messages, bytes(body)

