"""Shared helpers of the benchmarks: maps, profiles, seeded instances, statistics.

Only the public API of `app.core` is used; nothing here is imported by the service.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import resource
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from app.core import (  # noqa: E402
    Fleet,
    HeuristicCache,
    NoRoute,
    PlanningBudget,
    PlanningBudgetExceeded,
    PlanningEngine,
    RouteRejected,
    VehicleProfile,
    WarehouseMap,
    engine,
    grid_map,
    load_movingai,
    parse_movingai,
)

MAPS = (ROOT / ".." / "shared" / "maps").resolve()


def engine_option(ap: argparse.ArgumentParser) -> None:
    """--engine: which SIPP plans (default: AGV_PLANNING_ENGINE, else native when built)."""
    ap.add_argument("--engine", choices=engine.ENGINES, default=None)


def select_engine(name: str | None) -> PlanningEngine:
    """The engine asked for (else AGV_PLANNING_ENGINE, else the default): the benchmark
    hands it to the fleets it makes (new_fleet's `engine`)."""
    return PlanningEngine.named(name or os.environ.get("AGV_PLANNING_ENGINE"))
HEURISTIC_ORDER = ("exact", "paper", "manhattan", "euclidean")
HEADINGS = ("N", "E", "S", "W")

#: planning-model.md §6 default profile: v = 1, a = d = 2, t_r = 1, clearance 0.5.
PROFILE_S6 = VehicleProfile(1.0, 2.0, 2.0, 1.0, 0.5)
#: §6 reference run: v = 1, a = d = 0.5, t_r = 1.5 (clearance ≥ v/(2a) = 1.0).
PROFILE_REF = VehicleProfile(1.0, 0.5, 0.5, 1.5, 1.0)
#: §4 unit MAPF model: v = 1, instantaneous a/d, free rotation, clearance 0.5.
PROFILE_UNIT = VehicleProfile(1.0, None, None, 0.0, 0.5)

#: Benchmarks measure; they should not be cut short by the service's default budget.
BIG_BUDGET = PlanningBudget(max_expansions=5_000_000, max_seconds=120.0)

PLAN_ERRORS = (NoRoute, RouteRejected, PlanningBudgetExceeded)


def profile_text(p: VehicleProfile) -> str:
    a = "inst." if p.acceleration is None else f"{p.acceleration:g}"
    d = "inst." if p.deceleration is None else f"{p.deceleration:g}"
    return f"v={p.speed:g}, a={a}, d={d}, t_r={p.rotation_time:g}, c={p.clearance:g}"


# -- maps --------------------------------------------------------------------------------
def map_file(name: str) -> Path | None:
    path = MAPS / f"{name}.map"
    return path if path.is_file() else None


def need_map(name: str) -> Path:
    """The map's path, or exit 0 with a message (the benchmark is skipped, not failed)."""
    path = map_file(name)
    if path is None:
        print(f"SKIP: {MAPS / (name + '.map')} is absent (../shared/maps from the repo root)")
        sys.exit(0)
    return path


def read_cells(path: Path) -> list[str]:
    """The H rows of a MovingAI map, '.' free, anything else blocked."""
    lines = path.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().lower() == "map")
    height = int(next(line.split()[1] for line in lines if line.lower().startswith("height")))
    return [line.rstrip("\r") for line in lines[i + 1 : i + 1 + height]]


def cells_to_map(rows: Sequence[str]) -> WarehouseMap:
    text = f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows)
    return parse_movingai(text)


def tiled_rows(rows: Sequence[str], nx: int, ny: int) -> list[str]:
    """Tile the interior (border stripped) nx × ny times and put one border around it."""
    inner = [row[1:-1] for row in rows[1:-1]]
    body = [row * nx for row in inner] * ny
    wall = "@" * (len(body[0]) + 2)
    return [wall, *("@" + row + "@" for row in body), wall]


def shelf_rows(width: int, height: int, shelf_w: int = 10, shelf_h: int = 2,
               aisle: int = 1, margin: int = 3) -> list[str]:
    """A generated shelf layout: blocks shelf_w × shelf_h separated by 1-cell aisles,
    an open margin on the left and right (the MovingAI warehouse maps' pattern)."""
    grid = [["."] * width for _ in range(height)]
    for x in range(width):
        grid[0][x] = grid[height - 1][x] = "@"
    for y in range(height):
        grid[y][0] = grid[y][width - 1] = "@"
    y = 2
    while y + shelf_h < height - 1:
        x = margin + 1
        while x + shelf_w < width - margin:
            for dy in range(shelf_h):
                for dx in range(shelf_w):
                    grid[y + dy][x + dx] = "@"
            x += shelf_w + aisle
        y += shelf_h + aisle
    return ["".join(r) for r in grid]


