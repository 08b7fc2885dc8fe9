"""HTTP benchmark (issue 3): a real uvicorn, keep-alive httpx clients from several threads.

Measures requests/s and p50/p99 latency of `GET /healthz`, `POST …/routes` with
`dry_run`, and committing `POST …/routes` (each commit followed by a DELETE of the route,
not timed, so the map stays empty) on the demo map `paper-8x8`, all in one run, and prints
the ratio route/healthz. Usage: `.venv/bin/python bench/http_bench.py [--seconds 5]
[--threads 4]`.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.client import AgvClient  # noqa: E402
from tests.support.serving import ServiceProcess, free_port  # noqa: E402

MAP = "paper-8x8"


def load(url: str, threads: int, seconds: float,
         make: Callable[[AgvClient, int, random.Random], Callable[[], None]]
         ) -> tuple[float, list[float]]:
    """Requests/s and latencies (ms) of `make(client, thread, rng)()` from `threads` threads."""
    latencies: list[list[float]] = [[] for _ in range(threads)]
    stop = time.perf_counter() + seconds

    def worker(k: int) -> None:
        rng = random.Random(k)
        with AgvClient(url) as client:
            call = make(client, k, rng)
            while time.perf_counter() < stop:
                t = time.perf_counter()
                call()
                latencies[k].append((time.perf_counter() - t) * 1000)

    pool = [threading.Thread(target=worker, args=(k,)) for k in range(threads)]
    t0 = time.perf_counter()
    for th in pool:
        th.start()
    for th in pool:
        th.join()
    elapsed = time.perf_counter() - t0
    flat = sorted(x for lat in latencies for x in lat)
    return len(flat) / elapsed, flat


def healthz(client: AgvClient, k: int, rng: random.Random) -> Callable[[], None]:
    return lambda: client.healthz() and None


def dry_route(client: AgvClient, k: int, rng: random.Random) -> Callable[[], None]:
    def call() -> None:
        client.plan_route(MAP, f"bench-{k}", rng.randint(1, 64), rng.randint(1, 64), 0.0,
                          None, dry_run=True)
    return call


def commit_route(client: AgvClient, k: int, rng: random.Random) -> Callable[[], None]:
    agv = f"bench-commit-{k}"

    def call() -> None:
        client.plan_route(MAP, agv, 1 + 8 * k % 64, 64 - 8 * k % 64, 0.0, None)
        client.release_route(MAP, agv)
    return call


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--threads", type=int, default=4)
    args = parser.parse_args()
    port = free_port()
    service = ServiceProcess([str(ROOT / ".venv/bin/agv-planner"), "serve"],
                             {"AGV_HOST": "127.0.0.1", "AGV_PORT": str(port)}, port)
    try:
        url = service.wait()
        rows = []
        for name, make in (("GET /healthz", healthz),
                           ("POST routes, dry_run", dry_route),
                           ("POST routes + DELETE (commit)", commit_route)):
            rate, lat = load(url, args.threads, args.seconds, make)
            rows.append((name, rate, statistics.median(lat), lat[int(0.99 * (len(lat) - 1))]))
    finally:
        service.stop()
    base = rows[0][1]
    print(f"paper-8x8, {args.threads} threads, {args.seconds:.0f} s each, keep-alive httpx")
    print("| request | req/s | p50 ms | p99 ms | req/s ÷ healthz |")
    print("|---|---:|---:|---:|---:|")
    for name, rate, p50, p99 in rows:
        print(f"| {name} | {rate:.0f} | {p50:.2f} | {p99:.2f} | {rate / base:.2f} |")


if __name__ == "__main__":
    main()
