"""Benchmark: the controller's time per control step on the lock-step floor, by fleet size.

The paper warehouse (1008 robots, frequency 5, level 1) and the same warehouse scaled with the
fleet (floor area, station blocks, task frequency proportional), each size in a fresh process,
for `--steps` control steps; the first `--warmup` (the fleet leaving its stations) are left out.
Printed per size: the median, 95th percentile and maximum controller time per step (plan +
update), microseconds per robot, peak memory, and the median beside the paper's own figure
(about 0.7 s per step at 1008 robots, Matlab on an i7-6700) as a ratio; then the cost exponent
b of the median ~ robots**b over the sizes.

    python tools/bench_planner.py [--steps 600] [--warmup 100] [--sizes 1008,2016,4032,10080]
                                  [--planner-workers N]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchhelp import exponent, in_fresh_process, peak_memory_mib, scaled  # noqa: E402

from whsumo.api import simulation  # noqa: E402

PAPER_S_PER_STEP = 0.7  # the paper's saturated controller time at 1008 robots


def measure(robots: int, steps: int, warmup: int, workers: int) -> dict:
    scenario = scaled(robots)
    times, moving = [], []
    started = time.perf_counter()
    extra = {"planner_workers": workers} if workers > 1 else {}
    with simulation(scenario, "discrete", **extra) as sim:
        ready = time.perf_counter() - started
        started = time.perf_counter()
        for i in range(steps):
            info = sim.step()
            if i >= warmup:
                times.append(info.cal_time)
                moving.append(info.status.moving)
        wall = time.perf_counter() - started
        finished = sim.books.board.finished
        conflicts = sim.world.safety()["conflicts"]
        sectors = len(sim.layout.sectors)
    ms = np.array(times) * 1000
    return {
        "robots": robots,
        "sectors": sectors,
        "median": float(np.median(ms)),
        "p95": float(np.percentile(ms, 95)),
        "max": float(ms.max()),
        "moving": float(np.mean(moving)),
        "finished": finished,
        "conflicts": conflicts,
        "wall": wall,
        "ready": ready,
        "peak_mib": peak_memory_mib(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--sizes", default="250,1008,2016,4032")
    parser.add_argument("--planner-workers", type=int, default=1)
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # a size, in this process
    args = parser.parse_args(argv)
    if args.one is not None:
        print(json.dumps(measure(args.one, args.steps, args.warmup, args.planner_workers)))
        return 0
    sizes = [int(s) for s in args.sizes.split(",")]
    print(
        f"discrete engine, frequency 5 per 1008 robots, level 1, {args.steps} steps "
        f"({args.warmup} warm-up steps not counted), {args.planner_workers} planning "
        "process(es); controller ms per step"
    )
    print(
        f"{'robots':>7} {'sectors':>7} {'median':>8} {'p95':>8} {'max':>8} {'us/robot':>8} "
        f"{'vs paper':>8} {'moving':>7} {'done':>6} {'confl':>5} {'peak MiB':>9} {'wall s':>7}"
    )
    rows = []
    extra = [
        "--steps",
        str(args.steps),
        "--warmup",
        str(args.warmup),
        "--planner-workers",
        str(args.planner_workers),
    ]
    for robots in sizes:
        row = in_fresh_process(Path(__file__), robots, extra)
        rows.append(row)
        paper = PAPER_S_PER_STEP * 1000 * robots / 1008  # the paper's figure, scaled linearly
        print(
            f"{row['robots']:>7} {row['sectors']:>7} {row['median']:>8.1f} "
            f"{row['p95']:>8.1f} {row['max']:>8.1f} "
            f"{1000 * row['median'] / row['robots']:>8.1f} {paper / row['median']:>7.0f}x "
            f"{row['moving']:>7.0f} {row['finished']:>6} {row['conflicts']:>5} "
            f"{row['peak_mib']:>9.0f} {row['wall']:>7.1f}",
            flush=True,
        )
    print(
        "vs paper = the paper's 0.7 s per step at 1008 robots (scaled linearly with the "
        "fleet) over this median: how many times faster"
    )
    if len(rows) > 2:
        b = exponent([r["robots"] for r in rows], [r["median"] for r in rows])
        print(f"cost exponent (median ms/step ~ robots^b) over {len(rows)} sizes: b = {b:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
