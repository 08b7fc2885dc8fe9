"""Make the state-file fixture of tests/fixtures/: a realistic fleet built through the
HTTP API in-process, saved by the release that runs this script.

    .venv/bin/python -m tests.support.make_snapshot_fixture OUT_DIR

It writes two files:

- `state-pickle-format3.sqlite`: the SQLite state file (AGV_STATE_PATH) as the service
  leaves it after a clean stop: for every map a snapshot taken part way (at the time this
  script was first run, a pickle of `journal.FleetState`, snapshot format 3) and journal
  operations recorded after it.
- `state-pickle-format3.expected.json`: what the service answers after starting on that
  file — every GET of every map (`GET /v1/maps`; each map, with and without its
  geometry; its routes, reservations, AGVs, closures, one by one too; its clock) and the
  event log a client resuming with `Last-Event-ID: 0` gets (id, type, data as the stream
  sends it). `GET …/routes/{agv_id}/order` is left out: it records the update it sends.

The committed files in tests/fixtures/ were made by the release *before* snapshots became
versioned JSON (issue 24, item 4; see the git history of tests/fixtures/): they are the
proof that a file written by that release still loads. Running the script with a later
release makes a file in that release's format, so it refuses to write over them: give it
another directory.

Every time is given explicitly, so nothing depends on the wall clock (the routes'
`planning_ms` is whatever the search took, and is kept as recorded).
"""

from __future__ import annotations

import json
import sqlite3
import sys
from functools import partial
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from app.api.routes.events import event_payload
from app.core import replay
from tests.support.api import HALL_A
from tests.support.apps import make_app

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
NAME = "state-pickle-format3"
#: Only explicit compactions (below): the number of operations never triggers one.
SETTINGS: dict[str, Any] = {"demo_map": False, "state_compact_ops": 100_000}

#: Row 1 of a 3 × 7 grid with a pocket below node 4 (tests/api/test_make_way.py).
AISLE: dict[str, Any] = {
    "id": "aisle",
    "grid": {"rows": 3, "cols": 7, "blocked_nodes": [8, 9, 10, 12, 13, 14, 15, 16, 19, 20,
                                                      21]},
    "vehicle": {"speed": 1.0, "acceleration": None, "deceleration": None,
                "rotation_time": 1.0, "clearance": 0.5},
    "idle_agvs": "make_way", "no_parking": [17], "make_way_depth": 2,
    "make_way_timeout": 12.5,
}
#: A small graph map with string and integer node ids, one one-way arc.
DEPOT: dict[str, Any] = {
    "id": "depot",
    "nodes": [{"id": "dock", "x": 0.0, "y": 0.0}, {"id": "p1", "x": 3.0, "y": 0.0},
              {"id": "p2", "x": 6.0, "y": 0.0}, {"id": 7, "x": 3.0, "y": 4.0},
              {"id": "charge", "x": 6.0, "y": 4.0}],
    "arcs": [{"from": "dock", "to": "p1"}, {"from": "p1", "to": "p2"},
             {"from": "p1", "to": 7}, {"from": 7, "to": "charge", "length": 3.5},
             {"from": "p2", "to": "charge", "two_way": False}],
    "stations": ["p2"],
}
LINE: dict[str, Any] = {
    "id": "line", "grid": {"rows": 3, "cols": 6}, "execution": "confirmed",
    "vehicle": {"speed": 1.0, "acceleration": None, "deceleration": None,
                "rotation_time": 0.0, "clearance": 0.5, "length": 0.9},
}


def ok(response: Any, status: int = 200) -> Any:
    assert response.status_code == status, (response.request.url, response.text)
    return response.json() if response.content else None


