"""Benchmark: what SUMO's kinematics let a robot of a two-way floor do per control step.

Three measurements, each on a floor made for it, with the scenario's robot (its maxSpeed,
accel, decel) and timing (control step, SUMO step length), one robot driven by hand through
the two-way SUMO world (`whsumo.engine.sumo_twoway`):

- straight: a robot told its next `--cells` cells of a straight corridor every step: the cells
  it covers per step once at speed, and the steps it takes for the whole corridor;
- turn: the same with one turn on the spot half way: the steps the turn costs beyond the moves;
- stop: the steps a stop costs (braking into a cell's centre and starting again).

With `--map`, the lock-step world's run of a planner on that map (RHCR's kiva model, no faults)
adds how many turns and moves a goal takes there and how many of the moves follow a robot out
of its cell in the same step, and the ceiling they give SUMO: the lock-step robot-steps per
goal plus the turns' cost, as goals per step.

    python tools/bench_kinematics.py [--cells 3] [--map kiva.map --robots 100 --steps 1000]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

CORRIDOR = 20  # cells of the straight corridor


def _world(rows: list[str], tmp: Path):
    """A one-robot two-way SUMO world on the map `rows` (the robot's home is `r`), open."""
    from whsumo.api import simulation
    from whsumo.layout.mapimport import import_map

    map_path = tmp / "floor.map"
    map_path.write_text(
        f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows) + "\n"
    )
    report = import_map(
        map_path, robots=1, scenario_path=tmp / "floor.toml", floor="two-way", task_model="kiva"
    )
    scenario = report.scenario.with_overrides(uncertainty={"level": 0})
    return simulation(scenario, "sumo", planner="pibt", out_dir=tmp / "run")


def drive(rows: list[str], path_rc: list[tuple[int, int]], cells: int, steps: int = 40):
    """Drive the robot along `path_rc` (map row, col), telling it its next `cells` moves every
    step; returns the index along the path it is at after each step, and its speeds."""
    from whsumo.plan.contract import Commands

    with tempfile.TemporaryDirectory() as tmp, _world(rows, Path(tmp)) as run:
        layout, world = run.layout, run.world
        path = [layout.cell_of_location[r * len(rows[0]) + c] for r, c in path_rc]
        reached, speeds = [], []
        for _ in range(steps):
            i = path.index(world.observe().cells[0])
            plan = (path[i:] + [path[-1]] * cells)[: cells + 1]
            outcome = world.apply(Commands(plans={0: plan}))
            reached.append(path.index(outcome.cells[0]))
            speeds.append(float(world.states.speed[0]))
            if reached[-1] == len(path) - 1 and speeds[-1] == 0:
                break
        return reached, speeds


def arrival(reached: list[int], last: int) -> int:
    """The step (1-based) the robot's centre is first in the path's last cell."""
    return next(step for step, i in enumerate(reached, start=1) if i == last)


def kinematics(cells: int) -> dict:
    """The straight, turn and stop measurements (module doc)."""
    straight = ["r" + "." * (CORRIDOR - 3) + "ee"]  # a kiva floor needs two goal cells
    line = [(0, c) for c in range(CORRIDOR)]
    reached, speeds = drive(straight, line, cells)
    end = arrival(reached, CORRIDOR - 1)
    cruise = [b - a for a, b in zip(reached[2:end], reached[3:end], strict=False)]
    half = CORRIDOR // 2
    bent = ["r" + "." * (half - 1)] + ["@" * (half - 1) + "." for _ in range(half - 1)]
    bent.append("@" * (half - 2) + "ee")
    corner = [(0, c) for c in range(half)] + [(r, half - 1) for r in range(1, half + 1)]
    turned = arrival(drive(bent, corner, cells)[0], len(corner) - 1)
    # a stop: the same corridor told to stand one step half way
    stop_reached, _ = _drive_with_stop(straight, line, cells, half)
    stopped = arrival(stop_reached, CORRIDOR - 1)
    return {
        "cells_per_step_at_speed": sum(cruise) / max(1, len(cruise)),
        "max_speed_reached": max(speeds),
        "straight_steps": end,
        "straight_moves": CORRIDOR - 1,
        "turn_cost_steps": turned - (len(corner) - 1) - (end - (CORRIDOR - 1)),
        "stop_cost_steps": stopped - end - 1,
    }


def _drive_with_stop(rows, path_rc, cells, at):
    """As `drive`, the plan waiting one step when the robot is at path index `at`."""
    from whsumo.plan.contract import Commands

    with tempfile.TemporaryDirectory() as tmp, _world(rows, Path(tmp)) as run:
        layout, world = run.layout, run.world
        path = [layout.cell_of_location[r * len(rows[0]) + c] for r, c in path_rc]
        reached, waited = [], False
        for _ in range(60):
            i = path.index(world.observe().cells[0])
            rest = path[i:]
            if i == at and not waited:
                standing = abs(float(world.states.offset[0])) < 0.01 and world.states.speed[0] == 0
                rest = [path[i], *rest]  # wait here once
                waited = standing
            elif i < at:
                rest = path[i : at + 1] + [path[at]] + path[at + 1 :]
            plan = (rest + [path[-1]] * cells)[: cells + 1]
            reached.append(path.index(world.apply(Commands(plans={0: plan})).cells[0]))
            if reached[-1] == len(path) - 1:
                break
        return reached, waited


def lockstep_profile(map_path: Path, robots: int, steps: int, planner: str, seed: int) -> dict:
    """Turns, moves and following per goal of the lock-step world's run (module doc)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_field import scenario_of

    from whsumo.api import simulation

    scenario = scenario_of(map_path, robots, steps, seed)
    with tempfile.TemporaryDirectory() as tmp:
        with simulation(scenario, "discrete", planner=planner, out_dir=Path(tmp) / "run") as run:
            layout, world = run.layout, run.world
            before = list(world.pos)
            heading: list[tuple[int, int] | None] = [None] * len(before)
            turns = moves = follows = 0
            for _ in range(steps):
                run.step()
                after = list(world.pos)
                occupied = set(before)
                for robot, (a, b) in enumerate(zip(before, after, strict=True)):
                    if a == b:
                        continue
                    moves += 1
                    follows += b in occupied
                    way = (int(layout.x[b] - layout.x[a]), int(layout.y[b] - layout.y[a]))
                    turns += heading[robot] is not None and way != heading[robot]
                    heading[robot] = way
                before = after
            goals = run.books.goals_reached
    return {
        "goals_per_step": goals / steps,
        "robot_steps_per_goal": robots * steps / goals,
        "moves_per_goal": moves / goals,
        "turns_per_goal": turns / goals,
        "follow_share": follows / moves,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=3, help="moves told ahead every step")
    parser.add_argument("--map", type=Path, help="a map for the lock-step profile (optional)")
    parser.add_argument("--robots", type=int, default=100)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--planner", default="pibt-guided")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    found = kinematics(args.cells)
    for name, value in found.items():
        print(f"{name:28} {value:g}")
    if args.map:
        profile = lockstep_profile(args.map, args.robots, args.steps, args.planner, args.seed)
        for name, value in profile.items():
            print(f"{name:28} {value:.3f}")
        per_goal = profile["robot_steps_per_goal"] + profile["turns_per_goal"] * max(
            0, found["turn_cost_steps"]
        )
        print(f"{'sumo_ceiling_goals_per_step':28} {args.robots / per_goal:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
