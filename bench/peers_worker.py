"""Runs inside .venv-bench (never imports the project): the MAPF peers on one instance.

    .venv-bench/bin/python bench/peers_worker.py instance.json result.json

Run with a working directory outside the repository: w9-pathfinding's wheel installs a
top-level `tests` package into site-packages.

Instance: {"rows": [...], "agents": [[sx, sy, gx, gy], ...], "horizon": H,
           "ours": [[[x, y], ...] or null, ...]}   (our routes as unit-time paths)
Per planner, agents are planned one after another (prioritized, in the given order) with
a fixed horizon H; every routed agent parks at its goal for good.
- w9: SpaceTimeAStar.find_path(max_length=H) + ReservationTable.add_path(
  reserve_destination=True) on Grid(edge_collision=True) (vertex and swap conflicts).
- pymapf: space_time_astar(max_timestep=H) with one Constraints object grown after each
  agent exactly as its PrioritizedPlanning builds it (vertex per step, the goal for every
  later step up to H, the reverse move per step), instead of rebuilding it per agent.
- check: w9 plans agent k against *our* routes of agents 0 … k-1 (same earlier agents):
  its optimal length must equal our arrival time.
"""

from __future__ import annotations

import json
import sys
import time


def w9_run(rows: list[str], agents: list[list[int]], horizon: int,
           given: list[list[list[int]] | None] | None = None) -> dict[str, list]:
    from w9_pathfinding.envs import Grid
    from w9_pathfinding.mapf import ReservationTable, SpaceTimeAStar

    weights = [[1.0 if c == "." else -1.0 for c in row] for row in rows]
    grid = Grid(weights, edge_collision=True)
    table = ReservationTable(grid)
    planner = SpaceTimeAStar(grid)
    lengths: list[int | None] = []
    ms: list[float] = []
    for k, (sx, sy, gx, gy) in enumerate(agents):
        t0 = time.perf_counter()
        path = planner.find_path((sx, sy), (gx, gy), max_length=horizon,
                                 reservation_table=table)
        if given is None and path:
            table.add_path(path, start_time=0, reserve_destination=True)
        ms.append((time.perf_counter() - t0) * 1000)
        lengths.append(len(path) - 1 if path else None)
        if given is not None and given[k]:
            table.add_path([tuple(c) for c in given[k]], start_time=0,  # type: ignore[misc]
                           reserve_destination=True)
    return {"length": lengths, "ms": ms}


def pymapf_run(rows: list[str], agents: list[list[int]], horizon: int) -> dict[str, list]:
    from pymapf import Constraints, GridMap, space_time_astar

    grid = GridMap([[0 if c == "." else 1 for c in row] for row in rows])
    constraints = Constraints()
    lengths: list[int | None] = []
    ms: list[float] = []
    for sx, sy, gx, gy in agents:
        t0 = time.perf_counter()
        path = space_time_astar(grid, (sy, sx), (gy, gx), constraints=constraints,
                                max_timestep=horizon)
        if path:
            for t, cell in enumerate(path):
                constraints.add_vertex(cell, t)
            for t in range(len(path), horizon + 1):
                constraints.add_vertex(path[-1], t)
            for t in range(len(path) - 1):
                constraints.add_edge(path[t + 1], path[t], t + 1)
        ms.append((time.perf_counter() - t0) * 1000)
        lengths.append(len(path) - 1 if path else None)
    return {"length": lengths, "ms": ms}


def main() -> None:
    with open(sys.argv[1]) as f:
        spec = json.load(f)
    rows, agents, horizon = spec["rows"], spec["agents"], spec["horizon"]
    out: dict[str, object] = {}
    for name in spec.get("planners", ["w9", "pymapf"]):
        began = time.perf_counter()
        try:
            if name == "w9":
                out[name] = w9_run(rows, agents, horizon)
            else:
                out[name] = pymapf_run(rows, agents, horizon)
        except Exception as exc:  # a peer that breaks is reported, not fatal
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
        out[name + "_s"] = time.perf_counter() - began
    if spec.get("ours"):
        out["check_w9"] = w9_run(rows, agents, horizon, given=spec["ours"])
    with open(sys.argv[2], "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
