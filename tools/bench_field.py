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
    robots), the outcome, the controller's ms per step (mean, wall time), the CPU ms per
    step of the loop after its first 5 steps (controller and world: what the controller costs
    on a shared machine, where its wall time includes waiting for a core) and the run's wall
    and CPU seconds.

The files are the caller's: whsumo ships none of the field's benchmark files.

    python tools/bench_field.py kiva.map warehouse_small_200.json --robots 100,150,200
                                [--engines discrete,sumo] [--planners paper,pibt]
                                [--task-model kiva|errands] [--level L] [--steps 1000]
                                [--seed 1] [--json]

`--task-model errands` gives a map random errands (`whsumo import MAP --task-model errands`)
instead of RHCR's kiva goals, without end as the League's (an imported scenario has 3 tasks
per robot: 30,000 tasks of 2 errands cap 10,000 robots at 12 errands per step over 5000 steps).

A scenario (a `.toml` file or a shipped scenario's name, e.g. `paper`) runs as it is, to its
own end, and its row gives the paper's indices too (makespan, mean waiting, mean finish).

`--row NAME` is one of the target rows: its file (the caller's, except `paper`), fleet,
tasks, planners and steps (options given explicitly win over the row's); each run's row is
followed by whether it meets the row's target, and what it misses. Every target asks for 0
collisions, 0 planner errors and 0 deadlocked robots besides what `ROWS` lists:

    kiva-100         kiva.map, 100 robots, RHCR's kiva goals, no faults, 1000 steps, pibt-guided:
                     >= 3.31 goals/step lock-step (RHCR's), >= 0.9 of that in SUMO
    kiva-150         the same at 150 robots: every step run (RHCR stops at step 235)
    kiva-200         the same at 200 robots: every step run (RHCR stops at 190), >= 3.5 goals/step
    warehouse-small  warehouse_small_200.json as published, 5000 steps, paper and pibt-guided:
                     tasks finished side by side
    paper-floor      the paper's floor and tasks (`paper`: 3000 tasks, f = 5, level 1), paper
                     and pibt: makespan, waiting and finish side by side
    lorr-large       warehouse_large.map, 10,000 robots, random errands, 5000 steps, pibt-guided:
                     >= 19.5 errands/step (half the League's 2023 best), controller <= 1 s/step

    python tools/bench_field.py kiva.map --row kiva-100
    python tools/bench_field.py --row paper-floor --engines discrete
    python tools/bench_field.py warehouse_large.map --row lorr-large --engines discrete
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchhelp import SAFETY_COLUMNS, safety_values, table_header, table_row  # noqa: E402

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
    *SAFETY_COLUMNS,
    ("makespan", "{:>8}"),
    ("waiting", "{:>7.1f}"),
    ("finish", "{:>7.1f}"),
    ("ctrl_ms", "{:>8.1f}"),
    ("step_cpu_ms", "{:>11.1f}"),
    ("wall_s", "{:>7.1f}"),
    ("cpu_s", "{:>7.1f}"),
)


DEFAULTS = {"robots": "100", "planners": "paper", "task_model": "kiva", "steps": 1000}
WARMUP_STEPS = 5  # steps left out of the CPU per step (numba compiles in the first ones)
RHCR_KIVA_100 = 3.31  # RHCR's windowed PBS on kiva.map, 100 robots, goals per step
KIVA_ROW = {"task_model": "kiva", "planners": "pibt-guided", "steps": 1000, "every_step": True}
# The target rows `--row` runs: the file (None: the caller's), fleet, task model, planners and
# steps, and the target: goals per step at least (per world), the controller's ms per step at
# most (lock-step world), every step run (a row of a fixed length).
ROWS: dict[str, dict] = {
    "kiva-100": {
        **KIVA_ROW,
        "robots": "100",
        "min_goals_per_step": {"discrete": RHCR_KIVA_100, "sumo": 0.9 * RHCR_KIVA_100},
    },
    "kiva-150": {**KIVA_ROW, "robots": "150"},
    "kiva-200": {**KIVA_ROW, "robots": "200", "min_goals_per_step": {"discrete": 3.5}},
    "warehouse-small": {"planners": "paper,pibt-guided", "steps": 5000},
    "paper-floor": {"file": "paper", "planners": "paper,pibt", "steps": 20000},
    "lorr-large": {
        "robots": "10000",
        "task_model": "errands",
        "planners": "pibt-guided",
        "steps": 5000,
        "min_goals_per_step": {"discrete": 19.5},
        "max_ctrl_ms": 1000.0,
        "every_step": True,
    },
}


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
    from whsumo.config import MAX_TASKS, load_scenario
    from whsumo.layout.mapimport import import_map, load_problem

    if is_scenario(path):
        scenario = load_scenario(str(path) if path.suffix else path.name)
        if robots is not None and robots != scenario.fleet.robots:
            raise SystemExit(f"{path.name}: a scenario has its own fleet; drop --robots")
    elif path.suffix.lower() == ".json":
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
        if task_model == "errands":  # random errands without end, as the League's
            scenario = scenario.with_overrides(tasks={"count": MAX_TASKS})
    scenario = scenario.with_overrides(seed=seed, sim={"max_steps": steps})
    if level is not None:
        scenario = scenario.with_overrides(uncertainty={"level": level})
    return scenario


def is_scenario(path: Path) -> bool:
    """Whether `path` names a scenario (a `.toml` file or a shipped scenario's name)."""
    return path.suffix.lower() == ".toml" or (not path.suffix and not path.exists())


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
    step_cpu: dict[int, float] = {}

    def progress(step: int, counts: dict) -> None:
        step_cpu[step] = time.process_time()

    started, cpu = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        result = run(
            scenario,
            engine,
            planner=planner,
            out_dir=Path(tmp) / "run",
            trajectory=False,
            progress=progress,
        )
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    timed = sorted(step_cpu)[WARMUP_STEPS:]
    step_cpu_ms = (
        1000 * (step_cpu[timed[-1]] - step_cpu[timed[0]]) / (len(timed) - 1)
        if len(timed) > 1
        else None
    )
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
        **safety_values(s),
        "makespan": s.makespan,
        "waiting": s.ave_task_waiting_time,
        "finish": s.ave_task_finish_time,
        "ctrl_ms": 1000 * (s.ave_cal_time or 0.0),
        "step_cpu_ms": step_cpu_ms,
        "wall_s": wall,
        "cpu_s": cpu,
    }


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
    print(table_row(COLUMNS, values), flush=True)
    if args.json:
        print(json.dumps(values), flush=True)
    if args.row:
        print(verdict(values, ROWS[args.row], args.steps), flush=True)


def verdict(values: dict, target: dict, steps: int) -> str:
    """Whether one run meets its row's target, and what it misses."""
    misses = []
    least = target.get("min_goals_per_step", {}).get(values["world"])
    if least is not None and values["goals/step"] < least:
        misses.append(f"{values['goals/step']:.2f} < {least:.2f} goals/step")
    most = target.get("max_ctrl_ms")
    if most is not None and values["world"] == "discrete" and values["ctrl_ms"] > most:
        misses.append(f"controller {values['ctrl_ms']:.0f} > {most:.0f} ms/step")
    for name in ("collisions", "sumo_coll", "planner_err", "deadlocked"):
        if values.get(name):
            misses.append(f"{values[name]} {name}")
    if target.get("every_step") and values["steps"] < steps:
        misses.append(f"stopped at step {values['steps']} ({values['outcome']})")
    return "  target met" if not misses else "  target not met: " + "; ".join(misses)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "files",
        nargs="*",
        type=Path,
        help="maps (.map, .grid), problems (.json) or scenarios (.toml, a shipped name)",
    )
    parser.add_argument("--robots", help="fleet sizes for maps, e.g. 100,150,200 (default 100)")
    parser.add_argument("--engines", default="discrete,sumo", help="discrete, sumo or both")
    parser.add_argument("--planners", help="paper, pibt or both (default paper)")
    parser.add_argument(
        "--task-model", choices=("kiva", "errands"), help="tasks of a map (default kiva)"
    )
    parser.add_argument(
        "--level",
        type=int,
        help="uncertainty level of every run (default: 0 for a map, a problem file's own)",
    )
    parser.add_argument("--steps", type=int, help="control steps per run (default 1000)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true", help="also print each row as JSON")
    parser.add_argument(
        "--row",
        choices=sorted(ROWS),
        help="a target row: its fleet, tasks, planner and steps, and whether a run meets it",
    )
    parser.add_argument("--one", help=argparse.SUPPRESS)  # FILE,ROBOTS,ENGINE,PLANNER here
    args = parser.parse_args()
    # what is not given: the row's (`--row`), else the defaults
    given = ROWS[args.row] if args.row else {}
    for name, default in DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, given.get(name, default))
    if args.one:
        file, robots, engine, planner = args.one.rsplit(",", 3)
        size = None if robots == "-" else int(robots)
        row_values = measure(
            Path(file), size, engine, args.steps, args.seed, planner, args.task_model, args.level
        )
        print(json.dumps(row_values))
        return 0
    if not args.files and given.get("file"):
        args.files = [Path(given["file"])]
    if not args.files:
        parser.error("give at least one map, problem or scenario file")
    print(table_header(COLUMNS))
    for path in args.files:
        fixed_team = path.suffix.lower() == ".json" or is_scenario(path)
        sizes = ["-"] if fixed_team else args.robots.split(",")
        for size in sizes:
            for engine in args.engines.split(","):
                for planner in args.planners.split(","):
                    one(args, path, size, engine, planner)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
