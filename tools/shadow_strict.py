"""Shadow run: a strict-mode executor beside the SUMO world, on the controller's real plans.

The SUMO world turns plans into movement authorities with its own rules (`_want`, `_grant`,
the junction guard). This runs a scenario in SUMO and, every control step, gives the plans of
the connected robots to a fresh `Executor` in strict mode (robots where SUMO's observation put
them, the world's motion delays held) and compares its movement authorities, released once at
the start of the step, with where SUMO took the robots: the moves that end inside the
authority (strict execution at the control step would have allowed them), those that end
outside it (it would have held the robot short of there: lost throughput, unless released
within the step), and the robots given an authority that SUMO did not move. It measures what
wiring the executor into SUMO would cost before doing it.

    python tools/shadow_strict.py [SCENARIO] [--steps 300] [--level 0]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from whsumo.api import simulation
from whsumo.config import load_scenario
from whsumo.execute import LOCKSTEP, STRICT, Executor

ROOT = Path(__file__).resolve().parents[1]


def shadow(scenario, steps: int) -> dict:
    counts = {"moves": 0, "inside": 0, "outside": 0, "idle_authority": 0, "refused": 0}
    counts |= {"plans": 0, "outside_behind_occupant": 0, "steps": 0, "rotations": 0}
    examples: list[str] = []
    cpu = 0.0
    with simulation(scenario, "sumo") as sim:
        for _ in range(steps):
            info = sim.step()
            seen, after = info.observation.sensed, info.outcome.sensed
            before = np.asarray(seen.cells)
            connected = np.asarray(seen.connected, dtype=bool)
            held = np.asarray(after.delayed, dtype=bool)
            started = time.process_time()
            executor = Executor(before, mode=STRICT, max_authority=scenario.planner.k)
            executor.set_links(connected)
            plans = {r: p for r, p in info.commands.plans.items() if connected[r]}
            report = executor.submit(seen.step, plans)
            executor.release(seen.step)
            cpu += time.process_time() - started
            world = np.asarray(after.cells)
            occupied = set(before.tolist())
            for robot in np.nonzero(connected & ~held)[0].tolist():
                authority = executor.authority(robot)
                if world[robot] == before[robot]:
                    counts["idle_authority"] += bool(authority)
                    continue
                counts["moves"] += 1
                if int(world[robot]) in authority:
                    counts["inside"] += 1
                    continue
                counts["outside"] += 1
                plan = list(plans.get(robot, []))
                nxt = next((c for c in plan if c != before[robot]), None)
                counts["outside_behind_occupant"] += nxt in occupied
                if len(examples) < 6:
                    examples.append(
                        f"step {seen.step} robot {robot}: {int(before[robot])} -> "
                        f"{int(world[robot])}, authority {authority}, plan {plan[:4]}"
                    )
            counts["refused"] += len(report.refused)
            if report.refused:
                unit = Executor(before, mode=LOCKSTEP, max_authority=scenario.planner.k)
                unit.set_links(connected)
                lockstep_refused = unit.submit(seen.step, plans).refused
                counts["rotations"] += len(set(report.refused) - set(lockstep_refused))
            counts["plans"] += len(plans)
            counts["steps"] += 1
            if sim.controller.done:
                break
    return {**counts, "examples": examples, "executor_cpu_s": cpu}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "paper.toml"))
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--level", type=int, default=0)
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_overrides(uncertainty={"level": args.level})
    result = shadow(scenario, args.steps)
    print(
        f"{Path(args.scenario).name} level {args.level}, {result['steps']} steps: of SUMO's "
        f"{result['moves']} moves of connected, undelayed robots {result['inside']} end inside "
        f"the strict authority, {result['outside']} outside it "
        f"({result['outside_behind_occupant']} into a cell a robot was in at the step's start); "
        f"{result['idle_authority']} authorities SUMO did not use; {result['refused']} of "
        f"{result['plans']} plans refused ({result['rotations']} of them accepted on the "
        f"lock-step floor: rotations); executor CPU {result['executor_cpu_s']:.2f} s"
    )
    for line in result["examples"]:
        print("  " + line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
