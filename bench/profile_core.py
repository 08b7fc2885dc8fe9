"""Where the planner's time goes: cProfile over the core_bench traffic scenario.

    .venv/bin/python bench/profile_core.py [--queries 20] [--json out.json]

Same map, profile, seed and 100 committed AGVs as core_bench.py; then `--queries` dry-run
requests with the exact heuristic, each planned once to warm its table (not profiled) and
then again under cProfile. Prints the functions with the most own time (tottime) and
their share of the profiled total, and the cumulative share of the top-level stages.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import random
from typing import Any

from common import (
    HEADINGS,
    PLAN_ERRORS,
    PROFILE_S6,
    commit_background,
    load,
    need_map,
    new_fleet,
    stations,
    write_json,
)

MAP = "warehouse-10-20-10-2-1"


def run(queries: int, seed: int = 7, top: int = 15) -> dict[str, Any]:
    need_map(MAP)
    wmap = load(MAP)
    rng = random.Random(seed)
    pool = stations(wmap, 200, rng)
    starts = [n for n in wmap.node_ids if n not in set(pool)]
    fleet = new_fleet("profile", wmap, PROFILE_S6)
    goals = list(pool)
    commit_background(fleet, 100, rng, list(starts), goals)
    requests = []
    while len(requests) < queries:
        req = (rng.choice(starts), rng.choice(goals), round(rng.uniform(0, 50), 3),
               rng.choice(HEADINGS))
        try:
            fleet.plan("probe", req[0], req[1], req[2], req[3], dry_run=True)
        except PLAN_ERRORS:
            continue
        requests.append(req)
    prof = cProfile.Profile()
    prof.enable()
    for s, g, t, h in requests:
        fleet.plan("probe", s, g, t, h, dry_run=True)
    prof.disable()
    stats = pstats.Stats(prof)
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in raw.values())

    def name(key: tuple[str, int, str]) -> str:
        path, line, func = key
        short = path.split("/app/")[-1] if "/app/" in path else path.split("/")[-1]
        return f"{short}:{line}({func})" if line else func

    by_tot = sorted(raw.items(), key=lambda kv: -kv[1][2])[:top]
    by_cum = sorted(raw.items(), key=lambda kv: -kv[1][3])[: top + 5]
    rows_tot = [{"function": name(k), "calls": v[1], "tottime_s": v[2],
                 "share": v[2] / total} for k, v in by_tot]
    rows_cum = [{"function": name(k), "calls": v[1], "cumtime_s": v[3],
                 "share": v[3] / total} for k, v in by_cum]
    print(f"profiled {queries} warm exact-heuristic queries: {total:.2f} s")
    print("own time (tottime):")
    for r in rows_tot:
        print(f"  {r['share'] * 100:5.1f}%  {r['tottime_s']:7.3f} s  {r['calls']:>9}  "
              f"{r['function']}")
    print("cumulative:")
    for r in rows_cum:
        print(f"  {r['share'] * 100:5.1f}%  {r['cumtime_s']:7.3f} s  {r['calls']:>9}  "
              f"{r['function']}")
    return {"queries": queries, "total_s": total, "tottime": rows_tot, "cumtime": rows_cum}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--json")
    args = ap.parse_args()
    write_json(args.json, run(args.queries))


if __name__ == "__main__":
    main()
