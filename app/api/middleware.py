"""Pure ASGI middleware: API keys (checked before anything else) and the body size limit.

Both answer problem+json themselves: they run outside FastAPI's exception handlers.
"""

from __future__ import annotations

import hmac
from collections.abc import Iterable
from urllib.parse import parse_qs

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.errors import problem_response

__all__ = ["ApiKeyMiddleware", "BodyLimitMiddleware"]

PROTECTED_PREFIX = "/v1"
#: Outside /v1, also behind the keys: Prometheus scrapes with a bearer token.
PROTECTED_PATHS = frozenset({"/metrics"})


def _is_events_path(path: str) -> bool:
    return path.startswith("/v1/maps/") and path.endswith("/events")


class ApiKeyMiddleware:
    """When keys are configured, every `/v1` request needs `Authorization: Bearer <key>`
    and `/metrics` (the events stream also takes `?access_token=<key>`): missing or malformed
    → 401 with `WWW-Authenticate: Bearer`, unknown → 403. Everything else stays open."""

    def __init__(self, app: ASGIApp, keys: Iterable[str]) -> None:
        self.app = app
        self.keys = [k.encode() for k in keys if k]

    def _known(self, key: str) -> bool:
        given = key.encode()
        # compare_digest with every key: no early exit that leaks which one matched.
        found = False
        for k in self.keys:
            found |= hmac.compare_digest(given, k)
        return found

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not self.keys:
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "")
        if not (path == PROTECTED_PREFIX or path.startswith(PROTECTED_PREFIX + "/")
                or path in PROTECTED_PATHS):
            await self.app(scope, receive, send)
            return
        key: str | None = None
        malformed = False
        for name, value in scope.get("headers", []):
            if name == b"authorization":
                scheme, _, token = value.decode("latin-1").strip().partition(" ")
                if scheme.lower() == "bearer" and token.strip():
                    key = token.strip()
                else:
                    malformed = True
                break
        if key is None and not malformed and _is_events_path(path):
            query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            tokens = query.get("access_token")
            if tokens and tokens[0]:
                key = tokens[0]
        if key is None:
            detail = ("the Authorization header is not `Bearer <key>`" if malformed else
                      "this service needs an API key: send `Authorization: Bearer <key>`"
                      + (" (or ?access_token=<key>)" if _is_events_path(path) else ""))
            response = problem_response(
                "unauthorized", detail, 401, path,
                headers={"WWW-Authenticate": 'Bearer realm="agv-planner"'})
        elif not self._known(key):
            response = problem_response("forbidden", "this API key is not known to the "
                                        "service", 403, path)
        else:
            await self.app(scope, receive, send)
            return
        await response(scope, receive, send)


class BodyLimitMiddleware:
    """Refuse request bodies over `max_bytes` with 413, by `Content-Length` up front or
    while reading a chunked body (which is then replayed to the app)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    def _too_large(self, size: str) -> str:
        return (f"the request body has {size} bytes; this service takes at most "
                f"{self.max_bytes} (AGV_MAX_BODY_BYTES)")

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length: int | None = None
        chunked = False
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    length = int(value)
                except ValueError:
                    length = None
            elif name == b"transfer-encoding" and b"chunked" in value.lower():
                chunked = True
        path = scope.get("path", "")
        if length is not None and length > self.max_bytes:
            await problem_response("payload-too-large", self._too_large(str(length)), 413,
                                   path, headers={"Connection": "close"})(scope, receive, send)
            return
        if length is not None and not chunked:
            await self.app(scope, receive, send)
            return
        # No (trustworthy) length: read the body here, up to the limit, then replay it.
        messages: list[Message] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                messages.append(message)
                break
            size += len(message.get("body", b""))
            if size > self.max_bytes:
                await problem_response("payload-too-large",
                                       self._too_large(f"more than {self.max_bytes}"), 413,
                                       path, headers={"Connection": "close"})(
                    scope, receive, send)
                return
            messages.append(message)
            if not message.get("more_body", False):
                break

        async def replay() -> Message:
            if messages:
                return messages.pop(0)
            return await receive()

        await self.app(scope, replay, send)
