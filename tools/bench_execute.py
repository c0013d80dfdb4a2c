"""Benchmark: the executor's cost per control step, by fleet size and plan horizon.

A square open grid holding robots at a quarter of its cells; every step each robot gets a new
random collision-free plan of `horizon` steps from where it stands (random moves into cells
that are free and claimed by one robot only, so no vertex conflict and no swap), as a rolling
controller would send them; a fraction of robots is held by a motion delay and one in a
hundred is disconnected (keeps the rest of its last plan, gets nothing new). Timed per step:
`submit` (plans to graph, cycle check), `moves` (release and the lock-step moves), `observe`,
in both modes. Printed per size and horizon: CPU microseconds per robot per step (median over
the steps) for each part and in all, the CPU seconds of the executor's calls and of the whole
run (plan generation included), the moves per step and the share of plans refused.

    python tools/bench_execute.py [--sizes 1008,10080] [--horizons 5,10] [--steps 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from whsumo.execute import LOCKSTEP, STRICT, Executor

DENSITY = 0.25
DELAY_RATE = 0.05
LOSS_RATE = 0.01


def random_plans(
    pos: np.ndarray, side: int, horizon: int, rng: np.random.Generator, closed: np.ndarray
) -> np.ndarray:
    """(robots, horizon + 1) cells: each step every robot tries a random move (or stays) and
    moves only into a cell that is empty, not `closed` and wanted by no other robot."""
    plan = np.empty((pos.size, horizon + 1), dtype=np.int64)
    plan[:, 0] = here = pos.copy()
    step = np.array([1, -1, side, -side, 0])
    for t in range(1, horizon + 1):
        pick = step[rng.integers(0, 5, pos.size)]
        x = here % side
        target = here + pick
        inside = (target >= 0) & (target < side * side)
        inside &= ~((pick == 1) & (x == side - 1)) & ~((pick == -1) & (x == 0))
        target = np.where(inside, target, here)
        occupied = closed.copy()
        occupied[here] = True
        wanted = np.bincount(target, minlength=side * side)
        ok = (target == here) | (~occupied[target] & (wanted[target] == 1))
        here = np.where(ok, target, here)
        plan[:, t] = here
    return plan


def measure(robots: int, horizon: int, steps: int, mode: str, seed: int = 1) -> dict:
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(robots / DENSITY)))
    start = rng.choice(side * side, size=robots, replace=False)
    executor = Executor(start, mode=mode, max_authority=3)
    connected = np.ones(robots, dtype=bool)
    parts = {"submit": [], "moves": [], "observe": []}
    refused = moved = submitted = 0
    cpu = time.process_time()
    for step in range(steps):
        connected = np.where(connected, rng.random(robots) >= LOSS_RATE, rng.random(robots) < 0.3)
        executor.set_links(connected)
        # the planner keeps clear of what disconnected robots may still drive (their plans)
        closed = np.zeros(side * side, dtype=bool)
        for robot in np.nonzero(~connected)[0].tolist():
            closed[executor.remaining(robot)] = True
        plan = random_plans(executor.cells, side, horizon, rng, closed)
        rows = plan.tolist()
        plans = {r: rows[r] for r in np.nonzero(connected)[0].tolist()}
        held = rng.random(robots) < DELAY_RATE
        t0 = time.process_time()
        report = executor.submit(step, plans)
        t1 = time.process_time()
        target = executor.moves(held)
        t2 = time.process_time()
        after = np.where(target >= 0, target, executor.cells)
        executor.observe(after)
        t3 = time.process_time()
        if len(np.unique(after)) != robots:
            raise SystemExit(f"{robots} robots, step {step}: two robots in one cell")
        refused += len(report.refused)
        submitted += len(plans)
        moved += int((target >= 0).sum())
        for name, seconds in zip(parts, (t1 - t0, t2 - t1, t3 - t2), strict=True):
            parts[name].append(seconds)
    cpu = time.process_time() - cpu
    per_robot = {k: 1e6 * float(np.median(v)) / robots for k, v in parts.items()}
    return {
        "robots": robots,
        "horizon": horizon,
        "mode": mode,
        "us_per_robot": per_robot,
        "total_us_per_robot": sum(per_robot.values()),
        "cpu_s": cpu,
        "executor_cpu_s": float(sum(sum(v) for v in parts.values())),
        "moves_per_step": moved / steps,
        "refused_share": refused / max(submitted, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1008,10080")
    parser.add_argument("--horizons", default="5,10")
    parser.add_argument("--steps", type=int, default=40)
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    horizons = [int(h) for h in args.horizons.split(",")]
    print(
        f"{'robots':>7} {'H':>3} {'mode':>8} | CPU us/robot/step: {'submit':>7} {'moves':>6} "
        f"{'observe':>7} {'total':>6} | CPU s: {'executor':>8} {'run':>5} | "
        f"{'moved/step':>10} {'refused':>8}"
    )
    for robots in sizes:
        for horizon in horizons:
            for mode in (LOCKSTEP, STRICT):
                r = measure(robots, horizon, args.steps, mode)
                u = r["us_per_robot"]
                print(
                    f"{robots:>7} {horizon:>3} {mode:>8} | {'':>18} {u['submit']:>7.2f} "
                    f"{u['moves']:>6.2f} {u['observe']:>7.2f} {r['total_us_per_robot']:>6.2f} | "
                    f"{'':>6} {r['executor_cpu_s']:>8.2f} {r['cpu_s']:>5.1f} | "
                    f"{r['moves_per_step']:>10.0f} {100 * r['refused_share']:>7.2f}%"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
