"""Where the compiled engine's time goes: `perf record` over warm searches at scale.

    .venv/bin/python bench/native_profile.py [--agvs 1000] [--seconds 15] [--top 25]

The scale benchmark's scene (scale_bench.py: the 39k-cell map, AGVs committed one after
another to their own parking cells, §6 profile) up to `--agvs`, then 40 dry-run requests
to its stations, each planned once to warm its table, then again and again for
`--seconds` while `perf record -g` samples this process; prints perf's own-time table
(the first `--top` symbols). Needs Linux perf (Debian's linux-perf). Not run by `make
bench`: its table is a diagnosis, not a figure to track.

`pip install` builds the engine stripped (pybind11 strips Release builds), so perf names
its functions only by address. For names, build a copy with symbols and put it in place
of the installed one for the run (`pip install -e .` puts the stripped one back):

    cmake -S native -B /tmp/prof-build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \\
          -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O3 -g -fno-omit-frame-pointer" \\
          -Dpybind11_DIR="$(python -c 'import pybind11; print(pybind11.get_cmake_dir())')" \\
          -DPython_EXECUTABLE=.venv/bin/python
    ninja -C /tmp/prof-build
    cp /tmp/prof-build/_engine*.so .venv/lib/python3.11/site-packages/app/core/

(pybind11 from any environment that has it, e.g. a scratch venv with `pip install
pybind11`.)
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import subprocess
import sys
import tempfile
import threading

from common import HEADINGS, PLAN_ERRORS, PROFILE_S6, Background, commit_background, new_fleet
from scale_bench import SPACING, draw_cells, scale_map


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agvs", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args()
    perf = shutil.which("perf")
    if perf is None:
        sys.exit("perf not found: apt-get install linux-perf")
    wmap = scale_map()
    rng = random.Random(args.seed)
    pool, parking, starts = draw_cells(wmap, rng)
    fleet = new_fleet("profile", wmap, PROFILE_S6)
    bg = Background()
    commit_background(fleet, args.agvs, rng, starts, parking, spacing=SPACING, stats=bg)
    print(f"{bg.committed} AGVs committed in {bg.seconds:.0f} s", flush=True)
    horizon = SPACING * bg.committed
    requests: list[tuple[int, int, float, str]] = []
    while len(requests) < 40:
        req = (rng.choice(starts), rng.choice(pool), round(rng.uniform(0.0, horizon), 3),
               rng.choice(HEADINGS))
        try:
            fleet.plan("probe", *req, dry_run=True)
        except PLAN_ERRORS:
            continue
        requests.append(req)

    stop = threading.Event()

    def loop() -> None:
        while not stop.is_set():
            for req in requests:
                fleet.plan("probe", *req, dry_run=True)

    worker = threading.Thread(target=loop)
    worker.start()
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        try:
            subprocess.run([perf, "record", "-F", "999", "-g", "-o", data, "-p",
                            str(os.getpid()), "--", "sleep", str(args.seconds)],
                           check=True, capture_output=True)
        finally:
            stop.set()
            worker.join()
        report = subprocess.run([perf, "report", "-i", data, "--no-children", "--sort",
                                 "symbol", "-g", "none", "--stdio"],
                                check=True, capture_output=True, text=True).stdout
    rows = [line for line in report.splitlines() if "%" in line and not line.startswith("#")]
    print(f"perf, {args.seconds:.0f} s of warm dry runs, own time by symbol:")
    for line in rows[: args.top]:
        print(line.rstrip()[:140])


if __name__ == "__main__":
    main()