def build(c: TestClient) -> None:
    """Every map with most of what the API can change, up to the snapshot."""
    # hall-a: a timetable grid with a station, routes, a batch, a hold, idle AGVs,
    # progress, a released route, closures (one re-planning what it meets, one reopened).
    ok(c.post("/v1/maps", json={**HALL_A, "stations": [57]}), 201)
    base = "/v1/maps/hall-a"
    steps = {}
    for agv, start, goal in (("A", 1, 57), ("B", 8, 49), ("C", 64, 2)):
        steps[agv] = ok(c.post(f"{base}/routes", json={
            "agv_id": agv, "start": start, "goal": goal, "start_time": 0.0}), 201)["steps"]
    ok(c.post(f"{base}/route-batches", json={"requests": [
        {"agv_id": "W1", "start": 25, "goal": 31, "start_time": 10.0},
        {"agv_id": "W2", "start": 33, "goal": 39, "start_time": 10.0,
         "vehicle": {"speed": 0.8, "acceleration": 1.0, "deceleration": 1.0,
                     "rotation_time": 1.5, "clearance": 0.5}}]}), 201)
    ok(c.post(f"{base}/reservations", json={
        "agv_id": "crew", "node": 30, "start": 100.0, "end": 120.0}), 201)
    ok(c.put(f"{base}/agvs/D", json={"node": 40, "heading": "W", "since": 1000.0}))
    ok(c.post(f"{base}/agvs/A/progress", json={"node": steps["A"][2]["node"], "time": 2.0}))
    ok(c.delete(f"{base}/routes/C"), 204)
    ok(c.post(f"{base}/closures", json={"nodes": [50], "start": 0.0, "replan": True,
                                        "reason": "spill"}), 201)
    ok(c.post(f"{base}/closures", json={"nodes": [44], "start": 0.0, "end": 500.0}), 201)
    ok(c.delete(f"{base}/closures/c-2"), 204)

    # line: a confirmed grid: releases, a late report with a heading, a delay, a
    # breakdown, a VDA 5050 binding with its connection and last error, an order update,
    # the clock, a closure pending on a lane.
    ok(c.post("/v1/maps", json=LINE), 201)
    base = "/v1/maps/line"
    for agv, start, goal in (("X", 7, 12), ("Y", 2, 11), ("Z", 13, 18)):
        ok(c.post(f"{base}/routes", json={"agv_id": agv, "start": start, "goal": goal,
                                          "start_time": 0.0}), 201)
    ok(c.post(f"{base}/agvs/X/progress", json={"node": 8, "time": 1.5, "step": 1,
                                               "heading": 0.0}))
    ok(c.post(f"{base}/agvs/X/delay", json={"until": 9.0}))
    ok(c.post(f"{base}/agvs/Z/delay", json={"until": None}))  # a breakdown
    ok(c.put(f"{base}/agvs/V", json={"node": 1, "heading": "E", "since": 0.0}))
    ok(c.patch(f"{base}/agvs/V", json={"vda5050": {"manufacturer": "acme",
                                                   "serial_number": "A1"}}))
    ok(c.patch(f"{base}/agvs/V", json={"connection": "ONLINE",
                                       "last_error": "validationError: too far"}))
    ok(c.get(f"{base}/routes/Y/order"))
    ok(c.post(f"{base}/clock", json={"time": 3.0}))
    ok(c.post(f"{base}/closures", json={"lanes": [[10, 11]], "start": 0.0}), 201)

    # aisle: idle AGVs make way (a movable AGV moved for a route request).
    ok(c.post("/v1/maps", json=AISLE), 201)
    base = "/v1/maps/aisle"
    ok(c.put(f"{base}/agvs/P", json={"node": 3, "heading": "E", "since": 0.0,
                                     "movable": True}))
    made = ok(c.post(f"{base}/routes", json={"agv_id": "A", "start": 1, "goal": 7,
                                             "start_time": 0.0}), 201)
    assert [m["agv_id"] for m in made["made_way"]] == ["P"], made

    # depot: a graph map with string node ids, a route and a hold.
    ok(c.post("/v1/maps", json=DEPOT), 201)
    base = "/v1/maps/depot"
    ok(c.post(f"{base}/routes", json={"agv_id": "G1", "start": "dock", "goal": "charge",
                                      "start_time": 5.0, "start_heading": "E"}), 201)
    ok(c.post(f"{base}/reservations", json={"agv_id": "gate", "node": 7, "start": 0.0,
                                            "end": None}), 201)


def after_snapshot(c: TestClient) -> None:
    """Changes recorded as journal operations after each map's snapshot."""
    ok(c.post("/v1/maps/hall-a/agvs/B/progress", json={"node": 16, "time": 2.5}))
    ok(c.post("/v1/maps/hall-a/reservations", json={
        "agv_id": "crew", "node": 3, "start": 200.0, "end": 230.0}), 201)
    ok(c.post("/v1/maps/line/agvs/X/delay", json={"until": 12.0}))
    ok(c.post("/v1/maps/line/clock", json={"time": 4.0}))
    ok(c.patch("/v1/maps/aisle/agvs/P", json={"movable": False}))
    ok(c.put("/v1/maps/depot/agvs/G2", json={"node": "p2", "since": 1000.0}))


