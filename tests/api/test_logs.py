"""Structured logs (app/api/logs.py): an access line per request (route template, status,
time, key id), an audit line per change (what, which map, key id) and none for what
changes nothing or fails; the API key itself never appears; `agv-planner serve` writes
JSON lines."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import time
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from app.api.logs import JsonFormatter, key_id
from tests.support.apps import free_port, make_app, server_env

KEY = "s3cret-key-value"


def fields(caplog: pytest.LogCaptureFixture, logger: str) -> list[dict[str, Any]]:
    return [dict(r.fields) for r in caplog.records if r.name == logger]  # type: ignore[attr-defined]


def test_access_and_audit_lines(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="agv")
    auth = {"Authorization": f"Bearer {KEY}"}
    with TestClient(make_app(api_keys=[KEY])) as c:
        route = {"agv_id": "A", "start": 1, "goal": 8, "start_time": 0.0}
        assert c.post("/v1/maps/paper-8x8/routes", json={**route, "dry_run": True},
                      headers=auth).status_code == 200
        assert c.post("/v1/maps/paper-8x8/routes", json=route, headers=auth).status_code == 201
        assert c.post("/v1/maps/paper-8x8/routes", json={**route, "agv_id": "B"},
                      headers=auth).status_code == 409
        assert c.delete("/v1/maps/paper-8x8/routes/A", headers=auth).status_code == 204
    me = key_id(f"Bearer {KEY}".encode())
    access = fields(caplog, "agv.access")
    assert [(a["method"], a["route"], a["status"]) for a in access] == [
        ("POST", "/v1/maps/{map_id}/routes", 200), ("POST", "/v1/maps/{map_id}/routes", 201),
        ("POST", "/v1/maps/{map_id}/routes", 409),
        ("DELETE", "/v1/maps/{map_id}/routes/{agv_id}", 204)]
    assert all(a["key_id"] == me and a["ms"] >= 0 for a in access)
    audit = fields(caplog, "agv.audit")
    ops = [(a["op"], a["map"], a.get("agv")) for a in audit]
    assert ("route.commit", "paper-8x8", "A") in ops and ("route.release", "paper-8x8", "A") in ops
    assert len([o for o in ops if o[2] == "B"]) == 0  # refused: nothing changed
    assert all(a["key_id"] == me for a in audit if a["op"] != "map.add")
    assert KEY not in caplog.text


def test_the_formatter_writes_one_json_object_per_line() -> None:
    record = logging.LogRecord("agv.audit", logging.INFO, __file__, 1, "hold.add on %s",
                               ("m",), None)
    record.fields = {"op": "hold.add", "map": "m"}
    line = json.loads(JsonFormatter().format(record))
    assert line["msg"] == "hold.add on m" and line["op"] == "hold.add"
    assert line["level"] == "info" and line["ts"].endswith("Z")


def test_serve_writes_json_lines() -> None:
    port = free_port()
    env = server_env(AGV_PORT=str(port), AGV_API_KEYS=KEY, AGV_LOG_LEVEL="info")
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                httpx.get(f"{url}/healthz", timeout=1)
                break
            except httpx.HTTPError:
                time.sleep(0.1)
        r = httpx.post(f"{url}/v1/maps/paper-8x8/reservations", json={
            "agv_id": "crew", "node": 3, "start": 0.0, "end": 1.0},
            headers={"Authorization": f"Bearer {KEY}"})
        assert r.status_code == 201
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert {"agv.access", "agv.audit"} <= {line["logger"] for line in lines}
    assert any(line.get("op") == "hold.add" for line in lines)
    assert KEY not in out
