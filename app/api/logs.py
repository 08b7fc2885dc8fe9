"""Structured logs: one JSON object per line, on standard error.

    agv.access   one line per HTTP request: method, path, route template, status, ms, key id
    agv.audit    one line per change: what (the journal's operation), which map, key id
    app, uvicorn everything else (start, restore, errors), as JSON too

The key id is a short digest of the API key a request carried (`-` without one), never
the key itself. The audit log is a journal in front of the state store, so it sees every
change exactly once, whether or not AGV_STATE_PATH is set, and only changes that succeeded.
"""

from __future__ import annotations

import hashlib
import json
import logging
import logging.config
import time
from collections.abc import Callable
from contextvars import ContextVar
from typing import Any

from app.core.journal import FleetState, Store

__all__ = ["CALLER", "AuditJournal", "JsonFormatter", "configure", "key_id", "log_access"]

#: The key id of the request being served (set by the metrics middleware).
CALLER: ContextVar[str] = ContextVar("caller", default="-")

access_log = logging.getLogger("agv.access")
audit_log = logging.getLogger("agv.audit")


def key_id(authorization: bytes) -> str:
    """A short digest naming the caller's API key without revealing it."""
    return hashlib.sha256(authorization).hexdigest()[:16] if authorization else "-"


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        line: dict[str, Any] = {
            "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
            + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(),
            "logger": record.name,
            "msg": record.getMessage(),
        }
        line.update(getattr(record, "fields", {}))
        if record.exc_info:
            line["exc"] = self.formatException(record.exc_info)
        return json.dumps(line, default=str, ensure_ascii=False)


def configure(level: str) -> None:
    """JSON lines for the service's loggers and uvicorn's (its own access log is off:
    agv.access replaces it)."""
    logging.config.dictConfig({
        "version": 1,
        "disable_existing_loggers": False,
        "formatters": {"json": {"()": JsonFormatter}},
        "handlers": {"stderr": {"class": "logging.StreamHandler", "formatter": "json",
                                "stream": "ext://sys.stderr"}},
        "loggers": {name: {"handlers": ["stderr"], "level": level.upper(), "propagate": False}
                    for name in ("agv", "app", "uvicorn", "uvicorn.error")},
    })


def log_access(method: str, path: str, route: str, status: int, seconds: float) -> None:
    if access_log.isEnabledFor(logging.INFO):
        access_log.info("%s %s %d", method, path, status, extra={"fields": {
            "method": method, "path": path, "route": route, "status": status,
            "ms": round(seconds * 1000, 3), "key_id": CALLER.get()}})


class AuditJournal:
    """The state store with an audit line for every change recorded through it."""

    def __init__(self, inner: Store) -> None:
        self.inner = inner

    def record(self, map_id: str, op: str, args: dict[str, Any]) -> None:
        self.inner.record(map_id, op, args)  # first: only what was recorded is audited
        if audit_log.isEnabledFor(logging.INFO):
            fields = {"op": op, "map": map_id, "key_id": CALLER.get()}
            fields.update({k: v for k, v in args.items()
                           if k in ("agv", "agvs", "holder", "node", "id", "time")})
            audit_log.info("%s on %s", op, map_id, extra={"fields": fields})

    def attach(self, map_id: str, capture: Callable[[], FleetState]) -> None:
        self.inner.attach(map_id, capture)

    def forget(self, map_id: str) -> None:
        self.inner.forget(map_id)
        if audit_log.isEnabledFor(logging.INFO):
            audit_log.info("map.remove on %s", map_id, extra={"fields": {
                "op": "map.remove", "map": map_id, "key_id": CALLER.get()}})

    def close(self) -> None:
        self.inner.close()
