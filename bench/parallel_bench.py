"""Issue 12, item 4: two clients planning on one busy map at once.

    .venv/bin/python bench/parallel_bench.py [--agvs 100] [--rounds 5] [--seconds 3]
                                             [--json out.json]

The issue-2 scenario (warehouse-10-20-10-2-1, 100 AGVs committed, §6 profile), its exact
tables for the station pool warmed first. Then dry-run route requests (random start cell
and time in the traffic, goal a free station) from one thread, and from two threads at
once, for `--seconds` each, the two alternating round by round in one process: requests
done per second, and the ratio two / one (goal ≥ 1.6: the search runs outside the map's
lock with the GIL released, so two searches run side by side on two cores). The machine
has two cores; anything else running on it lowers the ratio.
"""

from __future__ import annotations

import argparse
import contextlib
import random
import statistics
import threading
import time
from typing import Any

from common import (
    HEADINGS,
    PLAN_ERRORS,
    PROFILE_S6,
    commit_background,
    engine_option,
    load,
    need_map,
    new_fleet,
    select_engine,
    stations,
    write_json,
)

MAP = "warehouse-10-20-10-2-1"
TARGET = 1.6


def throughput(fleet: Any, starts: list[int], goals: list[int], horizon: float,
               threads: int, seconds: float, seed: int) -> float:
    """Dry-run requests per second from `threads` clients for `seconds`."""
    done = [0] * threads
    stop = time.perf_counter() + seconds

    def client(k: int) -> None:
        rng = random.Random(seed * 100 + k)
        while time.perf_counter() < stop:
            with contextlib.suppress(PLAN_ERRORS):  # a start held then: a request too
                fleet.plan(f"probe-{k}", rng.choice(starts), rng.choice(goals),
                           round(rng.uniform(0.0, horizon), 3), rng.choice(HEADINGS),
                           dry_run=True)
            done[k] += 1

    workers = [threading.Thread(target=client, args=(k,)) for k in range(threads)]
    began = time.perf_counter()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return sum(done) / (time.perf_counter() - began)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agvs", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json")
    engine_option(ap)
    args = ap.parse_args()
    ran = select_engine(args.engine)
    need_map(MAP)
    wmap = load(MAP)
    rng = random.Random(args.seed)
    pool = stations(wmap, 200, rng)
    starts = [n for n in wmap.node_ids if n not in set(pool)]
    fleet = new_fleet("parallel-bench", wmap, PROFILE_S6, engine=ran)
    goals = list(pool)
    commit_background(fleet, args.agvs, rng, list(starts), goals)
    for goal in goals:  # warm: the tables are not what is measured
        fleet.cache.get(wmap, PROFILE_S6, "exact", wmap.index(goal), ran)
    horizon = 0.5 * args.agvs
    rates: dict[int, list[float]] = {1: [], 2: []}
    for r in range(args.rounds):
        for threads in (1, 2):
            rates[threads].append(throughput(fleet, starts, goals, horizon, threads,
                                             args.seconds, args.seed + r))
    med = {k: statistics.median(v) for k, v in rates.items()}
    ratio = med[2] / med[1]
    print(f"{MAP}, {args.agvs} AGVs committed, engine {ran}: dry-run requests per second")
    print("| clients | median | min | max |")
    print("|---|---|---|---|")
    for k in (1, 2):
        print(f"| {k} | {med[k]:.0f} | {min(rates[k]):.0f} | {max(rates[k]):.0f} |")
    print(f"two / one = {ratio:.2f} (goal ≥ {TARGET})")
    write_json(args.json, {"engine": ran.name, "agvs": args.agvs, "rounds": args.rounds,
                           "seconds": args.seconds, "rates": rates, "median": med,
                           "ratio": ratio, "target": TARGET, "ok": ratio >= TARGET})


if __name__ == "__main__":
    main()
