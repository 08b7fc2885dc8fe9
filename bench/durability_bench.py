"""Issue 14, durability: route commits per second with the state on disk vs in memory.

    .venv/bin/python bench/durability_bench.py [--rounds 7] [--commits 200] [--json out.json]

The whole API in process (FastAPI's TestClient: routing, validation, planning, the
journal), on the 8×8 demo map: each commit is `POST …/routes` (AGV A from a random node
to another, start time 0) followed by `DELETE …/routes/A`, so every commit plans against
the same empty table and the only difference between the two modes is the journal: with
AGV_STATE_PATH each of the two changes is one SQLite transaction (WAL,
synchronous=FULL: an fsync) before its answer. The modes alternate round by round in one
process (the machine's noise hits both alike); the table quotes medians over the rounds
and the ratio on / off. Goal (issue 14): on ≥ 0.8× off and ≥ 200 commits/s.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fastapi.testclient import TestClient  # noqa: E402

from app.main import create_app  # noqa: E402
from app.settings import Settings  # noqa: E402


def one_round(client: TestClient, pairs: list[tuple[int, int]]) -> float:
    """Commits per second over `pairs` (each: commit, then release)."""
    began = time.perf_counter()
    for start, goal in pairs:
        r = client.post("/v1/maps/paper-8x8/routes",
                        json={"agv_id": "A", "start": start, "goal": goal, "start_time": 0.0})
        assert r.status_code == 201, r.text
        assert client.delete("/v1/maps/paper-8x8/routes/A").status_code == 204
    return len(pairs) / (time.perf_counter() - began)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--commits", type=int, default=200, help="commits per round and mode")
    ap.add_argument("--seed", type=int, default=14)
    ap.add_argument("--json")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    nodes = list(range(1, 65))
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "state.sqlite")
        base = {"api_keys": [], "demo_map": True}
        apps = {"off": create_app(Settings(**base, state_path="")),
                "on": create_app(Settings(**base, state_path=path))}
        rates: dict[str, list[float]] = {"off": [], "on": []}
        with TestClient(apps["off"]) as off, TestClient(apps["on"]) as on:
            clients = {"off": off, "on": on}
            one_round(off, [(1, 64)] * 20)  # warm: heuristic tables, imports
            one_round(on, [(1, 64)] * 20)
            for _ in range(args.rounds):
                pairs = [tuple(rng.sample(nodes, 2)) for _ in range(args.commits)]
                for mode in ("off", "on"):
                    rates[mode].append(one_round(clients[mode], pairs))  # type: ignore[arg-type]
        size = Path(path).stat().st_size
    med = {m: statistics.median(v) for m, v in rates.items()}
    ratio = med["on"] / med["off"]
    print("| mode | commits/s, median | min | max |")
    print("|---|---|---|---|")
    for m in ("off", "on"):
        print(f"| {m} | {med[m]:.0f} | {min(rates[m]):.0f} | {max(rates[m]):.0f} |")
    print(f"on / off = {ratio:.2f} (goal ≥ 0.8); on = {med['on']:.0f}/s (goal ≥ 200)")
    out: dict[str, Any] = {"rounds": args.rounds, "commits": args.commits, "rates": rates,
                           "median": med, "ratio": ratio, "file_bytes": size,
                           "ratio_ok": ratio >= 0.8, "rate_ok": med["on"] >= 200}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
