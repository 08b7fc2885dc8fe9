"""Durability through the API (AGV_STATE_PATH, app/storage.py): a restarted service answers
every GET as before — maps, routes with their execution state, reservations (holds
pending or active), idle AGVs, the clock — and its event ids go on increasing; snapshots
replace the operations without changing what is restored; a removed map stays removed; a
file it cannot read back stops it and is left as it was; a failed write answers 503 and
takes no later change."""

from __future__ import annotations

import hashlib
import sqlite3
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.storage import StateUnreadable
from tests.support.api import HALL_A, assert_problem
from tests.support.apps import make_app


def everything(c: TestClient) -> dict[str, Any]:
    """What a client can read of the service (the demo map included)."""
    out: dict[str, Any] = {"maps": c.get("/v1/maps").json()}
    for m in out["maps"]["items"]:
        base = f"/v1/maps/{m['id']}"
        out[m["id"]] = {
            "map": c.get(f"{base}?include=geometry").json(),
            "routes": c.get(f"{base}/routes").json(),
            "reservations": c.get(f"{base}/reservations").json(),
            "agvs": c.get(f"{base}/agvs").json(),
            "clock": c.get(f"{base}/clock").json(),
            "closures": c.get(f"{base}/closures").json(),
        }
    return out


def events(c: TestClient, map_id: str) -> list[tuple[int, str]]:
    """The events a client resuming with `Last-Event-ID: 0` would get (ids and types)."""
    fleet = c.app.state.agv.registry.get(map_id)  # type: ignore[attr-defined]
    return [(e.id, e.type) for e in fleet.events.since(0)]


def busy(c: TestClient) -> None:
    """A timetable map and a confirmed one, with every kind of change."""
    assert c.post("/v1/maps", json={**HALL_A, "stations": [57]}).status_code == 201
    steps = {}
    for agv, start, goal in (("A", 1, 57), ("B", 8, 49), ("C", 64, 2)):
        r = c.post("/v1/maps/hall-a/routes", json={"agv_id": agv, "start": start,
                                                   "goal": goal, "start_time": 0.0})
        assert r.status_code == 201, r.text
        steps[agv] = r.json()["steps"]
    assert c.post("/v1/maps/hall-a/reservations", json={
        "agv_id": "crew", "node": 30, "start": 100.0, "end": 120.0}).status_code == 201
    assert c.put("/v1/maps/hall-a/agvs/D", json={"node": 40, "since": 1000.0}
                 ).status_code == 200
    assert c.post("/v1/maps/hall-a/agvs/A/progress",
                  json={"node": steps["A"][2]["node"]}).status_code == 200
    assert c.delete("/v1/maps/hall-a/routes/C").status_code == 204
    conf = {"id": "line", "grid": {"rows": 3, "cols": 6}, "execution": "confirmed",
            "vehicle": {"speed": 1.0, "acceleration": None, "deceleration": None,
                        "rotation_time": 0.0, "clearance": 0.5}}
    assert c.post("/v1/maps", json=conf).status_code == 201
    for agv, start, goal in (("X", 7, 12), ("Y", 2, 11)):
        r = c.post("/v1/maps/line/routes", json={"agv_id": agv, "start": start,
                                                 "goal": goal, "start_time": 0.0})
        assert r.status_code == 201, r.text
    assert c.post("/v1/maps/line/agvs/X/progress",
                  json={"node": 8, "time": 1.5, "step": 1}).status_code == 200
    assert c.post("/v1/maps/line/agvs/X/delay", json={"until": 9.0}).status_code == 200
    assert c.get("/v1/maps/line/routes/Y/order").status_code == 200
    assert c.post("/v1/maps/line/clock", json={"time": 3.0}).status_code == 200
    # Closures: one re-planning what it meets, one reopened, one pending on a lane.
    r = c.post("/v1/maps/hall-a/closures", json={"nodes": [50], "start": 0.0,
                                                 "replan": True})
    assert r.status_code == 201, r.text
    assert c.post("/v1/maps/hall-a/closures", json={"nodes": [44], "start": 0.0,
                                                    "end": 500.0}).status_code == 201
    assert c.delete("/v1/maps/hall-a/closures/c-2").status_code == 204
    assert c.post("/v1/maps/line/closures", json={"lanes": [[10, 11]], "start": 0.0}
                  ).status_code == 201


