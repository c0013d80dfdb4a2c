"""Benchmark: controller time per control step of the discrete engine at several fleet sizes.

Runs the paper scenario (1008 robots, frequency 5, level 1) and the same warehouse scaled to
250, 2016 and 4032 robots (floor area, station blocks, fleet and task frequency all scaled by
the same factor, so the load per robot stays the same) for a fixed number of control steps,
and prints the median, 95th percentile and maximum controller time per step. The first
`--warmup` steps (fleet leaving its stations) are left out of the figures. One process, one
core: nothing here is parallel.

    python tools/bench_planner.py [--steps 600] [--warmup 100] [--sizes 250,1008,2016,4032]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from whsumo.api import simulation  # noqa: E402
from whsumo.config import load_scenario  # noqa: E402

PAPER_ROBOTS = 1008


def scaled(robots: int):
    """The paper scenario scaled to `robots` (floor area and blocks proportional)."""
    base = load_scenario(ROOT / "scenarios" / "paper.toml")
    factor = robots / PAPER_ROBOTS
    side = math.sqrt(factor)
    layout = base.layout
    blocks = {
        kind: {"blocks": max(1, math.ceil(getattr(layout, kind).blocks * factor))}
        for kind in ("robot", "task", "working")
    }
    return base.with_overrides(
        layout={"floor_m": [layout.floor_m[0] * side, layout.floor_m[1] * side], **blocks},
        fleet={"robots": robots, "start": "spread"},
        tasks={"count": 10**6, "frequency": base.tasks.frequency * factor},
        uncertainty={"level": 1},
    )


def measure(robots: int, steps: int, warmup: int) -> dict[str, float]:
    scenario = scaled(robots)
    times = []
    moving = []
    with simulation(scenario, "discrete") as sim:
        started = time.perf_counter()
        for i in range(steps):
            info = sim.step()
            if i >= warmup:
                times.append(info.cal_time)
                moving.append(info.status.moving)
        wall = time.perf_counter() - started
        finished = sim.controller.board.finished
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
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--sizes", default="250,1008,2016,4032")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    print(
        f"discrete engine, frequency 5 per 1008 robots, level 1, {args.steps} steps "
        f"({args.warmup} warm-up steps not counted); controller ms per step"
    )
    print(
        f"{'robots':>7} {'sectors':>7} {'median':>8} {'p95':>8} {'max':>8} "
        f"{'moving':>7} {'done':>6} {'confl':>5} {'wall s':>7} {'us/robot':>8}"
    )
    rows = []
    for robots in sizes:
        row = measure(robots, args.steps, args.warmup)
        rows.append(row)
        print(
            f"{row['robots']:>7} {row['sectors']:>7} {row['median']:>8.1f} "
            f"{row['p95']:>8.1f} {row['max']:>8.1f} {row['moving']:>7.0f} "
            f"{row['finished']:>6} {row['conflicts']:>5} {row['wall']:>7.1f} "
            f"{1000 * row['median'] / row['robots']:>8.1f}",
            flush=True,
        )
    if len(rows) > 1:
        first, last = rows[0], rows[-1]
        fleet_ratio = last["robots"] / first["robots"]
        time_ratio = last["median"] / first["median"]
        print(
            f"fleet x{fleet_ratio:.1f} -> median controller time x{time_ratio:.2f} "
            f"({'no faster than linear' if time_ratio <= fleet_ratio * 1.1 else 'SUPERLINEAR'})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
