"""Benchmark: the field's own benchmark files, run as published in both worlds.

Each argument is a grid map (RHCR's `kiva.map`, any MovingAI map: imported as a two-way floor
with RHCR's kiva task model, every robot always has a next goal drawn from the endpoint cells)
or a League of Robot Runners problem file (`.json`: its map, starts, tasks, reveal and delays).
For every file, fleet size (`--robots`, maps only: a problem file has its own team), world
(`--engines`) and planner (`--planners`: the paper's, or the field's PIBT under the same task
level), one run of `--steps` control steps (a problem file also ends when its tasks are done),
each in a fresh process, prints one row:
A map runs without faults unless `--level` says otherwise, as RHCR measures it (an imported
map's scenario has the paper's level 1); a problem file with its own delays.

    file, world, planner, uncertainty level, floor cells, robots, steps, goals (errands
    reached), goals per step, tasks finished, the safety counts (collisions by the
    independent monitor, SUMO's own collisions, planner errors, safety stops, deadlocked
    robots), the outcome, the controller's ms per step (mean) and the run's wall and CPU
    seconds.

The files are the caller's: whsumo ships none of the field's benchmark files.

    python tools/bench_field.py kiva.map warehouse_small_200.json --robots 100,150,200
                                [--engines discrete,sumo] [--planners paper,pibt]
                                [--task-model kiva|errands] [--level L] [--steps 1000]
                                [--seed 1] [--json]

`--task-model errands` gives a map random errands (`whsumo import MAP --task-model errands`)
instead of RHCR's kiva goals.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COLUMNS = (
    ("file", "{:<26}"),
    ("world", "{:<8}"),
    ("planner", "{:<11}"),
    ("level", "{:>5}"),
    ("cells", "{:>6}"),
    ("robots", "{:>6}"),
    ("steps", "{:>6}"),
    ("goals", "{:>7}"),
    ("goals/step", "{:>10.2f}"),
    ("tasks", "{:>6}"),
    ("collisions", "{:>10}"),
    ("sumo_coll", "{:>9}"),
    ("planner_err", "{:>11}"),
    ("safety_stops", "{:>12}"),
    ("deadlocked", "{:>10}"),
    ("outcome", "{:<10}"),
    ("ctrl_ms", "{:>8.1f}"),
    ("wall_s", "{:>7.1f}"),
    ("cpu_s", "{:>7.1f}"),
)


def scenario_of(
    path: Path,
    robots: int | None,
    steps: int,
    seed: int,
    task_model: str = "kiva",
    level: int | None = None,
):
    """The scenario of one benchmark file: a problem file as published (its own delays), a map
    with RHCR's kiva task model (or random errands) on a two-way floor and no faults (as RHCR
    runs it); `level` replaces its uncertainty level (None: as just said)."""
    from whsumo.layout.mapimport import import_map, load_problem

    if path.suffix.lower() == ".json":
        scenario = load_problem(path)
        if robots is not None and robots != scenario.fleet.robots:
            raise SystemExit(f"{path.name}: a problem file has its own team; drop --robots")
    else:
        with tempfile.TemporaryDirectory() as tmp:
            report = import_map(
                path,
                robots=robots,
                scenario_path=Path(tmp) / f"{path.stem}.toml",
                floor="two-way",
                task_model=task_model,
            )
        scenario = report.scenario.with_overrides(uncertainty={"level": 0})
    scenario = scenario.with_overrides(seed=seed, sim={"max_steps": steps})
    if level is not None:
        scenario = scenario.with_overrides(uncertainty={"level": level})
    return scenario


def measure(
    path: Path,
    robots: int | None,
    engine: str,
    steps: int,
    seed: int,
    planner: str = "paper",
    task_model: str = "kiva",
    level: int | None = None,
) -> dict:
    """One run in this process: the row of the table."""
    from whsumo.api import run
    from whsumo.layout import build_layout

    scenario = scenario_of(path, robots, steps, seed, task_model, level)
    cells = build_layout(scenario).n_cells
    started, cpu = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        result = run(scenario, engine, planner=planner, out_dir=Path(tmp) / "run", trajectory=False)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    s = result.summary
    done = max(1, s.steps)
    return {
        "file": path.name,
        "world": engine,
        "planner": planner,
        "level": scenario.uncertainty.level,
        "cells": cells,
        "robots": scenario.fleet.robots,
        "steps": s.steps,
        "goals": s.goals,
        "goals/step": s.goals / done,
        "tasks": s.tasks_finished,
        "collisions": getattr(s, "collisions", 0),
        "sumo_coll": getattr(s, "sumo_collisions", None),
        "planner_err": s.planner_errors,
        "safety_stops": s.safety_stops,
        "deadlocked": len(s.deadlocked_robots or []),
        "outcome": s.outcome,
        "ctrl_ms": 1000 * (s.ave_cal_time or 0.0),
        "wall_s": wall,
        "cpu_s": cpu,
    }


def row(values: dict) -> str:
    cells = []
    for name, fmt in COLUMNS:
        value = values.get(name)
        cells.append(
            fmt.replace(".1f", "").replace(".2f", "").format("n/a")
            if value is None
            else fmt.format(value)
        )
    return " ".join(cells)


def one(args: argparse.Namespace, path: Path, size: str, engine: str, planner: str) -> None:
    """One run in a fresh process: its row (and JSON), or what went wrong."""
    done = subprocess.run(
        [
            sys.executable,
            __file__,
            "--one",
            f"{path},{size},{engine},{planner}",
            "--steps",
            str(args.steps),
            "--seed",
            str(args.seed),
            "--task-model",
            args.task_model,
            *([] if args.level is None else ["--level", str(args.level)]),
        ],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        print(f"{path.name} {size} {engine} {planner}: failed\n{done.stderr[-2000:]}")
        return
    values = json.loads(done.stdout.strip().splitlines()[-1])
    print(row(values), flush=True)
    if args.json:
        print(json.dumps(values), flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "files", nargs="*", type=Path, help="maps (.map, .grid) or problems (.json)"
    )
    parser.add_argument("--robots", default="100", help="fleet sizes for maps, e.g. 100,150,200")
    parser.add_argument("--engines", default="discrete,sumo", help="discrete, sumo or both")
    parser.add_argument("--planners", default="paper", help="paper, pibt or both")
    parser.add_argument(
        "--task-model", default="kiva", choices=("kiva", "errands"), help="tasks of a map"
    )
    parser.add_argument(
        "--level",
        type=int,
        help="uncertainty level of every run (default: 0 for a map, a problem file's own)",
    )
    parser.add_argument("--steps", type=int, default=1000, help="control steps per run")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true", help="also print each row as JSON")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # FILE,ROBOTS,ENGINE,PLANNER here
    args = parser.parse_args()
    if args.one:
        file, robots, engine, planner = args.one.rsplit(",", 3)
        size = None if robots == "-" else int(robots)
        row_values = measure(
            Path(file), size, engine, args.steps, args.seed, planner, args.task_model, args.level
        )
        print(json.dumps(row_values))
        return 0
    if not args.files:
        parser.error("give at least one map or problem file")
    print(" ".join(fmt.replace(".1f", "").replace(".2f", "").format(name) for name, fmt in COLUMNS))
    for path in args.files:
        sizes = ["-"] if path.suffix.lower() == ".json" else args.robots.split(",")
        for size in sizes:
            for engine in args.engines.split(","):
                for planner in args.planners.split(","):
                    one(args, path, size, engine, planner)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
