"""Issue 5 (4), scale: a warehouse-20-40-10-2-2-sized map with 100 / 300 / 1,000 AGVs
committed; route planning time cold and warm, memory (RSS, heuristic cache included).

    .venv/bin/python bench/scale_bench.py [--levels 100,300,1000] [--queries 20] [--json f]

The map: warehouse-10-20-10-2-2 (../shared/maps) with its outer wall stripped, tiled 2 × 2
and walled again: 338 × 166 cells, 39,104 free (warehouse-20-40-10-2-2 has 38,756). §6
profile. 200 station cells and the AGVs' own parking cells are drawn from the open-floor
cells (common.parking_cells); AGV k asks at t = 0.2·k s from a random free cell to its
own parking cell, where it then stays, so the table only grows. Levels are reached one
after another on the same fleet (100, then 200 more, ...). At each level `--queries`
requests (random start cell and time within the traffic, goal one of the 200 stations)
are planned twice as dry runs with the exact heuristic, on the fleet's own cache (the
service's default, LRU under 256 MiB): the first run is cold when that station's table
is not cached (it is built inside the request), the second is the same request warm.
"""

from __future__ import annotations

import argparse
import gc
import random
import time
from typing import Any

from common import (
    HEADINGS,
    PLAN_ERRORS,
    PROFILE_S6,
    Background,
    PlanningEngine,
    WarehouseMap,
    cells_to_map,
    commit_background,
    engine_option,
    fmt,
    need_map,
    new_fleet,
    parking_cells,
    pct,
    peak_rss_mib,
    profile_text,
    read_cells,
    rss_mib,
    select_engine,
    tiled_rows,
    write_json,
)

BASE = "warehouse-10-20-10-2-2"
SPACING = 0.2
TARGET_WARM_P50_MS = 10.0
TARGET_RSS_MIB = 1024.0


def scale_map() -> WarehouseMap:
    """The 39k-cell map: warehouse-10-20-10-2-2 tiled 2 × 2."""
    return cells_to_map(tiled_rows(read_cells(need_map(BASE)), 2, 2))


def draw_cells(wmap: WarehouseMap, rng: random.Random) -> tuple[list[int], list[int], list[int]]:
    """The scene's cells: 200 stations and the AGVs' own parking cells (open floor, drawn
    in the rng's order), and the start cells (every other cell)."""
    park = parking_cells(wmap)
    rng.shuffle(park)
    taken = set(park)
    return park[:200], park[200:], [n for n in wmap.node_ids if n not in taken]


def run(levels: list[int], queries: int, seed: int = 11,
        engine: PlanningEngine | None = None) -> dict[str, Any]:
    rss0 = rss_mib()
    t0 = time.perf_counter()
    wmap = scale_map()
    build_s = time.perf_counter() - t0
    rss_map = rss_mib()
    rng = random.Random(seed)
    pool, parking, starts = draw_cells(wmap, rng)
    # The default HeuristicCache (256 MiB).
    fleet = new_fleet("scale", wmap, PROFILE_S6, engine=engine)
    bg = Background()
    out_levels = []
    for level in levels:
        commit_background(fleet, level, rng, starts, parking, spacing=SPACING, stats=bg)
        horizon = SPACING * bg.committed
        cold, warm, first_warm = [], [], []
        warm_search = []  # PlanStats.planning_ms: the search alone, no validation
        expanded = []
        errors = 0
        q = 0
        began = time.perf_counter()
        while q < queries:
            t = round(rng.uniform(0.0, horizon), 3)
            start, goal = rng.choice(starts), rng.choice(pool)
            heading = rng.choice(HEADINGS)
            try:
                t1 = time.perf_counter()
                r1 = fleet.plan("probe", start, goal, t, heading, dry_run=True)
                ms1 = (time.perf_counter() - t1) * 1000
                t2 = time.perf_counter()
                r2 = fleet.plan("probe", start, goal, t, heading, dry_run=True)
                ms2 = (time.perf_counter() - t2) * 1000
            except PLAN_ERRORS:
                errors += 1
                if errors > 10 * queries:
                    break
                continue
            q += 1
            (first_warm if r1.stats.heuristic_warm else cold).append(ms1)
            warm.append(ms2)
            warm_search.append(r2.stats.planning_ms)
            expanded.append(r2.stats.expanded)
            assert abs(r1.arrival_time - r2.arrival_time) < 1e-6
        gc.collect()
        row = {
            "agvs": bg.committed, "windows": len(fleet.table),
            "commit_s_total": bg.seconds, "queries": q, "refused_queries": errors,
            "cold_n": len(cold), "cold_p50": pct(cold, 50), "cold_p99": pct(cold, 99),
            "first_warm_n": len(first_warm),
            "warm_p50": pct(warm, 50), "warm_p99": pct(warm, 99),
            "warm_search_p50": pct(warm_search, 50), "warm_search_p99": pct(warm_search, 99),
            "warm_under_10ms": sum(1 for x in warm if x <= 10.0),
            "warm_under_100ms": sum(1 for x in warm if x <= 100.0),
            "warm_ms": sorted(warm), "cold_ms": sorted(cold),
            "expanded_p50": pct(expanded, 50),
            "rss_mib": rss_mib(), "peak_rss_mib": peak_rss_mib(),
            "cache_tables": len(fleet.cache), "cache_mib": fleet.cache.nbytes / 2**20,
            "query_s": time.perf_counter() - began,
        }
        out_levels.append(row)
        print_row(row)
    return {
        "map": f"{BASE} tiled 2×2", "cells": wmap.node_count, "arcs": wmap.arc_count,
        "profile": profile_text(PROFILE_S6), "map_build_s": build_s,
        "rss_start_mib": rss0, "rss_map_mib": rss_map, "levels": out_levels,
        "background": vars(bg), "warm_target_ms": TARGET_WARM_P50_MS,
        "rss_target_mib": TARGET_RSS_MIB, "cache_cap_mib": fleet.cache.max_bytes / 2**20,
    }


def print_row(r: dict[str, Any]) -> None:
    print(f"{r['agvs']:>5} AGVs ({r['windows']} windows, committed in "
          f"{r['commit_s_total']:.0f} s): cold p50/p99 {fmt(r['cold_p50'], 1)}/"
          f"{fmt(r['cold_p99'], 1)} ms (n={r['cold_n']}), warm p50/p99 "
          f"{fmt(r['warm_p50'], 1)}/{fmt(r['warm_p99'], 1)} ms (search alone "
          f"{fmt(r['warm_search_p50'], 1)}/{fmt(r['warm_search_p99'], 1)} ms), "
          f"RSS {r['rss_mib']:.0f} MiB, "
          f"cache {r['cache_tables']} tables {r['cache_mib']:.0f} MiB", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="100,300,1000")
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--json")
    engine_option(ap)
    args = ap.parse_args()
    ran = select_engine(args.engine)
    res = run([int(x) for x in args.levels.split(",")], args.queries, args.seed, ran)
    write_json(args.json, {**res, "engine": ran.name})


if __name__ == "__main__":
    main()
