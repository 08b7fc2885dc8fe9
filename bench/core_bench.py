"""Issue 2, "Speed": planning time per route with 100 AGVs already committed.

    .venv/bin/python bench/core_bench.py [--agvs 100] [--queries 60] [--json out.json]
    .venv/bin/python bench/core_bench.py --empty [--pairs 150]   # §6 reference, no vehicles

Traffic mode: warehouse-10-20-10-2-1 (../shared/maps), §6 profile (v = 1, a = d = 2,
t_r = 1, clearance 0.5). A seeded pool of 200 station cells (open-floor cells beside the
shelf blocks, see common.parking_cells); 100 AGVs are committed one after another (AGV k
asks at t = 0.5·k s, from a random free cell, heading N/E/S/W, to a free station where it
then parks). Then `--queries` measurement requests (random start cell and time in the
traffic, goal a station not parked at) are planned as dry runs with every heuristic, so
all of them see the same table. The exact heuristic is timed cold (first request to that
station: its table is built inside the request) and warm (table cached) apart; the
others' tables are coordinate formulas built in well under a millisecond.

Empty mode: the §6 reference (v = 1, a = d = 0.5, t_r = 1.5, clearance 1.0, 150 random
pairs, no other vehicles): mean expansions per heuristic, as in planning-model.md §6.
"""

from __future__ import annotations

import argparse
import random
import time
from typing import Any

from common import (
    HEADINGS,
    HEURISTIC_ORDER,
    PLAN_ERRORS,
    PROFILE_REF,
    PROFILE_S6,
    HeuristicCache,
    PlanningEngine,
    commit_background,
    engine_option,
    fmt,
    load,
    mean,
    need_map,
    new_fleet,
    pct,
    profile_text,
    select_engine,
    stations,
    write_json,
)

from app.core.checkpoint import Checkpoint

MAP = "warehouse-10-20-10-2-1"
TOL = 1e-6
TARGET_RATIO = 0.45
TARGET_WARM_P50_MS = 2.0


def traffic(agvs: int = 100, queries: int = 60, seed: int = 7,
            limits: dict[str, int] | None = None, engine: PlanningEngine | None = None
            ) -> dict[str, Any]:
    need_map(MAP)
    limits = limits or {}
    wmap = load(MAP)
    profile = PROFILE_S6
    rng = random.Random(seed)
    pool = stations(wmap, 200, rng)
    station_set = set(pool)
    starts = [n for n in wmap.node_ids if n not in station_set]
    fleet = new_fleet("core-bench", wmap, profile, engine=engine)
    goals = list(pool)
    bg = commit_background(fleet, agvs, rng, list(starts), goals)
    free_stations = list(goals)  # commit_background removed the ones now parked at
    # Measurement: a fresh cache, so that "cold" means the station's table is built in the
    # request. The per-map state graph of the exact heuristic is built once beforehand (it
    # is per map and profile, not per station).
    cache = HeuristicCache()
    graph_t0 = time.perf_counter()
    cache.get(wmap, profile, "exact", wmap.index(starts[0]), fleet.engine)
    graph_ms = (time.perf_counter() - graph_t0) * 1000
    fleet.cache = cache
    horizon = 0.5 * agvs
    per: dict[str, list[dict[str, Any]]] = {h: [] for h in (*HEURISTIC_ORDER,)}
    skipped_start = 0
    mismatches = []
    began = time.perf_counter()
    q = 0
    while q < queries:
        t = round(rng.uniform(0.0, horizon), 3)
        start = rng.choice(starts)
        goal = rng.choice(free_stations)
        heading = rng.choice(HEADINGS)
        arrivals: dict[str, float] = {}
        failed = False
        for h in HEURISTIC_ORDER:
            if q >= limits.get(h, queries):
                continue
            t0 = time.perf_counter()
            try:
                route = fleet.plan("probe", start, goal, t, heading, "sipp", h, dry_run=True)
            except PLAN_ERRORS as exc:
                if h == HEURISTIC_ORDER[0]:
                    failed = True  # start held then: draw another request
                    skipped_start += 1
                    break
                per[h].append({"error": type(exc).__name__})
                continue
            ms = (time.perf_counter() - t0) * 1000
            per[h].append({
                "ms": ms, "planning_ms": route.stats.planning_ms,
                "expanded": route.stats.expanded, "generated": route.stats.generated,
                "warm": route.stats.heuristic_warm, "arrival": route.arrival_time,
                "travel": route.arrival_time - t, "stops": route.stops,
            })
            arrivals[h] = route.arrival_time
        if failed:
            continue
        q += 1
        ref = arrivals["exact"]
        if any(abs(a - ref) > TOL for a in arrivals.values()):
            mismatches.append({"start": start, "goal": goal, "t": t, "arrivals": arrivals})
    seconds = time.perf_counter() - began

    def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
        ok = [r for r in rows if "ms" in r]
        return {
            "n": len(ok), "errors": len(rows) - len(ok),
            "ms_p50": pct([r["ms"] for r in ok], 50), "ms_p99": pct([r["ms"] for r in ok], 99),
            "ms_mean": mean(r["ms"] for r in ok),
            # The search alone (PlanStats.planning_ms: validation and commit not in it).
            "planning_ms_p50": pct([r["planning_ms"] for r in ok], 50),
            "planning_ms_p99": pct([r["planning_ms"] for r in ok], 99),
            "expanded_mean": mean(r["expanded"] for r in ok),
            "expanded_p50": pct([r["expanded"] for r in ok], 50),
            "generated_mean": mean(r["generated"] for r in ok),
            # Standing nodes of the answer (start, waits, turns, goal): ties go to fewer.
            "stops_mean": mean(r["stops"] for r in ok),
        }

    table: dict[str, Any] = {}
    exact = per["exact"]
    table["exact (cold)"] = summary([r for r in exact if not r.get("warm", True)])
    table["exact (warm)"] = summary([r for r in exact if r.get("warm")])
    table["exact (all)"] = summary(exact)
    for h in HEURISTIC_ORDER[1:]:
        table[h] = summary(per[h])
    # Expansion ratio on the queries both planned.
    n_common = min(len(per["exact"]), len(per["paper"]))
    pairs = [(a["expanded"], b["expanded"]) for a, b in
             zip(per["exact"][:n_common], per["paper"][:n_common], strict=True)
             if "expanded" in a and "expanded" in b]
    ratio = sum(a for a, _ in pairs) / max(1, sum(b for _, b in pairs))
    warm_p50 = table["exact (warm)"]["ms_p50"]
    # What every change now pays before it starts (app/core/checkpoint.py: the routes'
    # fields copied, the table's undo log opened), beside a warm plan of the same table.
    checkpoint_ms = []
    for _ in range(200):
        t0 = time.perf_counter()
        with fleet._lock:
            Checkpoint.take(fleet).done(fleet)
        checkpoint_ms.append((time.perf_counter() - t0) * 1000)
    return {
        "map": MAP, "profile": profile_text(profile), "agvs": agvs, "seed": seed,
        "background": vars(bg), "windows": len(fleet.table), "queries": queries,
        "start_redrawn": skipped_start, "table": table, "ratio_exact_paper": ratio,
        "ratio_target": TARGET_RATIO, "ratio_ok": ratio <= TARGET_RATIO,
        "warm_p50_ms": warm_p50, "warm_target_ms": TARGET_WARM_P50_MS,
        "warm_ok": warm_p50 <= TARGET_WARM_P50_MS,
        "arrival_mismatches": len(mismatches), "mismatch_examples": mismatches[:5],
        "exact_graph_build_ms": graph_ms, "seconds": seconds,
        "mean_travel_s": mean(r["travel"] for r in exact if "travel" in r),
        "limits": limits,
        "checkpoint_ms_p50": pct(checkpoint_ms, 50),
        "checkpoint_to_warm_plan": pct(checkpoint_ms, 50) / warm_p50 if warm_p50 else None,
    }


