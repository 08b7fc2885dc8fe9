"""Issue 5 (3), MAPF peers in the unit model: our core vs w9-pathfinding vs pymapf.

    .venv/bin/python bench/peers_bench.py [--counts 50,100] [--horizon 300] [--json f]

Unit profile (planning-model.md §4): v = 1, instantaneous a/d, t_r = 0, clearance 0.5,
so every arc takes 1 s and our windows forbid exactly MAPF's vertex and swap conflicts.
Agents are planned one after another (prioritized), all starting at t = 0, each parking
at its goal for good, with the same horizon H for every planner (an agent that cannot
arrive by H counts as not routed; ours is released then). Maps: a generated 64 × 64
warehouse-like grid (common.shelf_rows, seeded random start/goal cells) and
warehouse-10-20-10-2-1 with the first 50 / 100 agents of
../shared/maps/scen/warehouse-10-20-10-2-1-even-1.scen.

The peers run in a separate environment, .venv-bench (created here on first use:
`pip install w9-pathfinding pymapf`; never a dependency of the project), in a subprocess
whose working directory is outside the repository (w9's wheel installs a top-level
`tests` package). Times: per agent, plan + reserve; compared over the agents that every
planner routed. Cross-check: w9 plans each agent against *our* routes of the agents
before it; its optimal length must equal our arrival time.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import (
    MAPS,
    PLAN_ERRORS,
    PROFILE_UNIT,
    ROOT,
    PlanningBudget,
    PlanningEngine,
    cells_to_map,
    engine_option,
    fmt,
    new_fleet,
    profile_text,
    read_cells,
    select_engine,
    shelf_rows,
    write_json,
)

BENCH_VENV = ROOT / ".venv-bench"
PEERS = ("w9-pathfinding", "pymapf")
SCEN = MAPS / "scen" / "warehouse-10-20-10-2-1-even-1.scen"
#: A bound on states, not on seconds, so that a loaded machine does not change who is routed.
OURS_BUDGET = PlanningBudget(max_expansions=1_000_000, max_seconds=120.0)


def ensure_venv() -> tuple[Path, float]:
    """The bench environment's python, creating it if needed; seconds spent creating."""
    py = BENCH_VENV / "bin" / "python"
    probe = [str(py), "-c", "import w9_pathfinding, pymapf"]
    if py.exists() and subprocess.run(probe, capture_output=True,
                                      cwd=tempfile.gettempdir()).returncode == 0:
        return py, 0.0
    began = time.perf_counter()
    print(f"creating {BENCH_VENV} (pip install {' '.join(PEERS)}) ...", flush=True)
    subprocess.run([sys.executable, "-m", "venv", "--clear", str(BENCH_VENV)], check=True)
    (BENCH_VENV / ".gitignore").write_text("*\n")  # keep the environment out of git
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", *PEERS], check=True,
                   cwd=tempfile.gettempdir())
    return py, time.perf_counter() - began


def warehouse64(seed: int) -> tuple[list[str], list[list[int]]]:
    rows = shelf_rows(64, 64, shelf_w=10, shelf_h=2, aisle=1, margin=6)
    free = [(x, y) for y, row in enumerate(rows) for x, c in enumerate(row) if c == "."]
    rng = random.Random(seed)
    starts = rng.sample(free, 100)
    goals = rng.sample(free, 100)
    return rows, [[sx, sy, gx, gy] for (sx, sy), (gx, gy) in zip(starts, goals, strict=True)]


def scen_agents(path: Path, count: int) -> list[list[int]]:
    agents = []
    for line in path.read_text().splitlines():
        parts = line.split("\t")
        if len(parts) < 8 or parts[0].lower().startswith("version"):
            continue
        agents.append([int(parts[4]), int(parts[5]), int(parts[6]), int(parts[7])])
    return agents[:count]


def ours(rows: list[str], agents: list[list[int]], horizon: int, heuristic: str,
         engine: PlanningEngine | None = None) -> dict[str, Any]:
    wmap = cells_to_map(rows)
    cols = len(rows[0])
    fleet = new_fleet("peers", wmap, PROFILE_UNIT, engine=engine)
    fleet.budget = OURS_BUDGET
    lengths: list[int | None] = []
    ms: list[float] = []
    paths: list[list[list[int]] | None] = []
    reasons: dict[int, str] = {}
    for k, (sx, sy, gx, gy) in enumerate(agents):
        s, g = sy * cols + sx + 1, gy * cols + gx + 1
        t0 = time.perf_counter()
        try:
            route = fleet.plan(f"a{k}", s, g, 0.0, None, "sipp", heuristic)
        except PLAN_ERRORS as exc:
            route = None
            reasons[k] = type(exc).__name__
        if route is not None and route.arrival_time > horizon + 1e-6:
            fleet.release_route(f"a{k}")
            route = None
            reasons[k] = "beyond horizon"
        ms.append((time.perf_counter() - t0) * 1000)
        if route is None:
            lengths.append(None)
            paths.append(None)
            continue
        lengths.append(round(route.arrival_time))
        path = []
        for step in route.steps:
            node_id = wmap.node_ids[step.node]
            assert isinstance(node_id, int)
            x, y = (node_id - 1) % cols, (node_id - 1) // cols
            arrive = round(step.atime)
            leave = arrive if step.dtime is None else round(step.dtime)
            assert len(path) == arrive, "unit model: every arc takes 1 s"
            path.extend([x, y] for _ in range(leave - arrive + 1))
        paths.append(path)
    return {"length": lengths, "ms": ms, "paths": paths, "reasons": reasons}


