"""Benchmark: where a joint planner's goals per step go on a map with RHCR's kiva model.

Runs whsumo (lock-step world, no faults unless `--level`, as `tools/bench_field.py`) with each
`--planners` joint planner wrapped in a recorder, and reads from what the planner saw every
step (each robot's cell and goal) where the steps of a trip go. Printed per planner and fleet
size: goals per step; trips (a goal from the first step a robot has it until it stands on
it); the mean steps per trip against the mean shortest distance from where the trip began
(their ratio is the stretch); the share of robot-steps a robot stood still away from its goal
(waiting) and the share of its moves that did not bring it nearer its goal by the floor's
distance (detours: pushed aside, or steered round); the steps between reaching a goal and
having the next (0: at once, as RHCR); and the planner's own CPU ms per step (the task level
and the world apart).

`--pibt free_first=1,against=5,patience=30` (repeatable) adds a `PibtJointPlanner` of those
settings (`swap`, `free_first`, `against`, `patience`, `window`) to the planners compared.
With `--alone` the same planner also runs without whsumo's task level and world: positions
follow its answer, a reached goal is replaced at once by a uniform endpoint cell other than
the last (RHCR's model, with its own seeded stream). Equal figures mean the gap to RHCR's
is the planner's, not the task level's.

    python tools/bench_trips.py kiva.map [--robots 100,200] [--planners pibt,pibt-guided]
                                [--pibt KEY=VALUE,...] [--steps 1000] [--seed 1] [--level L]
                                [--alone | --only-alone]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_field import scenario_of  # noqa: E402

from whsumo.api import simulation  # noqa: E402
from whsumo.layout import build_layout  # noqa: E402
from whsumo.layout.endpoints import goal_cells, start_cells  # noqa: E402
from whsumo.plan.floor_index import FloorIndex  # noqa: E402
from whsumo.plan.joint import (  # noqa: E402
    JOINT_PLANNERS,
    JointFloor,
    PibtJointPlanner,
    tie_stream,
)
from whsumo.plan.pibt import DistanceTables, csr_from_successors  # noqa: E402

SETTINGS = {"swap": bool, "free_first": bool, "against": float, "patience": int, "window": int}


def pibt_of(text: str):
    """A maker (scenario, rng) -> PibtJointPlanner of the settings `text` (KEY=VALUE,...)."""
    settings = {}
    for pair in filter(None, text.split(",")):
        key, _, value = pair.partition("=")
        if key not in SETTINGS:
            raise SystemExit(f"--pibt: unknown setting {key!r} (known: {', '.join(SETTINGS)})")
        kind = SETTINGS[key]
        settings[key] = bool(int(value)) if kind is bool else kind(value)
    return lambda scenario, rng: PibtJointPlanner(rng, **settings)


class Recorder:
    """A joint planner that hands every call to `inner` and keeps what it was shown."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.positions: list[np.ndarray] = []
        self.goals: list[np.ndarray] = []
        self.cpu = 0.0

    def attach(self, floor: JointFloor) -> None:
        self.floor = floor
        self.inner.attach(floor)

    def plan(self, step, positions, goals, frozen, closed):
        started = time.process_time()
        answer = self.inner.plan(step, positions, goals, frozen, closed)
        self.cpu += time.process_time() - started
        self.positions.append(positions.copy())
        self.goals.append(goals.copy())
        return answer


def trip_figures(floor: JointFloor, positions: np.ndarray, goals: np.ndarray) -> dict:
    """The trip figures of the module doc from (steps, robots) arrays of cells and goals."""
    tables = DistanceTables(floor.indptr, floor.indices, max_tables=floor.n_cells)
    steps, robots = positions.shape
    rows = tables.rows(goals.ravel()).reshape(steps, robots)
    pool = tables.pool
    dist = pool[rows, positions]  # each robot's distance to its goal of the step
    moved = positions[1:] != positions[:-1]
    same_goal = goals[1:] == goals[:-1]
    nearer = pool[rows[:-1], positions[1:]] < dist[:-1]
    away = positions[:-1] != goals[:-1]
    trips, shortest, gaps = [], [], []
    for robot in range(robots):
        change = np.flatnonzero(goals[1:, robot] != goals[:-1, robot]) + 1
        begins = np.concatenate([[0], change[:-1]])
        for begin, end in zip(begins, change, strict=True):
            trips.append(end - begin)
            shortest.append(dist[begin, robot])
            at = np.flatnonzero(positions[begin:end, robot] == goals[begin, robot])
            gaps.append(end - begin - at[0] if at.size else 0)  # steps it stood on it
    trips_arr, shortest_arr = np.array(trips, dtype=float), np.array(shortest, dtype=float)
    moves = moved & same_goal
    return {
        "trips": len(trips),
        "steps/trip": trips_arr.mean() if trips else float("nan"),
        "shortest": shortest_arr.mean() if trips else float("nan"),
        "stretch": trips_arr.sum() / max(1.0, shortest_arr.sum()),
        "waiting": float((away & ~moved).sum() / away.size),
        "detours": float((moves & ~nearer).sum() / max(1, moves.sum())),
        "next goal after": float(np.mean(gaps)) if gaps else 0.0,
    }


