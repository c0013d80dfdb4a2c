"""Shadow run: an executor beside the lock-step world, on the controller's real plans.

The lock-step world carries the plans out through one executor kept over the run
(`whsumo.engine.lockstep`; before 43d1f0f it moved the robots itself, which is what the
measurements in docs/benchmarks.md compared). This runs a scenario there and, every step,
gives the same observation's plans to a fresh `Executor`
(lock-step mode, robots where the world saw them, links as observed) with the world's motion
delays, and compares the executor's moves with the world's, for connected robots: the moves
both make, those only the world makes (what the executor would hold back: lost throughput if
it drove the world), those only the executor makes (the world's own avoidance refused them),
and the plans the executor refuses. A fresh executor per step sees no history, so it checks
each step's plans, not how delays propagate (the tests do that). With `--kept`, one executor
is kept over the run (the floor's exit-ways given, disconnected robots driving on their
authority) and every robot is compared; when the world moves a disconnected robot outside
the executor's authority (today's world drives it on its last plan for K moves), the
executor starts afresh from the world's cells, counted as a restart.

    python tools/shadow_execute.py [SCENARIO] [--steps 300] [--level 0] [--kept]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from whsumo.api import simulation
from whsumo.config import load_scenario
from whsumo.execute import LOCKSTEP, ExecutionError, Executor

ROOT = Path(__file__).resolve().parents[1]


def shadow(scenario, steps: int, kept: bool = False) -> dict:
    counts = {"both": 0, "world_only": 0, "executor_only": 0, "refused": 0, "plans": 0}
    counts |= {"differ_disconnected": 0, "restarts": 0}
    examples: list[str] = []
    cpu = 0.0
    executor = None
    with simulation(scenario, "discrete") as sim:
        exitways = sorted({cell for sector in sim.layout.sectors for cell in sector.exitways})
        for _ in range(steps):
            info = sim.step()
            seen, after = info.observation.sensed, info.outcome.sensed
            before = np.asarray(seen.cells)
            connected = np.asarray(seen.connected, dtype=bool)
            started = time.process_time()
            if executor is None or not kept:
                executor = Executor(
                    before, mode=LOCKSTEP, max_authority=scenario.planner.k, exitways=exitways
                )
            executor.set_links(connected)
            plans = {r: p for r, p in info.commands.plans.items() if connected[r]}
            report = executor.submit(seen.step, plans)
            target = executor.moves(np.asarray(after.delayed, dtype=bool))
            cpu += time.process_time() - started
            world = np.asarray(after.cells)
            moved_world = (world != before) & connected
            moved_exec = (target >= 0) & connected
            counts["both"] += int((moved_world & moved_exec & (target == world)).sum())
            only_world = moved_world & ~(moved_exec & (target == world))
            only_exec = moved_exec & ~moved_world
            counts["world_only"] += int(only_world.sum())
            counts["executor_only"] += int(only_exec.sum())
            mine = np.where(target >= 0, target, before)
            counts["differ_disconnected"] += int(((mine != world) & ~connected).sum())
            counts["refused"] += len(report.refused)
            counts["plans"] += len(plans)
            for kind, which in (("world only", only_world), ("executor only", only_exec)):
                for robot in np.nonzero(which)[0][: max(0, 6 - len(examples))].tolist():
                    examples.append(
                        f"{kind}: step {seen.step} robot {robot}: {int(before[robot])} -> "
                        f"world {int(world[robot])} / executor {int(target[robot])}, plan "
                        f"{list(info.commands.plans.get(robot, []))[:4]}"
                    )
            if kept:
                try:
                    executor.observe(world)
                except ExecutionError:
                    counts["restarts"] += 1
                    executor = None
            if sim.books.done:
                break
    return {**counts, "examples": examples, "executor_cpu_s": cpu}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "paper.toml"))
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--level", type=int, default=0)
    parser.add_argument("--kept", action="store_true", help="one executor over the run")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_overrides(uncertainty={"level": args.level})
    result = shadow(scenario, args.steps, args.kept)
    moves = result["both"] + result["world_only"]
    print(
        f"{Path(args.scenario).name} level {args.level}, {args.steps} steps: "
        f"{result['both']} of the world's {moves} moves also made by the executor, "
        f"{result['world_only']} only by the world, {result['executor_only']} only by the "
        f"executor (connected robots); {result['differ_disconnected']} cells of disconnected "
        f"robots differ; {result['restarts']} restarts; {result['refused']} of "
        f"{result['plans']} plans refused; executor CPU {result['executor_cpu_s']:.2f} s"
    )
    for line in result["examples"]:
        print("  " + line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