def print_traffic(res: dict[str, Any]) -> None:
    bg = res["background"]
    print(f"\n{res['map']}, {res['profile']}: {bg['committed']} AGVs committed in "
          f"{bg['seconds']:.1f} s ({res['windows']} windows held), "
          f"{res['queries']} dry-run queries per heuristic, {res['seconds']:.1f} s")
    print(f"{'heuristic':<14} {'n':>4} {'p50 ms':>8} {'p99 ms':>9} {'mean ms':>9} "
          f"{'exp mean':>9} {'gen mean':>9} {'search p50/p99 ms':>18}")
    for h, s in res["table"].items():
        search = f"{fmt(s['planning_ms_p50'])}/{fmt(s['planning_ms_p99'])}"
        print(f"{h:<14} {s['n']:>4} {fmt(s['ms_p50']):>8} {fmt(s['ms_p99']):>9} "
              f"{fmt(s['ms_mean']):>9} {fmt(s['expanded_mean'], 1):>9} "
              f"{fmt(s['generated_mean'], 0):>9} {search:>18}")
    print(f"expansions exact/paper = {res['ratio_exact_paper']:.3f} (target ≤ "
          f"{TARGET_RATIO}: {'met' if res['ratio_ok'] else 'MISSED'}); warm p50 = "
          f"{res['warm_p50_ms']:.2f} ms (target ≤ {TARGET_WARM_P50_MS} ms: "
          f"{'met' if res['warm_ok'] else 'MISSED'}); arrival mismatches: "
          f"{res['arrival_mismatches']}")
    print(f"a change's checkpoint: p50 {res['checkpoint_ms_p50']:.3f} ms with "
          f"{res['agvs']} routes = {res['checkpoint_to_warm_plan']:.3f} × the warm plan's p50")


def empty(pairs: int = 150, seed: int = 1, limits: dict[str, int] | None = None,
          engine: PlanningEngine | None = None) -> dict[str, Any]:
    from heuristics_bench import draw_pairs, print_table, sweep

    need_map(MAP)
    wmap = load(MAP)
    drawn = draw_pairs(wmap, pairs, random.Random(f"{seed}-{MAP}"))
    res = sweep(wmap, PROFILE_REF, drawn, limits=limits, engine=engine)
    res["map"] = MAP
    print_table(f"{MAP} (§6 reference mode)", res)
    print("§6 reference (plain A* over (node, heading), one-arc moves): about 3300 "
          "euclidean, 1000 manhattan, 240 paper, 100 exact; ours counts stops (run moves)")
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--empty", action="store_true", help="§6 reference mode, no vehicles")
    ap.add_argument("--agvs", type=int, default=100)
    ap.add_argument("--queries", type=int, default=60)
    ap.add_argument("--pairs", type=int, default=150)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--limit", action="append", default=[], metavar="HEURISTIC=N",
                    help="plan only the first N queries/pairs with that heuristic")
    ap.add_argument("--json")
    engine_option(ap)
    args = ap.parse_args()
    ran = select_engine(args.engine)
    limits = {k: int(v) for k, v in (item.split("=") for item in args.limit)}
    if args.empty:
        res = empty(args.pairs, 1, limits, ran)
    else:
        res = traffic(args.agvs, args.queries, args.seed, limits, ran)
        print_traffic(res)
    write_json(args.json, {**res, "engine": ran.name})


if __name__ == "__main__":
    main()
