"""Build a League of Robot Runners instance in the league's formats from a MovingAI map:
robots, a stream of two-errand tasks (a shelf face, then a drop-off station), the
warehouse_small instance's delay model.

    .venv/bin/python bench/make_lorr_instance.py \\
        --map ../shared/maps/warehouse-10-20-10-2-1.map --robots 100 --tasks 10000 \\
        --out bench/instances/warehouse-10-20-10-2-1_100

The map is the MovingAI benchmark's (Stern et al., SoCS 2019), rewritten in the league's
alphabet: `@` for every blocked cell, `E` for the *stations* (the free cells of the first
and last free column: the map's open ends, where a warehouse has its pick-and-pack
stations) and `S` for the *shelf faces* (free cells beside a rack); `.` elsewhere. A task
is two errands: a shelf face, then a station, both drawn uniformly (seeded). Robots start
on distinct free cells, neither stations nor shelf faces, drawn uniformly. The agents and
tasks files begin with a `#` comment line, which the league skips. Deterministic for a
given seed.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from lorr_files import read_map  # noqa: E402

#: The warehouse_small instance's delays (../shared/lorr/warehouse_small, LoRR 2026).
DELAYS = {"seed": 0, "minDelay": 1, "maxDelay": 5, "eventModel": "bernoulli",
          "pDelay": 0.02, "poissonLambda": 2.0, "durationModel": "gaussian",
          "gaussMeanRatio": 0.5, "gaussStdRatio": 0.35}


def classify(rows: list[str]) -> list[str]:
    """The map in the league's alphabet: `@` blocked; `E` stations: the free cells of the
    first and last free column (the open ends of a warehouse map); `S` shelf faces: free
    cells beside an obstacle inside the outer wall (a rack); `.` the rest."""
    h, w = len(rows), len(rows[0])
    free = [[c in ".GES" for c in row] for row in rows]
    columns = [x for x in range(w) if any(free[y][x] for y in range(h))]
    ends = {columns[0], columns[-1]}

    def rack(y: int, x: int) -> bool:
        return 0 < y < h - 1 and 0 < x < w - 1 and not free[y][x]

    out: list[str] = []
    for y in range(h):
        line = []
        for x in range(w):
            if not free[y][x]:
                line.append("@")
            elif x in ends:
                line.append("E")
            elif any(rack(y + dy, x + dx) for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0))):
                line.append("S")
            else:
                line.append(".")
        out.append("".join(line))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--map", type=Path, required=True)
    parser.add_argument("--robots", type=int, default=100)
    parser.add_argument("--tasks", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    grid = read_map(args.map)
    width, height = grid.width, grid.height
    league = classify(list(grid.rows))
    cells = {c: [y * width + x for y in range(height) for x in range(width)
                 if league[y][x] == c] for c in ".ES"}
    rng = random.Random(args.seed)
    starts = rng.sample(cells["."], args.robots)
    tasks = [(rng.choice(cells["S"]), rng.choice(cells["E"])) for _ in range(args.tasks)]
    name = args.out.name
    out = args.out
    (out / "maps").mkdir(parents=True, exist_ok=True)
    (out / "agents").mkdir(exist_ok=True)
    (out / "tasks").mkdir(exist_ok=True)
    (out / "maps" / f"{args.map.stem}.map").write_text(
        "\n".join(["type octile", f"height {height}", f"width {width}", "map", *league]) + "\n")
    (out / "agents" / f"{name}.agents").write_text(
        f"# {args.robots} robots on {args.map.name}, seed {args.seed} (bench/"
        "make_lorr_instance.py)\n" + f"{len(starts)}\n" + "".join(f"{s}\n" for s in starts))
    (out / "tasks" / f"{name}.tasks").write_text(
        f"# two errands a task: a shelf face, then a station (seed {args.seed})\n"
        + f"{len(tasks)}\n" + "".join(f"{a},{b}\n" for a, b in tasks))
    spec = {"mapFile": f"maps/{args.map.stem}.map", "agentFile": f"agents/{name}.agents",
            "teamSize": args.robots, "taskFile": f"tasks/{name}.tasks",
            "numTasksReveal": 1, "agentCounter": 10, "version": "2026 LoRR",
            "agentSize": 1.0, "delayConfig": DELAYS}
    (out / f"{name}.json").write_text(json.dumps(spec, indent=4) + "\n")
    print(f"wrote {out}: {width}×{height}, {len(cells['E'])} stations, {len(cells['S'])} "
          f"shelf faces, {args.robots} robots, {len(tasks)} tasks")


if __name__ == "__main__":
    main()