def compact_all(c: TestClient) -> None:
    """Take every map's snapshot now (what the store does every AGV_STATE_COMPACT_OPS
    operations of a map)."""
    registry = c.app.state.agv.registry  # type: ignore[attr-defined]
    store = getattr(registry.store, "inner", registry.store)  # under the audit log
    for fleet in registry.all():
        store.compact(fleet.map_id, partial(replay.capture, fleet))


def everything(c: TestClient) -> dict[str, Any]:
    """What a client reads of the service: every GET, and each map's event log."""
    out: dict[str, Any] = {"maps": ok(c.get("/v1/maps"))}
    registry = c.app.state.agv.registry  # type: ignore[attr-defined]
    for m in out["maps"]["items"]:
        base = f"/v1/maps/{m['id']}"
        routes = ok(c.get(f"{base}/routes"))
        agvs = ok(c.get(f"{base}/agvs"))
        reservations = ok(c.get(f"{base}/reservations"))
        closures = ok(c.get(f"{base}/closures"))
        fleet = registry.get(m["id"])
        out[m["id"]] = {
            "map": ok(c.get(base)),
            "map_geometry": ok(c.get(f"{base}?include=geometry")),
            "routes": routes,
            "route": {r["agv_id"]: ok(c.get(f"{base}/routes/{r['agv_id']}"))
                      for r in routes["items"]},
            "reservations": reservations,
            "reservation": {w["id"]: ok(c.get(f"{base}/reservations/{w['id']}"))
                            for w in reservations["items"] if w["kind"] == "hold"},
            "agvs": agvs,
            "agv": {a["agv_id"]: ok(c.get(f"{base}/agvs/{a['agv_id']}"))
                    for a in agvs["items"]},
            "clock": ok(c.get(f"{base}/clock")),
            "closures": closures,
            "closure": {x["id"]: ok(c.get(f"{base}/closures/{x['id']}"))
                        for x in closures["items"]},
            "events": [{"id": e.id, "type": e.type,
                        "data": json.loads(event_payload(fleet, e))}
                       for e in fleet.events.since(0)],
        }
    return out


def main(out_dir: Path) -> None:
    path = out_dir / f"{NAME}.sqlite"
    if out_dir.resolve() == FIXTURES and path.exists():
        sys.exit(f"{path} is the committed fixture of the release before: not replaced "
                 "(give another directory)")
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in (path, Path(f"{path}-wal"), Path(f"{path}-shm")):
        stale.unlink(missing_ok=True)
    with TestClient(make_app(state_path=str(path), **SETTINGS)) as c:
        build(c)
        compact_all(c)
        after_snapshot(c)
        live = everything(c)
    with sqlite3.connect(path) as db:  # one file, as small as it gets
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        db.execute("VACUUM")
        db.execute("PRAGMA journal_mode=DELETE")
    Path(f"{path}-wal").unlink(missing_ok=True)
    Path(f"{path}-shm").unlink(missing_ok=True)
    # What a service started on the file answers (on a copy: the fixture stays as made).
    copy = out_dir / f"{NAME}.check.sqlite"
    copy.write_bytes(path.read_bytes())
    try:
        with TestClient(make_app(state_path=str(copy), **SETTINGS)) as c:
            restored = everything(c)
    finally:
        for p in (copy, Path(f"{copy}-wal"), Path(f"{copy}-shm")):
            p.unlink(missing_ok=True)
    assert restored == live, "the restored service answers differently from the live one"
    with sqlite3.connect(path) as db:
        formats = sorted({f for (f,) in db.execute("SELECT format FROM snapshots")})
        counts = db.execute("SELECT (SELECT COUNT(*) FROM snapshots), "
                            "(SELECT COUNT(*) FROM ops)").fetchone()
    (out_dir / f"{NAME}.expected.json").write_text(
        json.dumps(restored, indent=1, sort_keys=True) + "\n")
    print(f"{path}: {path.stat().st_size} bytes, {counts[0]} snapshots (formats "
          f"{formats}), {counts[1]} operations after them")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(Path(sys.argv[1]))
