"""Writes go to the leader: on a follower every `POST`, `PUT`, `PATCH` and `DELETE`, and
`GET …/routes/{agv_id}/order` (it records what it sent), is answered `307` with `Location`
= the leader's AGV_ADVERTISE_URL and the same path and query, so a client repeats it
there, body and Idempotency-Key included; while there is no leader (or this instance, the
leader, lost its database session) `503 /problems/no-leader` with `Retry-After`. Reads are
served here, from the journal as this instance has applied it (app/replica.py)."""

from __future__ import annotations

import re
from collections.abc import Callable

from starlette.types import ASGIApp, Receive, Scope, Send

from app.api.errors import problem_response
from app.replica import ReplicaStatus

__all__ = ["WRITES", "LeaderMiddleware"]

WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})
_ORDER = re.compile(r"^/v1/maps/[^/]+/routes/[^/]+/order$")


def is_write(method: str, path: str) -> bool:
    return method in WRITES or (method == "GET" and _ORDER.match(path) is not None)


class LeaderMiddleware:
    def __init__(self, app: ASGIApp, status: Callable[[], ReplicaStatus]) -> None:
        self.app = app
        self.status = status

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not is_write(scope.get("method", ""),
                                                   scope.get("path", "")):
            await self.app(scope, receive, send)
            return
        status = self.status()
        if status.writable():
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "")
        leader = status.leader_url() if status.role != "leader" else None
        if leader:
            query = scope.get("query_string", b"").decode("latin-1")
            location = leader + path + (f"?{query}" if query else "")
            await send({"type": "http.response.start", "status": 307, "headers": [
                (b"location", location.encode("latin-1")), (b"content-length", b"0")]})
            await send({"type": "http.response.body", "body": b""})
            return
        why = ("this instance lost its database session and takes no writes until it has "
               "read the state back" if status.role == "leader" else
               "no instance leads at the moment (one takes over within seconds)")
        await problem_response("no-leader", f"{why}: retry", 503, path,
                               {"Retry-After": "1"})(scope, receive, send)
