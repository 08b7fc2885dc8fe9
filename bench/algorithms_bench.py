"""Issue 5 (2), the paper's algorithm vs ours: prioritized planning of 25 / 50 / 100 AGVs.

    .venv/bin/python bench/algorithms_bench.py [--counts 25,50,100] [--json out.json]

warehouse-10-20-10-2-1 (../shared/maps), §6 profile. Per count one seeded instance: AGVs
at distinct random free cells, all asking at t = 0 with a random heading, each to its own
station (open-floor cells, common.parking_cells) where it then parks. They are planned
and committed one after another (the order is the priority) on a fresh fleet, once with
`paper` (the paper's rules, its heuristic eq. 11, validated before commit) and once with
`sipp` (ours, exact heuristic). Delay: arrival minus start minus the AGV's optimal travel
time on the empty map (sipp, no other vehicles), over the AGVs that algorithm routed.
"""

from __future__ import annotations

import argparse
import random
import time
from typing import Any

from common import (
    HEADINGS,
    PROFILE_S6,
    NoRoute,
    PlanningBudgetExceeded,
    RouteRejected,
    fmt,
    load,
    mean,
    need_map,
    new_fleet,
    parking_cells,
    pct,
    profile_text,
    write_json,
)

MAP = "warehouse-10-20-10-2-1"
VARIANTS = (("paper", "paper"), ("sipp", "exact"))


def instance(wmap: Any, count: int, seed: int) -> list[tuple[int, int, str]]:
    rng = random.Random(f"{seed}-{count}")
    park = parking_cells(wmap)
    goals = rng.sample(park, count)
    others = [n for n in wmap.node_ids if n not in set(park)]
    starts = rng.sample(others, count)
    return [(s, g, rng.choice(HEADINGS)) for s, g in zip(starts, goals, strict=True)]


def run(counts: list[int], seed: int = 5) -> dict[str, Any]:
    need_map(MAP)
    wmap = load(MAP)
    empty = new_fleet("empty", wmap, PROFILE_S6)
    results = []
    for count in counts:
        agvs = instance(wmap, count, seed)
        free = [empty.plan("x", s, g, 0.0, h, dry_run=True).arrival_time for s, g, h in agvs]
        per_agent: dict[str, dict[int, float]] = {}
        rows_here = []
        for algorithm, heuristic in VARIANTS:
            fleet = new_fleet(f"{algorithm}-{count}", wmap, PROFILE_S6, empty.cache)
            routed, refused, no_route, budget = 0, 0, 0, 0
            delays, ms = [], []
            mine: dict[int, float] = per_agent.setdefault(algorithm, {})
            refusals: list[str] = []
            began = time.perf_counter()
            for k, (s, g, h) in enumerate(agvs):
                t0 = time.perf_counter()
                try:
                    route = fleet.plan(f"agv-{k}", s, g, 0.0, h, algorithm, heuristic)
                except RouteRejected as exc:
                    refused += 1
                    refusals.append(exc.detail[:160])
                    continue
                except NoRoute:
                    no_route += 1
                    continue
                except PlanningBudgetExceeded:
                    budget += 1
                    continue
                finally:
                    ms.append((time.perf_counter() - t0) * 1000)
                routed += 1
                delays.append(route.arrival_time - free[k])
                mine[k] = route.arrival_time - free[k]
            row = {
                "agvs": count, "algorithm": algorithm, "heuristic": heuristic,
                "routed": routed, "refused_by_validation": refused, "no_route": no_route,
                "budget_exceeded": budget, "mean_delay_s": mean(delays),
                "max_delay_s": max(delays) if delays else None,
                "ms_p50": pct(ms, 50), "ms_p99": pct(ms, 99), "ms_total": sum(ms),
                "seconds": time.perf_counter() - began, "refusal_examples": refusals[:3],
                "mean_free_travel_s": mean(free),
            }
            results.append(row)
            rows_here.append(row)
            print(f"{count:>4} AGVs {algorithm:<5}/{heuristic:<5}: routed {routed:>3}, refused "
                  f"by validation {refused:>3}, no route {no_route:>3}, budget {budget}, mean "
                  f"delay {fmt(row['mean_delay_s'])} s, plan p50 {fmt(row['ms_p50'], 1)} ms, "
                  f"total {row['ms_total'] / 1000:.1f} s", flush=True)
        both = set.intersection(*(set(d) for d in per_agent.values()))
        for row in rows_here:
            delays_common = [per_agent[row["algorithm"]][k] for k in both]
            row["common_agvs"] = len(both)
            row["mean_delay_common_s"] = mean(delays_common)
            print(f"{count:>4} AGVs {row['algorithm']:<5}: mean delay over the {len(both)} "
                  f"AGVs both routed {fmt(row['mean_delay_common_s'])} s")
    return {"map": MAP, "profile": profile_text(PROFILE_S6), "seed": seed, "rows": results}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="25,50,100")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--json")
    args = ap.parse_args()
    write_json(args.json, run([int(x) for x in args.counts.split(",")], args.seed))


if __name__ == "__main__":
    main()
