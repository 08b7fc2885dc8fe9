"""Kill -9 in the middle of a burst: a real `agv-planner serve` with AGV_STATE_PATH (and
again with AGV_STATE_URL, a real PostgreSQL), 6 client threads committing routes (and
holds) at once, the process killed with SIGKILL while they run, then started again on the
same state. Every change that was answered is
there exactly as answered; a change in flight is there wholly or not at all (a route with
every one of its windows, or nothing of it); the independent checker finds no conflict;
and the restarted service goes on planning around what it restored."""

from __future__ import annotations

import random
import signal
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.support.apps import free_port, server_env, subprocess_server

SIZE = 16
MAP_ID = "kill-16"
THREADS = 6


def requests(seed: int = 9) -> list[dict[str, Any]]:
    rng = random.Random(seed)
    nodes = list(range(1, SIZE * SIZE + 1))
    goals = rng.sample(nodes, 150)
    free = sorted(set(nodes) - set(goals))
    return [{"agv_id": f"agv-{i:03d}", "start": rng.choice(free), "goal": goals[i],
             "start_time": round(rng.uniform(0.0, 20.0), 3)} for i in range(150)]


@pytest.mark.slow
def test_kill_9_loses_no_answered_change_and_half_writes_nothing(
        state_store: dict[str, str]) -> None:
    port = free_port()
    store = {f"AGV_{k.upper()}": v for k, v in state_store.items()}  # the file, or the URL
    env = server_env(AGV_PORT=str(port), AGV_HOST="127.0.0.1", AGV_LOG_LEVEL="warning",
                     **store, AGV_DEMO_MAP="false",
                     AGV_STATE_COMPACT_OPS="25",  # snapshots happen during the burst too
                     AGV_PLANNING_MAX_EXPANSIONS="5000", AGV_PLANNING_MAX_SECONDS="60")
    answered: dict[str, Any] = {}
    holds: dict[str, Any] = {}
    with subprocess_server(["agv-planner", "serve"], port, env) as (url, proc):
        assert httpx.post(f"{url}/v1/maps", json={"id": MAP_ID, "grid": {
            "rows": SIZE, "cols": SIZE}}).status_code == 201
        todo = requests()
        stop = threading.Event()

        def work(chunk: list[dict[str, Any]]) -> None:
            with httpx.Client(base_url=url, timeout=30) as c:
                for req in chunk:
                    if stop.is_set():
                        return
                    try:
                        r = c.post(f"/v1/maps/{MAP_ID}/routes", json=req)
                        if r.status_code == 201:
                            answered[req["agv_id"]] = r.json()
                        k = int(req["agv_id"][4:])
                        h = c.post(f"/v1/maps/{MAP_ID}/reservations", json={
                            "agv_id": f"crew-{k}", "node": req["start"],
                            "start": 500.0 + 2 * k, "end": 501.0 + 2 * k})
                        if h.status_code == 201:
                            holds[h.json()["id"]] = h.json()
                    except httpx.HTTPError:
                        return  # the server is gone

        threads = [threading.Thread(target=work, args=(todo[t::THREADS],))
                   for t in range(THREADS)]
        for t in threads:
            t.start()
        deadline = time.monotonic() + 60
        while len(answered) < 40 and time.monotonic() < deadline:
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        stop.set()
        for t in threads:
            t.join(timeout=30)
        proc.wait(timeout=10)
    assert len(answered) >= 40 and holds

    port = free_port()
    env["AGV_PORT"] = str(port)
    with subprocess_server(["agv-planner", "serve"], port, env) as (url, _), \
            httpx.Client(base_url=url, timeout=30) as c:
        listed = c.get(f"/v1/maps/{MAP_ID}/routes").json()["items"]
        routes = {r["agv_id"]: r for r in listed}
        windows = c.get(f"/v1/maps/{MAP_ID}/reservations").json()["items"]
        # Every answered route is there as answered.
        for agv, route in answered.items():
            assert agv in routes, f"{agv} was answered 201 but is gone"
            assert routes[agv]["steps"] == route["steps"], agv
        ids = {w["id"] for w in windows}
        assert set(holds) <= ids, "an answered hold is gone"
        # Routes in flight at the kill: wholly there (one window per step) or not.
        per_agv: dict[str, int] = {}
        for w in windows:
            per_agv[w["agv_id"]] = per_agv.get(w["agv_id"], 0) + 1
        for agv, route in routes.items():
            assert per_agv.get(agv) == len(route["steps"]), agv
        assert {a for a in per_agv if not a.startswith("crew-")} == set(routes)
        # Nothing conflicts (the planner's checker of the API: a fresh route through
        # everything is refused or planned around it; the independent check follows).
        geometry = c.get(f"/v1/maps/{MAP_ID}?include=geometry").json()
        r = c.post(f"/v1/maps/{MAP_ID}/routes", json={
            "agv_id": "after", "start": 1, "goal": SIZE * SIZE, "start_time": 0.0})
        assert r.status_code in (201, 409), r.text
    _check_conflicts(geometry, list(routes.values()))


def _check_conflicts(geometry: dict[str, Any], routes: list[dict[str, Any]]) -> None:
    from tests.support import checker

    nodes = {n["id"]: (n["x"], n["y"]) for n in geometry["nodes"]}
    arcs: dict[tuple[Any, Any], float] = {}
    for arc in geometry["arcs"]:
        arcs[(arc["from"], arc["to"])] = arc["length"]
        if arc["two_way"]:
            arcs[(arc["to"], arc["from"])] = arc["length"]
    degrees = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0, None: None}
    plain = [{"agv_id": r["agv_id"], "start_time": r["start_time"],
              "steps": [{"node": s["node"], "atime": s["atime"], "dtime": s["dtime"],
                         "tNode": s["tNode"], "heading_in": degrees[s["heading_in"]],
                         "heading_out": degrees[s["heading_out"]]} for s in r["steps"]]}
             for r in routes]
    assert checker.find_conflicts(checker.PlainMap(nodes, arcs), geometry["vehicle"],
                                  plain, []) == []


def test_serve_refuses_a_state_file_it_cannot_read(tmp_path: Path) -> None:
    import subprocess

    state = tmp_path / "state.db"
    state.write_bytes(b"\x00garbage\x00" * 512)
    before = state.read_bytes()
    done = subprocess.run(["agv-planner", "serve", "--port", str(free_port())],
                          env=server_env(AGV_STATE_PATH=str(state)), capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert f"the state file {state} cannot be read back" in done.stderr
    assert state.read_bytes() == before
