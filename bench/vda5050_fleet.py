"""VDA 5050 fleet benchmark (issue 22): virtual AGVs of npm vda-5050-lib 1.4.0 on
mosquitto, driven by the bridge (`agv-planner vda5050`) through a real `agv-planner
serve`, doing random errands on a confirmed grid for a given time.

    .venv/bin/python bench/vda5050_fleet.py [--agvs 20] [--size 10] [--seconds 120]
                                            [--seed 1] [--json FILE]

Measures: errands done; the minimum distance between two vehicles' reported positions
(states and visualization, every 0.1 s); the time from a release in the service (its
`route.advanced` event, as a client of the event stream receives it) to the vehicle's
state that shows the released node in its order (p50/p99), and the part of it up to the
bridge's order update on the broker; and how often a vehicle stood at the end of its base
(not driving, only unreleased nodes left) while the service had already released more to
it — an update it was due and did not have yet.
Needs mosquitto and `npm ci` in tests/vda5050/agvs (make test does it).
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.client import AgvClient, ApiError  # noqa: E402
from tests.vda5050.fleet import Floor, grid_spec  # noqa: E402
from tests.vda5050.harness import mosquitto_path, npm_ready  # noqa: E402


class Releases:
    """The map's event stream: each AGV's current orderId (its commit event's id) and
    every release (`route.advanced`) with the time it arrived."""

    def __init__(self, url: str, map_id: str) -> None:
        self.order: dict[str, str] = {}
        self.advanced: list[tuple[float, str, str, int]] = []  # time, agv, order, step
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, args=(url, map_id), daemon=True)
        self.thread.start()

    def _run(self, url: str, map_id: str) -> None:
        with AgvClient(url) as api:
            for event in api.stream_events(map_id, timeout=600):
                if self.stop.is_set():
                    return
                data = event.data if isinstance(event.data, dict) else {}
                agv = data.get("agv_id")
                with self.lock:
                    if event.type == "route.committed" and agv:
                        self.order[agv] = f"{agv}-{event.id}"
                    elif event.type == "route.advanced" and agv in self.order:
                        self.advanced.append((time.time(), agv, self.order[agv],
                                              int(data["released_until"])))


def shows(state: dict[str, Any], order: str, step: int) -> bool:
    """The vehicle's state has the step released in that order (or has passed it)."""
    if state.get("orderId") != order:
        return False
    if int(state.get("lastNodeSequenceId", -1)) >= 2 * step:
        return True
    return any(n.get("sequenceId") == 2 * step and n.get("released")
               for n in state.get("nodeStates") or [])


def first_after(items: list[tuple[float, dict[str, Any]]], at: float, test: Any
                ) -> float | None:
    return next((t - at for t, body in items if t >= at and test(body)), None)


def releases_step(message: dict[str, Any], order: str, step: int) -> bool:
    """An order message that releases the step in that order."""
    return message.get("orderId") == order and any(
        n["sequenceId"] == 2 * step and n["released"] for n in message["nodes"])


def analyse(releases: Releases, states: list[tuple[float, str, dict[str, Any]]],
            orders: list[tuple[float, str, dict[str, Any]]]) -> dict[str, Any]:
    by_agv: dict[str, list[tuple[float, dict[str, Any]]]] = {}
    for at, serial, body in states:
        by_agv.setdefault(serial, []).append((at, body))
    sent: dict[str, list[tuple[float, dict[str, Any]]]] = {}
    for at, serial, body in orders:
        sent.setdefault(serial, []).append((at, body))
    latencies, to_publish = [], []
    for at, agv, order, step in releases.advanced:
        found = first_after(by_agv.get(agv, []), at, lambda b, o=order, k=step: shows(b, o, k))
        if found is not None:
            latencies.append(found)
        # The first message that released the step, whenever it came: the event may reach
        # this client after the bridge has published already (then the figure is < 0).
        published = next((t - at for t, m in sent.get(agv, [])
                          if releases_step(m, order, step)), None)
        if published is not None:
            to_publish.append(published)
    # Stood at the end of its base while the service had released more: per (order,
    # node) once.
    due: set[tuple[str, int]] = set()
    stops: set[tuple[str, int]] = set()
    released: dict[str, list[tuple[float, int]]] = {}
    for at, _agv, order, step in releases.advanced:
        released.setdefault(order, []).append((at, step))
    for serial, items in by_agv.items():
        for t, body in items:
            nodes = body.get("nodeStates") or []
            if body.get("driving") or not nodes or any(n.get("released") for n in nodes):
                continue
            order = body.get("orderId", "")
            here = int(body.get("lastNodeSequenceId", 0)) // 2
            stops.add((order, here))
            if any(at < t and step > here for at, step in released.get(order, [])):
                due.add((order, here))
        del serial
    lat = sorted(latencies)

    def pct(values: list[float], q: float) -> float | None:
        ordered = sorted(values)
        return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else None

    return {"releases": len(releases.advanced), "measured": len(lat),
            "release_to_vehicle_p50_s": pct(lat, 0.5),
            "release_to_vehicle_p99_s": pct(lat, 0.99),
            "release_to_vehicle_mean_s": statistics.fmean(lat) if lat else None,
            # The part up to the bridge's order update on the broker (service + bridge).
            "release_to_publish_p50_s": pct(to_publish, 0.5),
            "release_to_publish_p99_s": pct(to_publish, 0.99),
            "base_end_stops": len(stops), "base_end_stops_update_due": len(due)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agvs", type=int, default=20)
    parser.add_argument("--size", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    missing = "mosquitto is not installed" if mosquitto_path() is None else npm_ready()
    if missing:
        raise SystemExit(f"vda5050_fleet: {missing}")
    rng = random.Random(args.seed)
    nodes = list(range(1, args.size * args.size + 1))
    starts = dict(zip([f"V{i:02d}" for i in range(args.agvs)], rng.sample(nodes, args.agvs),
                      strict=True))
    floor = Floor(grid_spec("bench", args.size, args.size, []), starts)
    floor.start()
    releases = Releases(floor.service.url, floor.map_id)
    stands = dict(starts)  # where each AGV is or is going
    busy: dict[str, int] = {}
    done = refused = 0
    began = time.monotonic()
    try:
        while time.monotonic() - began < args.seconds:
            for agv in sorted(busy):
                if floor.done(agv):
                    del busy[agv]
                    done += 1
            for agv in starts:
                if agv in busy:
                    continue
                free = [n for n in nodes if n not in stands.values()]
                goal = rng.choice(free)
                try:
                    floor.errand(agv, goal)
                except ApiError:
                    refused += 1
                    continue
                stands[agv] = goal
                busy[agv] = goal
            time.sleep(0.1)
        elapsed = time.monotonic() - began
        with floor.observer.lock:
            states = list(floor.observer.timed_states)
            orders = list(floor.observer.timed_orders)
        with releases.lock:
            result = {"agvs": args.agvs, "grid": f"{args.size}x{args.size}",
                      "seconds": round(elapsed, 1), "errands_done": done,
                      "errands_refused": refused,
                      "min_separation_m": floor.observer.min_separation(),
                      **analyse(releases, states, orders)}
    finally:
        releases.stop.set()
        floor.stop()
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
