"""Run every benchmark (issues 2, 5, 10, 12, 13, 14, 22 and 26), rewrite docs/benchmarks.md's tables
and plots.

    make bench                      # = .venv/bin/python bench/run_all.py
    .venv/bin/python bench/run_all.py [--full] [--jobs 2] [--docs DIR] [--keep DIR]

Each benchmark is its own script (see its docstring) run as a subprocess with --json; two
run side by side (--jobs), then the two that measure both cores (ALONE) one by one. Sizes
are chosen so that the rest takes under 10 minutes on a 2-core machine while the 5,000-tick
league run (bench/league.py, the League of Robot Runners' rules) takes one core for longer;
--full runs more requests per level and per heuristic.
Only the part of docs/benchmarks.md between the `bench:begin` and `bench:end` markers is
rewritten; the notes after it are kept.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"
#: The League of Robot Runners instance of issue 10 (public data, ../shared/lorr/README.md).
LORR = "../shared/lorr/warehouse_small/warehouse_small_200.json"
#: A second instance in the league's formats (bench/make_lorr_instance.py).
LORR_2 = "bench/instances/warehouse-10-20-10-2-1_100/warehouse-10-20-10-2-1_100.json"
#: The judge's figures for the service at 8708bb3 (../shared/lorr/README.md, "The judge"),
#: with the league adapter's policy: what league.py's defaults are calibrated against.
JUDGE = {"tasks": 356, "curve": [110, 148, 191, 222, 238, 269, 291, 311, 332, 356]}
#: league.py's policy for throughput: the calibrated adapter's, with idle robots making way
#: (the map's idle_agvs make_way, every robot movable) and, on the WMS's side, a free robot
#: standing on the errand of a task another robot holds but has no route for taking it over
#: (--scheduler hand-over). The other WMS-side variants tried (--scheduler free-goals,
#: prefer-free, --reading delay_until=null-clear) counted fewer: docs/benchmarks.md.
BEST = ["--make-way", "--scheduler", "hand-over"]
#: Tasks the LoRR start-kit's default planner finished on it (its `lifelong` binary, default
#: time limits), by ticks: the anchor of ../shared/lorr/README.md.
START_KIT = {1000: 523, 5000: 1984}

QUICK: dict[str, list[str]] = {
    "scale": ["scale_bench.py", "--levels", "100,300,1000", "--queries", "25"],
    "heuristics": ["heuristics_bench.py", "--pairs", "150"],
    "core": ["core_bench.py", "--agvs", "100", "--queries", "150"],
    "peers": ["peers_bench.py", "--counts", "50,100", "--horizon", "300"],
    "algorithms": ["algorithms_bench.py", "--counts", "25,50,100"],
    "batch": ["batch_bench.py", "--counts", "50,100,200"],
    "profile": ["profile_core.py", "--queries", "30"],
    "durability": ["durability_bench.py", "--rounds", "7", "--commits", "200"],
    "failover": ["failover_bench.py", "--kills", "10", "--rounds", "5", "--commits", "150"],
    "parallel": ["parallel_bench.py", "--rounds", "5", "--seconds", "3"],
    # Issue 22: third-party VDA 5050 virtual AGVs through the bridge (needs mosquitto, npm).
    "vda5050": ["vda5050_fleet.py", "--agvs", "20", "--size", "10", "--seconds", "120"],
    # The league's rules (bench/league.py): the adapter's policy as the judge ran it, and
    # the policy for throughput at 1,000 and 5,000 ticks; the second instance.
    "league-adapter-1000": ["league.py", "--instance", LORR, "--ticks", "1000"],
    "league-best-1000": ["league.py", "--instance", LORR, "--ticks", "1000", *BEST],
    "league-best-5000": ["league.py", "--instance", LORR, "--ticks", "5000", *BEST],
    "league-second-1000": ["league.py", "--instance", LORR_2, "--ticks", "1000", *BEST],
}
FULL: dict[str, list[str]] = {
    **QUICK,
    "scale": ["scale_bench.py", "--levels", "100,300,1000", "--queries", "40"],
    "core": ["core_bench.py", "--agvs", "100", "--queries", "400"],
    "algorithms": ["algorithms_bench.py", "--counts", "25,50,100,200"],
}
#: Run after the others, alone: they measure what two cores do (two clients at once; the
#: fsync cost against the in-memory commit), which a neighbouring benchmark would halve.
ALONE = frozenset({"durability", "parallel", "failover"})
# The longest first: it takes one worker for most of the run, the rest share the other.
ORDER = ("league-best-5000", "scale", "heuristics", "core", "peers", "algorithms", "batch",
         "profile", "vda5050", "durability", "failover", "parallel", "league-adapter-1000",
         "league-best-1000",
         "league-second-1000")


def run_one(name: str, args: list[str], out_dir: Path) -> dict[str, Any]:
    json_path = out_dir / f"{name}.json"
    log_path = out_dir / f"{name}.log"
    cmd = [sys.executable, str(HERE / args[0]), *args[1:], "--json", str(json_path)]
    began = time.perf_counter()
    with log_path.open("w") as log:
        proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    seconds = time.perf_counter() - began
    shown = "bench/" + " ".join(args)
    status = "ok" if proc.returncode == 0 else f"exit {proc.returncode}"
    print(f"[{status}] {shown} ({seconds:.0f} s), log {log_path}", flush=True)
    data = json.loads(json_path.read_text()) if json_path.exists() else None
    return {"name": name, "command": f".venv/bin/python {shown}", "seconds": seconds,
            "status": status, "data": data, "log": log_path.read_text()[-3000:]}


# -- rendering ---------------------------------------------------------------------------
def f(x: Any, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and x != x):
        return "–"
    if isinstance(x, float):
        return f"{x:,.{digits}f}"
    return f"{x:,}" if isinstance(x, int) else str(x)


def table(header: list[str], rows: list[list[Any]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def sec_heuristics(r: dict[str, Any]) -> str:
    d = r["data"]
    parts = [f"### 1. The paper's claim: expansions per heuristic, no other vehicles\n\n"
             f"`{r['command']}` ({r['seconds']:.0f} s). Profile "
             f"{next(iter(d.values()))['profile']}, start heading random N/E/S/W, dry runs; "
             "each heuristic's table is built before the timed search (its build time is "
             "the last column). *Expansions* count stopped states (our search moves in "
             "straight runs, §5), so they are not the reference's node counts.\n"]
    rows = []
    for name, res in d.items():
        what = "all ordered pairs" if res.get("all_pairs") else f"{res['pairs']} random pairs"
        for h, s in res["heuristics"].items():
            rows.append([f"{name}, {what}: `{h}` (n={s['n']})", f(s["expanded_mean"], 1),
                         f(s["expanded_p50"], 0), f(s["expanded_p95"], 0),
                         f(s["generated_mean"], 0), f(s["ms_p50"]), f(s["ms_p95"]),
                         f(s["ms_mean"]), f(s["build_ms_p50"])])
    parts.append(table(["what was run", "expanded mean", "p50", "p95", "generated mean",
                        "ms p50", "ms p95", "ms mean", "table build ms p50"], rows))
    ratios = "; ".join(
        f"{name}: exact/paper = {f(res['ratio_exact_paper'], 3)}, arrival mismatches "
        f"across heuristics {res['arrival_mismatches']}" for name, res in d.items())
    parts.append(f"\nExpansion ratio and the arrival check (every heuristic's arrival time "
                 f"compared with exact's, 1e-6 s): {ratios}.")
    wh = d.get("warehouse-10-20-10-2-1")
    if wh:
        means = ", ".join(f"{h} {f(s['expanded_mean'], 1)}" for h, s in wh["heuristics"].items())
        parts.append(
            "\n**§6 reference** (`bench/core_bench.py --empty`: the same function, seed and "
            f"150 pairs as the warehouse rows above): mean expansions {means}; the "
            "reference's plain A* over (node, heading) with one-arc moves found about 3300 "
            "euclidean, 1000 manhattan, 240 paper, 100 exact. The order is the same; our "
            "counts are stops, so smaller.")
    return "\n".join(parts)


def sec_core(r: dict[str, Any]) -> str:
    d = r["data"]
    bg = d["background"]
    rows = []
    for h, s in d["table"].items():
        rows.append([f"`{h}`, dry run against {d['agvs']} committed AGVs (n={s['n']})",
                     f(s["ms_p50"]), f(s["ms_p99"]), f(s["ms_mean"]),
                     f(s["expanded_mean"], 1), f(s["generated_mean"], 0),
                     f(s.get("stops_mean"), 1), s["errors"]])
    lim = ", ".join(f"{k} on the first {v}" for k, v in d.get("limits", {}).items())
    over = d["warm_p50_ms"] / d["warm_target_ms"]
    warm_verdict = "met" if d["warm_ok"] else f"missed, {over:.0f}× over"
    n_diff = d["arrival_mismatches"]
    same = "yes" if n_diff == 0 else f"NO, {n_diff} queries differ"
    text = [
        "### Issue 2, Speed: 100 AGVs committed, warehouse-10-20-10-2-1\n",
        f"`{r['command']}` ({r['seconds']:.0f} s). Profile {d['profile']}; seed {d['seed']}. "
        f"{bg['committed']} AGVs committed one after another (AGV k asks at 0.5·k s, random "
        f"start cell and heading, goal a free station of a pool of 200; {bg['start_refused']} "
        f"draws redrawn because the start was held, {bg['failed']} for no route) in "
        f"{bg['seconds']:.1f} s, {d['windows']} windows held. Then {d['queries']} requests "
        "(random start cell and time in the traffic, goal a station not parked at) planned "
        "as dry runs with every heuristic" + (f" ({lim} queries)" if lim else "") +
        "; times are wall time of `Fleet.plan`, validation included. Cold = first request "
        "to that station (its exact table built in the request), warm = table cached.\n",
        table(["what was run", "p50 ms", "p99 ms", "mean ms", "expanded mean",
               "generated mean", "stopped at, mean nodes", "errors"], rows),
        f"\n- expansions exact / paper (same queries): **{f(d['ratio_exact_paper'], 3)}** "
        f"(target ≤ {d['ratio_target']}: {'met' if d['ratio_ok'] else 'missed'})",
        f"- p50 warm (exact): **{f(d['warm_p50_ms'])} ms** (target ≤ {d['warm_target_ms']} ms: "
        f"{warm_verdict})",
        f"- arrival times identical across heuristics: {same}"
        f"; mean travel {f(d['mean_travel_s'], 1)} s; the exact heuristic's state graph "
        f"(once per map and profile) took {f(d['exact_graph_build_ms'], 0)} ms",
    ]
    return "\n".join(text)


def sec_algorithms(r: dict[str, Any]) -> str:
    d = r["data"]
    rows = []
    for row in d["rows"]:
        rows.append([f"{row['agvs']} AGVs, `{row['algorithm']}` + `{row['heuristic']}` "
                     "heuristic, committed one after another",
                     row["routed"], row["refused_by_validation"], row["no_route"],
                     row["budget_exceeded"], f(row["mean_delay_s"]),
                     f"{f(row.get('mean_delay_common_s'))} ({row.get('common_agvs', '–')})",
                     f(row["max_delay_s"], 1),
                     f(row["ms_p50"], 1), f(row["ms_p99"], 1), f(row["ms_total"] / 1000, 1)])
    return "\n".join([
        "### 2. The paper's algorithm vs ours: prioritized planning\n",
        f"`{r['command']}` ({r['seconds']:.0f} s). {d['map']}, profile {d['profile']}, seed "
        f"{d['seed']}: per count one instance (distinct random start cells, all at t = 0, "
        "random heading, each to its own station where it parks), the same for both "
        "algorithms. Delay = arrival − the AGV's optimal empty-map travel time, over the AGVs "
        "that algorithm routed. Refused = the paper's plan failed validation (not committed).\n",
        table(["what was run", "routed", "refused by validation", "no route", "budget",
               "mean delay s", "mean delay s, AGVs both routed (n)", "max delay s",
               "plan ms p50", "plan ms p99", "total s"], rows),
    ])


def sec_peers(r: dict[str, Any]) -> str:
    d = r["data"]
    rows = []
    checks = []
    for res in d["results"]:
        for label, s in res["table"].items():
            rows.append([f"{res['map']}, {res['agents']} agents, H={res['horizon']}: "
                         f"{label}", s["routed"], s["not_routed"], res["common"],
                         s["soc_common"], f(s["ms_common"], 0), f(s["ms_all"], 0),
                         f(s["ratio_vs_w9"])])
        why = {x.get("ours_reason") for x in res["check_disagree"]}
        checks.append(f"{res['map']}, {res['agents']} agents: {res['check_agree']}/"
                      f"{res['agents']} agree" + (
                          f" (disagreeing: {res['check_disagree_n']}, ours: "
                          f"{', '.join(sorted(str(w) for w in why))})"
                          if res["check_disagree_n"] else ""))
    setup = (f" The bench environment was created in this run ({d['venv_setup_s']:.0f} s, "
             "not counted in the times)." if d["venv_setup_s"] else "")
    return "\n".join([
        "### 3. MAPF peers, unit model\n",
        f"`{r['command']}` ({r['seconds']:.0f} s). Profile {d['profile']} (every arc 1 s). "
        "Prioritized: agents planned one after another in the file's order, all at t = 0, "
        "each parking at its goal; every planner gets the same horizon H (an agent not "
        "arrived by H is not routed). w9-pathfinding: SpaceTimeAStar + ReservationTable "
        "(`Grid(edge_collision=True)`, `add_path(reserve_destination=True)`, `max_length=H`); "
        "pymapf: `space_time_astar` with one `Constraints` grown per agent as its "
        "PrioritizedPlanning builds them. Ours: `Fleet.plan` + commit, exact heuristic "
        "(cold: every agent has a new goal), budget 1M states. Peers run in `.venv-bench`, in "
        "a subprocess outside the repository." + setup + " *ms (common)* sums plan + reserve "
        "times over the agents every planner routed; *ratio* = that / w9's.\n",
        table(["what was run", "routed", "not routed", "common agents", "SoC (common)",
               "ms (common)", "ms (all)", "ratio / w9"], rows),
        "\nCross-check, w9 planning each agent against *our* routes of the agents before it "
        "(its optimal length must equal our arrival time): " + "; ".join(checks) + ".",
    ])


def sec_batch(r: dict[str, Any]) -> str:
    d = r["data"]
    rows = [[t["agents"], f"{t['batch_ok']}/{t['scens']}",
             f"{t['single_all_routed']}/{t['scens']}", f(t["single_routed_pct"], 1),
             f(t["sum_ratio_median"], 3), f(float(t["orders_median"]), 0),
             f(t["batch_s_median"]), f(t["single_s_median"])] for t in d["table"]]
    return "\n".join([
        "### Issue 13, route batches against one-by-one requests\n",
        f"`{r['command']}` ({r['seconds']:.0f} s). {d['map']}, the first 50 / 100 / 200 "
        "agents of each of its scen files even-1 … 5, all at t = 0, profile "
        f"{d['profile']}, exact heuristic, batch budget {d['batch_seconds']:g} s. *Batch*: "
        "`Fleet.plan_batch` (all or nothing); *one by one*: `Fleet.plan` per agent in file "
        "order (a refused one counts as failed). *Sum ratio*: batch / one-by-one sum of "
        "arrival times over the agents both routed (p50 over the files); times p50.\n",
        table(["agents", "batch ok", "one by one: all routed", "one by one: routed %",
               "sum ratio", "orders tried", "s per batch", "s one by one"], rows),
    ])


def _tenths(curve: list[int]) -> str:
    """Ten marks of a curve, evenly spaced (a 5,000-tick run's every 500th tick)."""
    step = max(1, len(curve) // 10)
    marks = curve[step - 1::step][:10]
    return (f"every {step}00: " if step > 1 else "") + ", ".join(map(str, marks))


def sec_league(runs: list[dict[str, Any]]) -> str:
    rows = []
    for r in runs:
        d = r["data"]
        ticks = int(d["ticks"])
        on_lorr = Path(d["instance"]).name == Path(LORR).name
        anchor = START_KIT.get(ticks) if on_lorr else None
        policy = ("adapter" + (" + make-way" if d["make_way"] else " (calibrated)")
                  if d["scheduler"] == "adapter" else d["scheduler"]
                  + (" + make-way" if d["make_way"] else ""))
        if d["readings"]["delay_until"] != "null":
            policy += f", delays {d['readings']['delay_until']}"
        rows.append([
            Path(d["instance"]).stem, f"{ticks:,}", policy, f(int(d["tasks_finished"])),
            f(anchor), f(int(d["tasks_finished"]) / anchor) if anchor else "–",
            _tenths(d["curve"]),
            d["conflicts"], d["deadlocks"], f"{d['routes_committed']:,}",
            f"{d['refusals_409']:,}", f"{d.get('made_way_routes', 0):,}",
            f"{d['release_wait_robot_ticks']:,}", f(d["wall_s"], 0)])
    cmds = "; ".join(f"`{r['command']}` ({r['seconds']:.0f} s)" for r in runs)
    return "\n".join([
        "### 7. Lifelong throughput by the League of Robot Runners' rules\n",
        f"{cmds}. Rules: the league's, as ../shared/lorr/README.md states them (bench/"
        "league_rules.py: planning points every agentCounter ticks, errands at a tick's end "
        "and in place the tick after assignment, delays that freeze a robot mid-move, swept "
        "1×1 boxes), the service over HTTP through the league adapter's policy (league.py's "
        "docstring; its readings calibrated against the judge: the service at 8708bb3 "
        f"counted {JUDGE['tasks']} in the league's simulator, curve "
        f"{', '.join(map(str, JUDGE['curve']))}). *start-kit*: the league's default planner "
        "on this instance (README): 1,000 ticks 523 (2026-12-23, the lower of two runs that "
        "day; 536; 561 on 2026-12-16), 5,000 ticks 1,984; *ratio* = tasks / start-kit (the "
        "issue's goal: 1.5). Executed trajectories checked by tests/support/checker.py "
        "(clearance 0.5). *release wait*: robot-ticks waiting for a release.\n",
        table(["instance", "ticks", "policy", "tasks", "start-kit", "ratio",
               "curve (every 100 ticks)", "conflicts", "deadlocks", "routes", "409s", "made way",
               "release wait", "wall s"], rows),
    ])


def sec_scale(runs: list[dict[str, Any]]) -> str:
    rows = []
    head = None
    for r in runs:
        d = r["data"]
        head = d
        for lv in d["levels"]:
            rows.append([f"{lv['agvs']} AGVs committed ({lv['windows']:,} windows), "
                         f"{lv['queries']} station requests — `{r['command']}`",
                         f(lv["cold_p50"], 1), f(lv["cold_p99"], 1), lv["cold_n"],
                         f(lv["warm_p50"], 1), f(lv["warm_p99"], 1), f(lv["rss_mib"], 0),
                         f"{lv['cache_tables']} / {f(lv['cache_mib'], 0)} MiB",
                         f(lv["commit_s_total"], 0)])
    assert head is not None
    levels = head["levels"]
    growth = ""
    if len(levels) >= 2:
        lo, hi = levels[0], levels[-1]
        per_agv = (hi["rss_mib"] - lo["rss_mib"]) * 1024 / max(1, hi["agvs"] - lo["agvs"])
        growth = (
            f"\n\nGrowth from {lo['agvs']} to {hi['agvs']} AGVs (×{hi['agvs'] / lo['agvs']:.0f}"
            f" committed): warm p50 ×{hi['warm_p50'] / lo['warm_p50']:.1f}, cold p50 "
            f"×{hi['cold_p50'] / lo['cold_p50']:.1f}, RSS +{hi['rss_mib'] - lo['rss_mib']:.0f}"
            f" MiB ({per_agv:.0f} KiB per AGV: its windows; the cache was full, at its cap, "
            "from the first level on).")
    if all("warm_under_10ms" in lv for lv in levels):
        shares = "; ".join(
            f"{lv['agvs']} AGVs {lv['warm_under_10ms']} / {lv['warm_under_100ms']} of "
            f"{lv['queries']}" for lv in levels)
        growth += (
            f" Warm requests within 10 ms / 100 ms: {shares} (the times are far from normal: "
            "a request is either quick or explores thousands of waiting alternatives, so the "
            "p50 of a few dozen requests moves a lot between runs).")
    return "\n".join([
        "### 4. Scale: a warehouse-20-40-10-2-2-sized map\n",
        f"{head['map']}: {head['cells']:,} free cells, {head['arcs']:,} arcs (built in "
        f"{head['map_build_s']:.1f} s), profile {head['profile']}. AGV k asks at 0.2·k s "
        "from a random cell to its own open-floor parking cell; levels are reached one after "
        "another on the same fleet. Requests go to a pool of 200 stations, each planned "
        "twice as a dry run with the exact heuristic on the fleet's own cache (default cap "
        f"{head['cache_cap_mib']:.0f} MiB): cold = first run when the station's table was "
        "not cached, warm = the same request again. RSS of the whole process (map, table, "
        f"cache; {head['rss_map_mib']:.0f} MiB after loading the map). Goals: warm p50 ≤ "
        f"{head['warm_target_ms']:.0f} ms, < 1 GiB at 1,000 AGVs.\n",
        table(["what was run", "cold p50 ms", "cold p99 ms", "cold n", "warm p50 ms",
               "warm p99 ms", "RSS MiB", "cache tables / size", "commit s (cumulative)"],
              rows) + growth,
    ])


def sec_vda5050(r: dict[str, Any]) -> str:
    d = r["data"]
    return (f"### VDA 5050: third-party virtual AGVs through the bridge (issue 22)\n\n"
            f"`{r['command']}` ({r['seconds']:.0f} s): {d['agvs']} vda-5050-lib 1.4.0 virtual "
            f"AGVs on mosquitto, a {d['grid']} confirmed grid, random errands for "
            f"{d['seconds']} s, driven by `agv-planner vda5050` through a real server.\n\n"
            + table(["errands done", "refused", "min separation m", "releases",
                     "release → vehicle p50 s", "p99 s", "base-end stops",
                     "… with an update due"],
                    [[d["errands_done"], d["errands_refused"], f(d["min_separation_m"]),
                      d["releases"], f(d["release_to_vehicle_p50_s"], 3),
                      f(d["release_to_vehicle_p99_s"], 3), d["base_end_stops"],
                      d["base_end_stops_update_due"]]]))


def sec_profile(r: dict[str, Any]) -> str:
    d = r["data"]
    rows = [[f"`{x['function']}`", f(x["share"] * 100, 1) + " %", f(x["tottime_s"], 3),
             f(x["calls"])] for x in d["tottime"][:12]]
    cum = [[f"`{x['function']}`", f(x["share"] * 100, 1) + " %", f(x["calls"])]
           for x in d["cumtime"][:14]]
    return "\n".join([
        "### Where the time goes (cProfile)\n",
        f"`{r['command']}` ({r['seconds']:.0f} s): {d['queries']} warm exact-heuristic "
        f"requests of the issue-2 scenario (100 AGVs committed), {d['total_s']:.2f} s "
        "profiled.\n",
        table(["function (own time)", "share", "s", "calls"], rows),
        "",
        table(["function (cumulative)", "share", "calls"], cum),
    ])


def _rates_table(first: str, unit: str, d: dict[str, Any], keys: tuple[str, ...]) -> str:
    """Rates per key (median, min, max over the rounds) of a benchmark's `median`/`rates`."""
    rows = [[k, f(d["median"][k], 0), f(min(d["rates"][k]), 0), f(max(d["rates"][k]), 0)]
            for k in keys]
    return table([first, f"{unit}, median", "min", "max"], rows)


def sec_durability(r: dict[str, Any]) -> str:
    d = r["data"]
    med = d["median"]
    return "\n".join([
        "### Issue 14, durability: commits per second, state on disk vs in memory\n",
        f"`{r['command']}` ({r['seconds']:.0f} s): the whole API in process (TestClient) on the "
        "8×8 demo map, each commit a `POST …/routes` then its `DELETE` (both journaled: one "
        f"SQLite transaction each, WAL, synchronous=FULL); {d['rounds']} rounds of "
        f"{d['commits']} commits per mode, the modes alternating.\n",
        _rates_table("AGV_STATE_PATH", "commits/s", d, ("off", "on")),
        f"\n- on / off: **{f(d['ratio'])}** (goal ≥ 0.8: {'met' if d['ratio_ok'] else 'missed'}); "
        f"on: **{f(med['on'], 0)} commits/s** (goal ≥ 200: "
        f"{'met' if d['rate_ok'] else 'missed'})",
    ])


def sec_failover(r: dict[str, Any]) -> str:
    d = r["data"]
    return "\n".join([
        "### Issue 26, several instances on one database: failover, and commits per second\n",
        f"`{r['command']}` ({r['seconds']:.0f} s): a real PostgreSQL and two `agv-planner "
        f"serve` on it; {d['kills']} times the leader killed (SIGKILL) and one write sent to "
        "the follower until it answered 201: the time from the kill to that answer. Then "
        "the whole API in process (as durability above), each commit a `POST …/routes` and "
        f"its `DELETE`, {d['rounds']} rounds of {d['commits']} per store, alternating.\n",
        f"- failover: p50 **{f(d['p50'])} s**, max **{f(d['max'])} s** (goal ≤ 2 s: "
        f"{'met' if d['p50_ok'] else 'missed'}; ≤ 5 s: {'met' if d['max_ok'] else 'missed'})",
        f"- a frozen leader (SIGSTOP, {len(d.get('frozen_s', []))} times): max "
        f"**{f(max(d.get('frozen_s') or [0.0]))} s**\n",
        _rates_table("state", "commits/s", d, ("memory", "sqlite", "postgresql")),
    ])


def sec_parallel(r: dict[str, Any]) -> str:
    d = r["data"]
    return "\n".join([
        "### Issue 12, two clients on one busy map\n",
        f"`{r['command']}` ({r['seconds']:.0f} s): warehouse-10-20-10-2-1 with {d['agvs']} AGVs "
        f"committed (engine {d['engine']}), dry-run route requests from one thread and from "
        f"two at once, {d['rounds']} rounds of {d['seconds']:g} s each, alternating.\n",
        _rates_table("clients", "requests/s", d, ("1", "2")),
        f"\n- two / one: **{f(d['ratio'])}** (goal ≥ {d['target']}: "
        f"{'met' if d['ok'] else 'missed'})",
    ])


def machine(load_start: float | None = None) -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "app"], capture_output=True,
                               text=True, cwd=ROOT).stdout.strip()
    except OSError:
        commit, dirty = "?", ""
    load = os.getloadavg()
    return (f"commit {commit}{' with uncommitted changes in app/' if dirty else ''}, "
            f"Python {platform.python_version()}, {os.cpu_count()} cores, load average "
            + ("" if load_start is None else f"{load_start:.1f} at the start, ")
            + f"{load[0]:.1f} at the end")


