"""Issue 5 (1), the paper's claim: its heuristic evaluates fewer nodes than the classic ones,
and ours (exact, turn-aware) fewer still. No other vehicles; every heuristic plans the
same seeded pairs and the arrival times are compared, not assumed equal.

    .venv/bin/python bench/heuristics_bench.py [--pairs N] [--maps a,b] [--json out.json]

Maps: the paper's 8×8 grid (all ordered pairs), warehouse-10-20-10-2-1 and random-64-64-10
from ../shared/maps. Profile: the §6 reference run (v = 1, a = d = 0.5, t_r = 1.5,
clearance 1.0), start heading drawn from N/E/S/W.
"""

from __future__ import annotations

import argparse
import itertools
import random
import time
from typing import Any

from common import (
    HEADINGS,
    HEURISTIC_ORDER,
    PLAN_ERRORS,
    PROFILE_REF,
    HeuristicCache,
    PlanningEngine,
    VehicleProfile,
    WarehouseMap,
    fmt,
    load,
    map_file,
    mean,
    new_fleet,
    pct,
    profile_text,
    write_json,
)

TOL = 1e-6


def sweep(
    wmap: WarehouseMap,
    profile: VehicleProfile,
    pairs: list[tuple[int, int, str]],
    heuristics: tuple[str, ...] = HEURISTIC_ORDER,
    warm: bool = True,
    limits: dict[str, int] | None = None,
    engine: PlanningEngine | None = None,
) -> dict[str, Any]:
    """Plan every (start, goal, heading) with every heuristic on an empty map (dry run).
    With `warm`, each heuristic's table is built before the timed plan, so the times are
    search times; the build is timed apart. `limits[h]`: heuristic h plans only the first
    so many pairs (a slow one, to keep the run short; the table says n)."""
    limits = limits or {}
    cache = HeuristicCache(max_bytes=2**40)
    fleet = new_fleet("sweep", wmap, profile, cache, engine)
    rows: dict[str, dict[str, list[float]]] = {
        h: {"expanded": [], "generated": [], "ms": [], "arrival": []} for h in heuristics
    }
    build_ms: dict[str, list[float]] = {h: [] for h in heuristics}
    mismatches: list[dict[str, Any]] = []
    errors: dict[str, int] = {h: 0 for h in heuristics}
    began = time.perf_counter()
    for i, (start, goal, heading) in enumerate(pairs):
        arrivals: dict[str, float] = {}
        for h in heuristics:
            if i >= limits.get(h, len(pairs)):
                continue
            if warm:
                t0 = time.perf_counter()
                cache.get(wmap, profile, h, wmap.index(goal), fleet.engine)
                build_ms[h].append((time.perf_counter() - t0) * 1000)
            t0 = time.perf_counter()
            try:
                route = fleet.plan("probe", start, goal, 0.0, heading, "sipp", h, dry_run=True)
            except PLAN_ERRORS:
                errors[h] += 1
                continue
            ms = (time.perf_counter() - t0) * 1000
            r = rows[h]
            r["expanded"].append(route.stats.expanded)
            r["generated"].append(route.stats.generated)
            r["ms"].append(ms)
            r["arrival"].append(route.arrival_time)
            arrivals[h] = route.arrival_time
        ref = arrivals.get(heuristics[0])
        if ref is not None and any(abs(a - ref) > TOL for a in arrivals.values()):
            mismatches.append({"start": start, "goal": goal, "heading": heading,
                               "arrivals": arrivals})
    summary: dict[str, Any] = {}
    for h in heuristics:
        r = rows[h]
        summary[h] = {
            "n": len(r["expanded"]),
            "errors": errors[h],
            "expanded_mean": mean(r["expanded"]),
            "expanded_p50": pct(r["expanded"], 50),
            "expanded_p95": pct(r["expanded"], 95),
            "generated_mean": mean(r["generated"]),
            "ms_mean": mean(r["ms"]),
            "ms_p50": pct(r["ms"], 50),
            "ms_p95": pct(r["ms"], 95),
            "build_ms_p50": pct(build_ms[h], 50) if warm else None,
        }
    ex = summary.get("exact", {}).get("expanded_mean")
    pa = summary.get("paper", {}).get("expanded_mean")
    return {
        "pairs": len(pairs),
        "profile": profile_text(profile),
        "heuristics": summary,
        "ratio_exact_paper": (ex / pa) if ex is not None and pa else None,
        "arrival_mismatches": len(mismatches),
        "mismatch_examples": mismatches[:5],
        "seconds": time.perf_counter() - began,
    }