def load(name: str) -> WarehouseMap:
    if name == "paper-8x8":
        return grid_map(8, 8)
    return load_movingai(need_map(name))


def cell_of(wmap: WarehouseMap, node_id: int) -> tuple[int, int]:
    assert wmap.cols is not None
    return (node_id - 1) % wmap.cols, (node_id - 1) // wmap.cols


def node_of(wmap: WarehouseMap, x: int, y: int) -> int:
    assert wmap.cols is not None
    return y * wmap.cols + x + 1


def parking_cells(wmap: WarehouseMap) -> list[int]:
    """Cells where a vehicle may park for good without walling anyone in: all 8 neighbours
    free, both coordinates even (so two parked vehicles never stand side by side). On the
    MovingAI warehouse maps these are the open areas beside the shelf blocks, where pick
    and drop stations are; a vehicle parked in a 1-cell aisle would cut the aisle for good
    (the planner parks every route at its goal with no end, §4)."""
    assert wmap.rows is not None and wmap.cols is not None
    free = set(wmap.node_ids)
    out = []
    for nid in wmap.node_ids:
        assert isinstance(nid, int)
        x, y = cell_of(wmap, nid)
        if x % 2 or y % 2 or not (0 < x < wmap.cols - 1 and 0 < y < wmap.rows - 1):
            continue
        if all(node_of(wmap, x + dx, y + dy) in free
               for dx in (-1, 0, 1) for dy in (-1, 0, 1)):
            out.append(nid)
    return out


def stations(wmap: WarehouseMap, count: int, rng: random.Random) -> list[int]:
    """`count` station cells (node ids), drawn from `parking_cells`."""
    return sorted(rng.sample(parking_cells(wmap), count))


# -- statistics ----------------------------------------------------------------------------
def pct(values: Iterable[float], q: float) -> float:
    data = sorted(values)
    if not data:
        return math.nan
    # numpy's default (linear) percentile, without numpy.
    pos = (len(data) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(data) - 1)
    return data[lo] + (data[hi] - data[lo]) * (pos - lo)


def mean(values: Iterable[float]) -> float:
    data = list(values)
    return sum(data) / len(data) if data else math.nan


def rss_mib() -> float:
    """Resident set size now (psutil), else the peak (resource)."""
    try:
        import psutil

        return float(psutil.Process(os.getpid()).memory_info().rss) / 2**20
    except ImportError:  # pragma: no cover
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# -- fleets ----------------------------------------------------------------------------------
def new_fleet(name: str, wmap: WarehouseMap, profile: VehicleProfile,
              cache: HeuristicCache | None = None, engine: PlanningEngine | None = None
              ) -> Fleet:
    return Fleet(name, wmap, profile, cache if cache is not None else HeuristicCache(), BIG_BUDGET,
                 max_agvs=100_000, clock=lambda: 0.0, engine=engine)


@dataclass
class Background:
    committed: int = 0
    start_refused: int = 0  # the drawn start was held at the start time: redrawn
    failed: int = 0  # no route / budget for a drawn pair: redrawn
    seconds: float = 0.0


def commit_background(
    fleet: Fleet,
    count: int,
    rng: random.Random,
    starts: list[int],
    goals: list[int],
    t0: float = 0.0,
    spacing: float = 0.5,
    heuristic: str = "exact",
    prefix: str = "bg",
    stats: Background | None = None,
) -> Background:
    """Commit AGVs until `count` are committed (`stats` carries on an earlier call): AGV k
    asks at t0 + k·spacing, from a start drawn from `starts` (removed once drawn) to a goal
    drawn from `goals` (removed once used: it parks there for good)."""
    stats = stats or Background()
    began = time.perf_counter()
    k = stats.committed
    while stats.committed < count and goals:
        if not starts:
            raise RuntimeError("ran out of start cells")
        t = t0 + k * spacing
        si = rng.randrange(len(starts))
        gi = rng.randrange(len(goals))
        start, goal = starts[si], goals[gi]
        heading = rng.choice(HEADINGS)
        try:
            fleet.plan(f"{prefix}-{k}", start, goal, t, heading, "sipp", heuristic)
        except NoRoute as exc:
            if "start node" in exc.detail:
                stats.start_refused += 1
            else:
                stats.failed += 1
            starts.pop(si)  # a start that failed once is not drawn again
            continue
        except (RouteRejected, PlanningBudgetExceeded):
            stats.failed += 1
            starts.pop(si)
            continue
        starts.pop(si)
        goals.pop(gi)
        stats.committed += 1
        k += 1
    stats.seconds += time.perf_counter() - began
    return stats


def write_json(path: str | None, data: object) -> None:
    if path:
        Path(path).write_text(json.dumps(data, indent=1, default=float))


def fmt(x: float, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    return f"{x:.{digits}f}"
