"""Issue 13 (1): route batches against the same AGVs sent one by one.

    .venv/bin/python bench/batch_bench.py [--counts 50,100,200] [--scens 1,2,3,4,5]
                                          [--seconds 30] [--json f]

warehouse-10-20-10-2-1 with the first 50 / 100 / 200 agents of each of
../shared/maps/scen/warehouse-10-20-10-2-1-even-{1..5}.scen, all starting at t = 0, §6
profile (v = 1, a = d = 2, t_r = 1, clearance 0.5), exact heuristic, every agent parking
at its goal for good. For every scenario and size, on a fresh map each:

- batch: `Fleet.plan_batch` (what `POST …/route-batches` runs), with the service's
  default batch budget (AGV_BATCH_MAX_SECONDS = 30 s unless --seconds); all or nothing;
- one by one: `Fleet.plan` + commit for each agent in file order (a request that fails
  counts as failed and commits nothing). The one-by-one requests do not know that the
  agents after them still stand at their starts: *start conflicts* counts the agents
  whose start a route of an earlier agent passes while they still stand there (the batch
  has none by construction).

The table gives the batch's success rate, the agents routed one by one, the sums of
arrival times (batch / one-by-one over the agents both routed) and the time per
batch (median, with the one-by-one total beside it).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from pathlib import Path
from typing import Any

from common import (
    BIG_BUDGET,
    MAPS,
    PLAN_ERRORS,
    PROFILE_S6,
    PlanningEngine,
    engine_option,
    fmt,
    load,
    new_fleet,
    node_of,
    profile_text,
    select_engine,
    write_json,
)

from app.core import UNSET, PlanningBudgetExceeded, Route, WarehouseMap
from app.core.batch import BatchFailed, BatchItem

MAP = "warehouse-10-20-10-2-1"


def scen_agents(path: Path, count: int) -> list[tuple[int, int, int, int]]:
    """The first `count` agents of a MovingAI .scen file: (start x, y, goal x, y)."""
    agents = []
    for line in path.read_text().splitlines():
        parts = line.split("\t")
        if len(parts) < 8 or parts[0].lower().startswith("version"):
            continue
        agents.append((int(parts[4]), int(parts[5]), int(parts[6]), int(parts[7])))
    return agents[:count]


def items_of(wmap: WarehouseMap, agents: list[tuple[int, int, int, int]]) -> list[BatchItem]:
    return [BatchItem(f"a{k}", node_of(wmap, sx, sy), node_of(wmap, gx, gy), 0.0, UNSET)
            for k, (sx, sy, gx, gy) in enumerate(agents)]


def one_by_one(wmap: WarehouseMap, items: list[BatchItem],
               engine: PlanningEngine | None = None) -> dict[str, Any]:
    fleet = new_fleet("one-by-one", wmap, PROFILE_S6, engine=engine)
    routes: list[Route] = []
    began = time.perf_counter()
    for it in items:
        with contextlib.suppress(PLAN_ERRORS):
            routes.append(fleet.plan(it.agv_id, it.start, it.goal, 0.0, None, "sipp", "exact"))
    return {"routed": len(routes), "sum": sum(r.arrival_time for r in routes),
            "arrivals": {r.agv_id: r.arrival_time for r in routes},
            "seconds": time.perf_counter() - began}


def batch(wmap: WarehouseMap, items: list[BatchItem], seconds: float,
          engine: PlanningEngine | None = None) -> dict[str, Any]:
    fleet = new_fleet("batch", wmap, PROFILE_S6, engine=engine)
    began = time.perf_counter()
    out: dict[str, Any] = {"ok": False, "sum": None, "orders": None, "outcome": ""}
    try:
        routes, found = fleet.plan_batch(items, max_seconds=seconds)
        out.update(ok=True, sum=found.sum_of_arrivals, orders=found.orders_tried,
                   searches=found.searches, outcome="ok",
                   arrivals={r.agv_id: r.arrival_time for r in routes})
        assert len(routes) == len(items)
    except BatchFailed as exc:
        out.update(orders=exc.orders_tried, outcome=f"409 ({len(exc.agv_ids)} not fitted)")
    except PlanningBudgetExceeded as exc:  # the batch's own budget (BatchOutOfTime)
        out.update(orders=getattr(exc, "orders_tried", None),
                   outcome=f"503 ({getattr(exc, 'planned', '?')} fitted)")
    out["seconds"] = time.perf_counter() - began
    return out


def common_ratio(together: dict[str, Any], single: dict[str, Any]) -> float:
    """Batch / one-by-one sum of arrival times over the agents both routed (NaN if the
    batch was refused)."""
    if not together["ok"]:
        return float("nan")
    common = single["arrivals"].keys()
    return (sum(together["arrivals"][a] for a in common)
            / sum(single["arrivals"][a] for a in common))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="50,100,200")
    ap.add_argument("--scens", default="1,2,3,4,5")
    ap.add_argument("--seconds", type=float, default=30.0, help="the batch's budget")
    ap.add_argument("--json")
    engine_option(ap)
    args = ap.parse_args()
    engine = select_engine(args.engine)
    engine_name = engine.name
    wmap = load(MAP)
    counts = [int(c) for c in args.counts.split(",")]
    scens = [int(s) for s in args.scens.split(",")]
    print(f"{MAP}, profile {profile_text(PROFILE_S6)}, engine {engine_name}, batch budget "
          f"{args.seconds:g} s, per-search budget {BIG_BUDGET.max_expansions:,} states")
    runs = []
    for n in counts:
        for s in scens:
            path = MAPS / "scen" / f"{MAP}-even-{s}.scen"
            items = items_of(wmap, scen_agents(path, n))
            single = one_by_one(wmap, items, engine)
            together = batch(wmap, items, args.seconds, engine)
            runs.append({"agents": n, "scen": s, "one_by_one": single, "batch": together})
            ratio = common_ratio(together, single)
            print(f"n={n:3d} even-{s}: batch {together['outcome']:>18} "
                  f"orders {together['orders']}, {together['seconds']:6.2f} s, sum "
                  f"{fmt(together['sum'] or float('nan'), 1)} | one by one "
                  f"{single['routed']}/{n} routed, {single['seconds']:5.2f} s, sum "
                  f"{single['sum']:.1f} | "
                  f"ratio {fmt(ratio, 3)}", flush=True)
    table = []
    for n in counts:
        rs = [r for r in runs if r["agents"] == n]
        ratios = [common_ratio(r["batch"], r["one_by_one"]) for r in rs if r["batch"]["ok"]]
        table.append({
            "agents": n, "scens": len(rs),
            "batch_ok": sum(r["batch"]["ok"] for r in rs),
            "single_all_routed": sum(r["one_by_one"]["routed"] == n for r in rs),
            "single_routed_pct": 100 * statistics.mean(r["one_by_one"]["routed"] / n
                                                       for r in rs),
            "sum_ratio_median": statistics.median(ratios) if ratios else None,
            "sum_ratio_n": len(ratios),
            "batch_s_median": statistics.median(r["batch"]["seconds"] for r in rs),
            "single_s_median": statistics.median(r["one_by_one"]["seconds"] for r in rs),
            "orders_median": statistics.median(r["batch"]["orders"] or 0 for r in rs),
        })
    print()
    print("| agents | batch ok | one by one: all routed | routed "
          "| sum of arrivals batch / one by one (p50, agents both routed) "
          "| orders tried (p50) | s per batch (p50) | s one by one (p50) "
          "| batch / one by one time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for t in table:
        ratio = (f"{t['sum_ratio_median']:.3f} (n={t['sum_ratio_n']})"
                 if t["sum_ratio_median"] is not None else "–")
        print(f"| {t['agents']} | {t['batch_ok']}/{t['scens']} | {t['single_all_routed']}/"
              f"{t['scens']} | {t['single_routed_pct']:.1f} % | {ratio} | {t['orders_median']:g} | "
              f"{t['batch_s_median']:.2f} | {t['single_s_median']:.2f} | "
              f"{t['batch_s_median'] / t['single_s_median']:.1f}× |")
    write_json(args.json, {"map": MAP, "profile": profile_text(PROFILE_S6),
                           "engine": engine_name, "batch_seconds": args.seconds,
                           "runs": runs, "table": table})


if __name__ == "__main__":
    main()