def snapshot_count(store: dict[str, str]) -> int:
    if "state_path" in store:
        with sqlite3.connect(store["state_path"]) as db:
            return int(db.execute("SELECT COUNT(*) FROM snapshots").fetchone()[0])
    import psycopg

    with psycopg.connect(store["state_url"]) as db:
        row = db.execute("SELECT COUNT(*) FROM agv_snapshots").fetchone()
        return int(row[0]) if row else 0


@pytest.mark.parametrize("compact_ops", [5000, 3])
def test_a_restarted_service_answers_every_get_as_before(state_store: dict[str, str],
                                                         compact_ops: int) -> None:
    with TestClient(make_app(**state_store, state_compact_ops=compact_ops)) as c:
        busy(c)
        before = everything(c)
        log = events(c, "line")
    if compact_ops == 3:  # every map was snapshotted at least once
        assert snapshot_count(state_store) >= 2
    with TestClient(make_app(**state_store, state_compact_ops=compact_ops)) as c:
        assert everything(c) == before
        assert events(c, "line") == log
        r = c.post("/v1/maps/hall-a/routes", json={"agv_id": "E", "start": 5, "goal": 6,
                                                   "start_time": 200.0})
        assert r.status_code == 201
        assert c.post("/v1/maps/line/reservations", json={
            "agv_id": "crew", "node": 18, "start": 50.0, "end": 60.0}).status_code == 201
        assert events(c, "line")[: len(log)] == log
        assert events(c, "line")[-1][0] == log[-1][0] + 1  # ids go on, never reused
        after = everything(c)
    with TestClient(make_app(**state_store)) as c:
        assert everything(c) == after


def test_a_removed_map_stays_removed_and_the_demo_map_is_not_doubled(
        state_store: dict[str, str]) -> None:
    with TestClient(make_app(**state_store)) as c:
        assert c.post("/v1/maps", json=HALL_A).status_code == 201
        assert c.delete("/v1/maps/hall-a").status_code == 204
        assert c.post("/v1/maps", json={**HALL_A, "grid": {"rows": 4, "cols": 4}}
                      ).status_code == 201
    with TestClient(make_app(**state_store)) as c:
        maps = {m["id"]: m for m in c.get("/v1/maps").json()["items"]}
        assert sorted(maps) == ["hall-a", "paper-8x8"]
        assert maps["hall-a"]["node_count"] == 16


@pytest.mark.parametrize("content", [b"this is not a database" * 100, b""])
def test_an_unreadable_state_file_stops_the_service_and_is_left_as_it_was(
    tmp_path: Path, content: bytes
) -> None:
    path = tmp_path / "state.db"
    if content:
        path.write_bytes(content)
    else:  # a real state file, damaged: a page of its operations overwritten
        with TestClient(make_app(state_path=str(path))) as c:
            for i in range(40):
                c.post("/v1/maps/paper-8x8/reservations", json={
                    "agv_id": "crew", "node": 1 + i, "start": 0.0, "end": 1.0})
        data = bytearray(path.read_bytes())
        data[4096:8192] = b"\xff" * 4096
        path.write_bytes(bytes(data))
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    with pytest.raises(StateUnreadable, match="cannot be read back"):
        make_app(state_path=str(path))
    assert hashlib.sha256(path.read_bytes()).hexdigest() == digest


def test_a_failed_write_answers_503_and_takes_no_later_change(tmp_path: Path) -> None:
    app = make_app(state_path=str(tmp_path / "state.db"))
    with TestClient(app) as c:
        app.state.agv.registry.store.inner._db.close()  # the disk is gone
        r = c.post("/v1/maps/paper-8x8/reservations", json={
            "agv_id": "crew", "node": 5, "start": 0.0, "end": 1.0})
        body = assert_problem(r, 503, "state-store-failed")
        assert "restart" in body["detail"] and r.headers["Retry-After"]
        r = c.post("/v1/maps", json=HALL_A)
        assert_problem(r, 503, "state-store-failed")
        assert c.get("/v1/maps/hall-a").status_code == 404