def in_whsumo(path: Path, robots: int, make, steps: int, seed: int, level) -> dict:
    """One lock-step run through whsumo's task level and world, the planner recorded."""
    scenario = scenario_of(path, robots, steps, seed, level=level)
    recorder = Recorder(make(scenario, tie_stream(scenario.seed)))
    with simulation(scenario, "discrete", joint_planner=recorder) as sim:
        while len(recorder.positions) < steps and not sim.controller.done:
            sim.step()
        reached = sim.controller.task_level.goals_reached
    figures = trip_figures(recorder.floor, np.array(recorder.positions), np.array(recorder.goals))
    taken = len(recorder.positions)
    return {"goals/step": reached / taken, **figures, "cpu ms": 1000 * recorder.cpu / taken}


def alone(path: Path, robots: int, make, steps: int, seed: int) -> dict:
    """The planner without whsumo's task level and world, on RHCR's kiva model (module doc)."""
    scenario = scenario_of(path, robots, steps, seed)
    layout = build_layout(scenario)
    indptr, indices = csr_from_successors(FloorIndex(layout).succ)
    x, y = layout.x.astype(np.int64), layout.y.astype(np.int64)
    floor = JointFloor(indptr, indices, y.max() - y, x - x.min())
    inner = make(scenario, tie_stream(scenario.seed))
    recorder = Recorder(inner)
    recorder.attach(floor)
    ends = np.array(goal_cells(layout), dtype=np.int64)
    rng = np.random.default_rng(seed)
    pos = np.array(start_cells(layout, scenario), dtype=np.int64)
    goals = ends[rng.integers(0, ends.size, robots)]
    frozen, closed = np.zeros(robots, dtype=bool), np.zeros(0, dtype=np.int64)
    reached = 0
    for step in range(steps):
        answer = np.asarray(recorder.plan(step, pos, goals, frozen, closed))
        pos = (answer if answer.ndim == 1 else answer[:, 0]).astype(np.int64)
        for robot in np.flatnonzero(pos == goals):
            reached += 1
            last = goals[robot]
            while goals[robot] == last:
                goals[robot] = ends[rng.integers(0, ends.size)]
    figures = trip_figures(floor, np.array(recorder.positions), np.array(recorder.goals))
    return {"goals/step": reached / steps, **figures, "cpu ms": 1000 * recorder.cpu / steps}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("map", type=Path, help="a grid map (RHCR's kiva.map, a MovingAI map)")
    parser.add_argument("--robots", default="100", help="fleet sizes, e.g. 100,200")
    parser.add_argument("--planners", default="pibt", help="joint planners, e.g. pibt,pibt-guided")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--level", type=int, help="uncertainty level (default 0, as RHCR)")
    parser.add_argument(
        "--pibt", action="append", default=[], help="a PibtJointPlanner's settings, KEY=VALUE,..."
    )
    parser.add_argument("--alone", action="store_true", help="also run each planner alone")
    parser.add_argument("--only-alone", action="store_true", help="run each planner alone only")
    args = parser.parse_args()
    makers = {}
    for planner in filter(None, args.planners.split(",")):
        if planner not in JOINT_PLANNERS:
            parser.error(f"unknown joint planner {planner!r} (known: {', '.join(JOINT_PLANNERS)})")
        makers[planner] = JOINT_PLANNERS[planner]
    makers.update({f"pibt({text})": pibt_of(text) for text in args.pibt})
    for robots in map(int, args.robots.split(",")):
        for planner, make in makers.items():
            runs = []
            if not args.only_alone:
                whsumo = in_whsumo(args.map, robots, make, args.steps, args.seed, args.level)
                runs.append(("whsumo", whsumo))
            if args.alone or args.only_alone:
                runs.append(("alone", alone(args.map, robots, make, args.steps, args.seed)))
            for where, figures in runs:
                shown = "  ".join(
                    f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                    for k, v in figures.items()
                )
                print(f"{args.map.name} {robots} {planner} {where}: {shown}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