def draw_pairs(wmap: WarehouseMap, count: int | None, rng: random.Random
               ) -> list[tuple[int, int, str]]:
    """All ordered pairs (count None) or `count` random distinct pairs, with a heading."""
    ids = [n for n in wmap.node_ids if isinstance(n, int)]
    if count is None:
        return [(s, g, rng.choice(HEADINGS)) for s, g in itertools.permutations(ids, 2)]
    out = []
    for _ in range(count):
        s, g = rng.sample(ids, 2)
        out.append((s, g, rng.choice(HEADINGS)))
    return out


MAPS_DEFAULT = ("paper-8x8", "warehouse-10-20-10-2-1", "random-64-64-10")


def run(maps: tuple[str, ...], pairs: int, seed: int, limits: dict[str, int] | None = None,
        pairs_by_map: dict[str, int] | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in maps:
        if name != "paper-8x8" and map_file(name) is None:
            print(f"SKIP {name}: not in ../shared/maps")
            continue
        wmap = load(name)
        rng = random.Random(f"{seed}-{name}")
        count = (pairs_by_map or {}).get(name, pairs)
        drawn = draw_pairs(wmap, None if name == "paper-8x8" else count, rng)
        out[name] = sweep(wmap, PROFILE_REF, drawn, limits=limits)
        out[name]["map"] = name
        out[name]["all_pairs"] = name == "paper-8x8"
        print_table(name, out[name])
    return out


def print_table(name: str, res: dict[str, Any]) -> None:
    print(f"\n{name}: {res['pairs']} pairs, {res['profile']}, empty map, "
          f"{res['seconds']:.1f} s")
    print(f"{'heuristic':<10} {'n':>5} {'exp mean':>9} {'exp p95':>8} {'gen mean':>9} "
          f"{'ms p50':>8} {'ms p95':>8} {'ms mean':>8}")
    for h, s in res["heuristics"].items():
        print(f"{h:<10} {s['n']:>5} {fmt(s['expanded_mean'], 1):>9} "
              f"{fmt(s['expanded_p95'], 0):>8} {fmt(s['generated_mean'], 0):>9} "
              f"{fmt(s['ms_p50']):>8} {fmt(s['ms_p95']):>8} {fmt(s['ms_mean']):>8}")
    ratio = res["ratio_exact_paper"]
    print(f"expansions exact/paper = {fmt(ratio, 3)}; arrival mismatches across heuristics: "
          f"{res['arrival_mismatches']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=150, help="random pairs per MovingAI map")
    ap.add_argument("--maps", default=",".join(MAPS_DEFAULT))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--limit", action="append", default=[], metavar="HEURISTIC=N",
                    help="plan only the first N pairs of each map with that heuristic")
    ap.add_argument("--json")
    ap.add_argument("--map-pairs", action="append", default=[], metavar="MAP=N",
                    help="random pairs for that map instead of --pairs")
    args = ap.parse_args()
    limits = {k: int(v) for k, v in (item.split("=") for item in args.limit)}
    per_map = {k: int(v) for k, v in (item.split("=") for item in args.map_pairs)}
    res = run(tuple(args.maps.split(",")), args.pairs, args.seed, limits, per_map)
    write_json(args.json, res)


if __name__ == "__main__":
    main()