# -- plots -------------------------------------------------------------------------------
def plots(results: dict[str, dict[str, Any]], scale_runs: list[dict[str, Any]],
          docs: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    heur = results.get("heuristics", {}).get("data")
    core = results.get("core", {}).get("data")
    if heur:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        groups = [(name, {h: s["expanded_mean"] for h, s in res["heuristics"].items()})
                  for name, res in heur.items()]
        if core:
            t = core["table"]
            groups.append(("warehouse-10-20-10-2-1\n+100 AGVs", {
                "exact": t["exact (all)"]["expanded_mean"], "paper": t["paper"]["expanded_mean"],
                "manhattan": t["manhattan"]["expanded_mean"],
                "euclidean": t["euclidean"]["expanded_mean"]}))
        names = ["exact", "paper", "manhattan", "euclidean"]
        width = 0.2
        for i, h in enumerate(names):
            xs = [g + (i - 1.5) * width for g in range(len(groups))]
            ax.bar(xs, [vals.get(h, 0) for _, vals in groups], width, label=h)
        ax.set_xticks(range(len(groups)), [g for g, _ in groups], fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("mean expansions per route (stopped states)")
        ax.set_title("Expansions per heuristic (arrival times identical)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(docs / "bench-expansions.png", dpi=110)
        plt.close(fig)
        made.append("bench-expansions.png")
    levels = [lv for r in scale_runs for lv in r["data"]["levels"]]
    if levels:
        by = {}
        for lv in levels:
            by[lv["agvs"]] = lv  # a later (longer) run of the same level wins
        xs = sorted(by)
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for key, label, style in (("warm_p50", "warm p50", "o-"), ("warm_p99", "warm p99", "o--"),
                                  ("cold_p50", "cold p50", "s-"), ("cold_p99", "cold p99", "s--")):
            ax.plot(xs, [by[x][key] for x in xs], style, label=label)
        ax.axhline(10, color="grey", lw=0.8, ls=":", label="goal: warm p50 10 ms")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("AGVs committed")
        ax.set_ylabel("route planning time, ms")
        ax.set_title("Route time vs AGVs committed (39k-cell warehouse)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(docs / "bench-route-time.png", dpi=110)
        plt.close(fig)
        made.append("bench-route-time.png")
    return made


def render(results: dict[str, dict[str, Any]], extra_scale: list[dict[str, Any]],
           images: list[str], command: str, seconds: float, where: str) -> str:
    parts = [BEGIN, "",
             f"Produced by `{command}` in {seconds / 60:.1f} min ({where}); "
             f"generated {time.strftime('%Y-%m-%d %H:%M')}. Each table says what was run "
             "and the command that ran it; p50 is the median.", ""]
    for img in images:
        parts.append(f"![{img}]({img})")
    parts.append("")
    renderers = [("core", sec_core), ("heuristics", sec_heuristics),
                 ("algorithms", sec_algorithms), ("peers", sec_peers),
                 ("batch", sec_batch)]
    for name, fn in renderers:
        r = results.get(name)
        if r and r["data"]:
            parts += [fn(r), ""]
        elif r:
            parts += [f"### {name}: did not finish ({r['status']})\n\n```\n{r['log'][-1500:]}\n```",
                      ""]
    scale_runs = [r for r in [results.get("scale"), *extra_scale] if r and r.get("data")]
    if scale_runs:
        parts += [sec_scale(scale_runs), ""]
    if results.get("profile", {}).get("data"):
        parts += [sec_profile(results["profile"]), ""]
    if results.get("vda5050", {}).get("data"):
        parts += [sec_vda5050(results["vda5050"]), ""]
    if results.get("durability", {}).get("data"):
        parts += [sec_durability(results["durability"]), ""]
    if results.get("failover", {}).get("data"):
        parts += [sec_failover(results["failover"]), ""]
    if results.get("parallel", {}).get("data"):
        parts += [sec_parallel(results["parallel"]), ""]
    league = [r for n, r in sorted(results.items()) if n.startswith("league")]
    done = [r for r in league if r.get("data")]
    if done:
        done.sort(key=lambda r: (Path(r["data"]["instance"]).name != Path(LORR).name,
                                 r["data"]["make_way"], int(r["data"]["ticks"])))
        parts += [sec_league(done), ""]
    for r in league:
        if not r.get("data"):
            parts += [f"### {r['name']}: did not finish ({r['status']})\n\n```\n"
                      f"{r['log'][-1500:]}\n```", ""]
    parts.append(END)
    return "\n".join(parts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the issues' full sizes (slow)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", help="comma-separated subset of " + ",".join(ORDER))
    ap.add_argument("--docs", default=str(ROOT / "docs"))
    ap.add_argument("--keep", help="keep the JSON and logs in this folder")
    ap.add_argument("--scale-json", action="append", default=[],
                    help="also tabulate an earlier scale_bench.py --json result "
                         "(FILE=COMMAND)")
    ap.add_argument("--render-from", help="no runs: re-render from a --keep folder")
    args = ap.parse_args()
    plan = FULL if args.full else QUICK
    names = [n for n in ORDER if n in plan and (not args.only or n in args.only.split(","))]
    out_dir = Path(args.keep or tempfile.mkdtemp(prefix="bench-"))
    out_dir.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    if args.render_from:
        saved = json.loads((Path(args.render_from) / "run.json").read_text())
        results, seconds, argv = saved["results"], saved["seconds"], saved["argv"]
        where = saved.get("machine") or machine()
    else:
        load_start = os.getloadavg()[0]
        shared = [n for n in names if n not in ALONE]
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = {n: pool.submit(run_one, n, plan[n], out_dir) for n in shared}
            results = {n: fut.result() for n, fut in futures.items()}
        for n in names:  # then, one by one, those that measure the machine's two cores
            if n in ALONE:
                results[n] = run_one(n, plan[n], out_dir)
        seconds = time.perf_counter() - began
        argv = sys.argv[1:]
        where = machine(load_start)
        (out_dir / "run.json").write_text(json.dumps(
            {"results": results, "seconds": seconds, "argv": argv, "machine": where}))
    extra = []
    for item in args.scale_json:
        path, _, cmd = item.partition("=")
        extra.append({"command": cmd or path, "data": json.loads(Path(path).read_text())})
    docs = Path(args.docs)
    docs.mkdir(parents=True, exist_ok=True)
    scale_runs = [r for r in [results.get("scale"), *extra] if r and r.get("data")]
    images = plots(results, scale_runs, docs)
    shown: list[str] = []
    skip = False
    for a in argv:  # where the output went is not part of what was run
        if skip:
            skip = False
        elif a in ("--keep", "--docs", "--render-from", "--scale-json"):
            skip = True
        elif not a.startswith(("--keep=", "--docs=", "--render-from=", "--scale-json=")):
            shown.append(a)
    command = "make bench" if not shown else "bench/run_all.py " + " ".join(shown)
    block = render(results, extra, images, command, seconds, where)
    target = docs / "benchmarks.md"
    old = target.read_text() if target.exists() else ""
    if BEGIN in old and END in old:
        new = old[: old.index(BEGIN)] + block + old[old.index(END) + len(END):]
    else:
        new = ("# Benchmarks\n\nGenerated by `make bench` (bench/run_all.py); the notes after "
               "the tables are written by hand.\n\n" + block + "\n\n## Notes\n\n(none yet)\n")
    target.write_text(new)
    print(f"wrote {target} and {', '.join(images)} in {seconds:.0f} s "
          f"({sum(1 for r in results.values() if r['status'] == 'ok')}/{len(results)} ok)")
    if any(r["status"] != "ok" for r in results.values()):
        sys.exit(1)


if __name__ == "__main__":
    main()