def compare(name: str, rows: list[str], agents: list[list[int]], horizon: int,
            py: Path, engine: PlanningEngine | None = None) -> dict[str, Any]:
    runs: dict[str, dict[str, Any]] = {}
    began = time.perf_counter()
    runs["ours (exact)"] = ours(rows, agents, horizon, "exact", engine)
    ours_s = time.perf_counter() - began
    spec = {"rows": rows, "agents": agents, "horizon": horizon,
            "ours": runs["ours (exact)"]["paths"]}
    with tempfile.TemporaryDirectory() as tmp:
        inst, res = Path(tmp, "instance.json"), Path(tmp, "result.json")
        inst.write_text(json.dumps(spec))
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
        subprocess.run([str(py), str(ROOT / "bench" / "peers_worker.py"), str(inst),
                        str(res)], check=True, cwd=tmp, env=env)
        peer = json.loads(res.read_text())
    for key, label in (("w9", "w9-pathfinding"), ("pymapf", "pymapf")):
        if "error" in peer[key]:
            print(f"{label} failed: {peer[key]['error']}")
            continue
        runs[label] = peer[key]
    n = len(agents)
    common = [k for k in range(n) if all(r["length"][k] is not None for r in runs.values())]
    table = {}
    for label, r in runs.items():
        table[label] = {
            "routed": sum(1 for x in r["length"] if x is not None),
            "not_routed": sum(1 for x in r["length"] if x is None),
            "soc_common": sum(r["length"][k] for k in common),
            "ms_common": sum(r["ms"][k] for k in common),
            "ms_all": sum(r["ms"]),
            "ms_not_routed": sum(r["ms"][k] for k in range(n) if r["length"][k] is None),
        }
    check = peer["check_w9"]["length"]
    mine = runs["ours (exact)"]["length"]
    agree = sum(1 for a, b in zip(mine, check, strict=True) if a == b)
    why = runs["ours (exact)"]["reasons"]
    disagree = [{"agent": k, "ours": a, "w9": b, "ours_reason": why.get(k)}
                for k, (a, b) in enumerate(zip(mine, check, strict=True)) if a != b]
    w9_ms = table.get("w9-pathfinding", {}).get("ms_common")
    for label in table:
        table[label]["ratio_vs_w9"] = (table[label]["ms_common"] / w9_ms) if w9_ms else None
    out = {"map": name, "agents": n, "horizon": horizon, "common": len(common),
           "table": table, "check_agree": agree, "check_disagree": disagree[:10],
           "check_disagree_n": len(disagree), "ours_s": ours_s,
           "peers_s": {k: peer.get(k + "_s") for k in ("w9", "pymapf")}}
    print(f"\n{name}, {n} agents, horizon {horizon}: {len(common)} routed by every planner")
    print(f"{'planner':<18} {'routed':>6} {'unrouted':>8} {'SoC(common)':>11} "
          f"{'ms(common)':>11} {'ms(all)':>9} {'ratio/w9':>8}")
    for label, s in table.items():
        print(f"{label:<18} {s['routed']:>6} {s['not_routed']:>8} {s['soc_common']:>11} "
              f"{s['ms_common']:>11.1f} {s['ms_all']:>9.1f} {fmt(s['ratio_vs_w9']):>8}")
    print(f"cross-check (w9 given our earlier routes): {agree}/{n} agents agree "
          f"on the arrival time; disagreements: {disagree[:3]}")
    return out


def run(counts: list[int], horizon: int, seed: int = 3,
        engine: PlanningEngine | None = None) -> dict[str, Any]:
    py, setup_s = ensure_venv()
    out: dict[str, Any] = {"profile": profile_text(PROFILE_UNIT), "venv_setup_s": setup_s,
                           "results": []}
    rows64, agents64 = warehouse64(seed)
    sources: list[tuple[str, list[str], list[list[int]]]] = [
        ("warehouse-like 64×64 (generated)", rows64, agents64)]
    wh = MAPS / "warehouse-10-20-10-2-1.map"
    if wh.is_file() and SCEN.is_file():
        sources.append(("warehouse-10-20-10-2-1 (even-1.scen)", read_cells(wh),
                        scen_agents(SCEN, max(counts))))
    else:
        print("SKIP warehouse-10-20-10-2-1: map or scen file absent")
    for name, rows, agents in sources:
        for count in counts:
            out["results"].append(compare(name, rows, agents[:count], horizon, py, engine))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="50,100")
    ap.add_argument("--horizon", type=int, default=300)
    ap.add_argument("--json")
    engine_option(ap)
    args = ap.parse_args()
    ran = select_engine(args.engine)
    res = run([int(x) for x in args.counts.split(",")], args.horizon, engine=ran)
    write_json(args.json, {**res, "engine": ran.name})


if __name__ == "__main__":
    main()
