"""Issue 26, several instances on one database: failover time, and commits per second on
PostgreSQL beside SQLite and memory.

    .venv/bin/python bench/failover_bench.py [--kills 10] [--freezes 3] [--rounds 5]
                                             [--commits 150] [--json out.json]

A real PostgreSQL server (Debian's binaries, started here as tests/support/postgres.py
does) and two `agv-planner serve` processes on it. Each kill: SIGKILL of the leader, then
one write (`POST …/reservations`) sent again and again to the follower until it is
answered 201 — the failover time is from the kill to that answer — and the killed one
started again as the next follower; then the same with the leader frozen (SIGSTOP: its
sockets stay open, as on a machine that died without closing them). Then the journal's
cost: the whole API in process (TestClient, as bench/durability_bench.py) on the 8×8 demo
map, each commit a `POST …/routes` and its `DELETE`, with the state in memory, in SQLite
and in PostgreSQL (each change one transaction, synchronous_commit on, on the same
machine), the three alternating round by round. Goal (issue 26): failover p50 ≤ 2 s, max ≤ 5 s.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from durability_bench import one_round  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402

from app.main import create_app  # noqa: E402
from app.replica import STALE_S  # noqa: E402
from app.settings import Settings  # noqa: E402
from tests.support.postgres import PgServer, pg_bin  # noqa: E402
from tests.support.serving import ServiceProcess, free_port  # noqa: E402


def instance(url: str) -> ServiceProcess:
    port = free_port()
    me = f"http://127.0.0.1:{port}"
    import os

    env = {k: v for k, v in os.environ.items() if not k.startswith("AGV_")}
    env["PATH"] = str(ROOT / ".venv" / "bin") + os.pathsep + env.get("PATH", "")
    env.update(AGV_PORT=str(port), AGV_HOST="127.0.0.1", AGV_LOG_LEVEL="warning",
               AGV_STATE_URL=url, AGV_ADVERTISE_URL=me, AGV_DEMO_MAP="false")
    return ServiceProcess(["agv-planner", "serve"], port=port, base_env=env)


def role(url: str) -> str | None:
    try:
        r = httpx.get(f"{url}/readyz", timeout=2)
        return str(r.json()["role"]) if r.status_code == 200 else None
    except (httpx.HTTPError, ValueError, KeyError):
        return None


def wait_role(url: str, want: str, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while role(url) != want:
        if time.monotonic() > deadline:
            raise RuntimeError(f"{url} is not {want} after {timeout} s")
        time.sleep(0.05)


def failovers(url: str, kills: int, how: signal.Signals = signal.SIGKILL) -> list[float]:
    """Seconds from each kill (or freeze: SIGSTOP, the sockets left open as on a dead
    machine) of the leader to the first write the follower answered."""
    times: list[float] = []
    leader = instance(url)
    leader.wait(60)
    wait_role(leader.url, "leader")
    httpx.post(f"{leader.url}/v1/maps", json={"id": "m", "grid": {"rows": 8, "cols": 8}},
               timeout=30).raise_for_status()
    follower = instance(url)
    follower.wait(60)
    wait_role(follower.url, "follower")
    try:
        for k in range(kills):
            body = {"agv_id": f"crew-{k}", "node": 1 + k % 64, "start": 10.0 * k,
                    "end": 10.0 * k + 1}
            began = time.monotonic()
            leader.proc.send_signal(how)
            while True:
                try:
                    r = httpx.post(f"{follower.url}/v1/maps/m/reservations", json=body,
                                   timeout=5, headers={"Idempotency-Key": f"kill-{k}"})
                    if r.status_code == 201:
                        break
                except httpx.HTTPError:
                    pass
                time.sleep(0.01)
            times.append(time.monotonic() - began)
            print(f"{how.name} {k + 1}: {times[-1]:.2f} s", file=sys.stderr)
            leader.proc.send_signal(signal.SIGCONT)
            leader.stop()
            leader, follower = follower, instance(url)
            follower.wait(60)
            wait_role(follower.url, "follower")
    finally:
        leader.stop()
        follower.stop()
    return times


def commit_rates(url: str, tmp: str, rounds: int, commits: int, seed: int
                 ) -> dict[str, list[float]]:
    rng = random.Random(seed)
    nodes = list(range(1, 65))
    base: dict[str, Any] = {"api_keys": [], "demo_map": True}
    settings = {"memory": Settings(**base, state_path=""),
                "sqlite": Settings(**base, state_path=str(Path(tmp) / "state.sqlite")),
                "postgresql": Settings(**base, state_url=url)}
    rates: dict[str, list[float]] = {m: [] for m in settings}
    clients = {m: TestClient(create_app(s)) for m, s in settings.items()}
    for c in clients.values():
        c.__enter__()
    try:
        for c in clients.values():
            one_round(c, [(1, 64)] * 20)  # warm: heuristic tables, imports
        for _ in range(rounds):
            pairs = [(a, b) for a, b in (rng.sample(nodes, 2) for _ in range(commits))]
            for mode, c in clients.items():
                rates[mode].append(one_round(c, pairs))
    finally:
        for c in clients.values():
            c.__exit__(None, None, None)
    return rates


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--freezes", type=int, default=3, help="leaders frozen (SIGSTOP)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--commits", type=int, default=150, help="commits per round and store")
    ap.add_argument("--seed", type=int, default=26)
    ap.add_argument("--json")
    args = ap.parse_args()
    bindir = pg_bin()
    if bindir is None:
        sys.exit("failover_bench: PostgreSQL is not installed (apt-get install postgresql)")
    root = Path(tempfile.mkdtemp(prefix="agv-pg-bench-"))
    server = PgServer(bindir, root, free_port())
    try:
        server.init()
        server.start()
        times = failovers(server.database(), args.kills)
        frozen = failovers(server.database(), args.freezes, signal.SIGSTOP)
        with tempfile.TemporaryDirectory() as tmp:
            rates = commit_rates(server.database(), tmp, args.rounds, args.commits,
                                 args.seed)
    finally:
        server.stop()
        shutil.rmtree(root, ignore_errors=True)
    med = {m: statistics.median(v) for m, v in rates.items()}
    p50, worst = statistics.median(times), max(times)
    print(f"failover over {len(times)} kills: p50 {p50:.2f} s, max {worst:.2f} s "
          "(goal ≤ 2 s, ≤ 5 s)")
    if frozen:
        print(f"frozen leader over {len(frozen)} freezes: p50 {statistics.median(frozen):.2f}"
              f" s, max {max(frozen):.2f} s (its heartbeat {STALE_S:g} s old, then its "
              "sessions ended)")
    print("| state | commits/s, median | min | max |")
    print("|---|---|---|---|")
    for m in rates:
        print(f"| {m} | {med[m]:.0f} | {min(rates[m]):.0f} | {max(rates[m]):.0f} |")
    out: dict[str, Any] = {"kills": len(times), "failover_s": times, "p50": p50,
                           "max": worst, "p50_ok": p50 <= 2.0, "max_ok": worst <= 5.0,
                           "frozen_s": frozen, "rounds": args.rounds,
                           "commits": args.commits, "rates": rates, "median": med}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
