"""Running a scenario end to end: build the floor, drive an engine, collect the results.

`run(scenario, engine=..., ...)` is the API behind `whsumo run`; it returns a `RunResult` whose
`summary`, `tasks` and `steps` are exactly what the run folder's summary.json, tasks.csv and
steps.csv hold. A run stops when every task is finished, on a deadlock, or at max_steps.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from whsumo.config import Scenario, to_dict
from whsumo.engine.discrete import DiscreteEngine, run_options
from whsumo.layout import build_layout, validate_layout
from whsumo.metrics.records import StepRecord, summarise, task_rows, write_run


@dataclass
class RunResult:
    summary: dict[str, Any]
    tasks: list[dict[str, Any]]
    steps: list[StepRecord]


def run(scenario: Scenario, engine: str = "discrete",
        progress: Callable[[int, dict[str, Any]], None] | None = None,
        out_dir: str | Path | None = None) -> RunResult:
    """Run `scenario` on `engine` ("discrete"); write the run folder if `out_dir` is given."""
    if engine != "discrete":
        from whsumo.errors import InputError

        raise InputError("--engine", "engine", f"unknown engine {engine!r} (available: discrete)")
    layout = build_layout(scenario)
    validate_layout(layout, scenario)
    options = run_options(scenario)
    sim = DiscreteEngine(scenario, layout, options)
    steps: list[StepRecord] = []
    started = time.perf_counter()
    outcome = "finished"
    while not sim.done:
        if sim.step_index >= options.max_steps:
            outcome = "max_steps"
            break
        record = sim.step()
        steps.append(record)
        if progress is not None:
            progress(record.step, {"finished": record.tasks_finished, "total": options.tasks,
                                   "waiting": record.tasks_waiting, "lost": record.lost})
        if sim.deadlocked:
            outcome = "deadlock"
            break
    wall = time.perf_counter() - started
    extra = {
        "engine": engine,
        "outcome": outcome,
        "conflicts": sim.conflicts,
        "deadlocks": len(sim.deadlocked),
        "deadlocked_robots": sim.deadlocked[:50],
        "seed": scenario.seed,
        "robots": options.robots,
        "frequency": options.frequency,
        "fm": options.fm,
        "fc": options.fc,
        "wall_time_s": wall,
        "versions": _versions(),
        "options": asdict(options),
        "config": to_dict(scenario),
    }
    summary = summarise(steps, sim.tasks, sim.stream.published, extra)
    tasks = task_rows(sim.tasks, [s.name for s in layout.stations])
    result = RunResult(summary, tasks, steps)
    if out_dir is not None:
        mean_heat = sim.heat_sum / max(1, len(steps))
        write_run(Path(out_dir), summary, tasks, steps, (mean_heat, sim.heat_peak))
    return result


def _versions() -> dict[str, str]:
    """whsumo, Python and SUMO versions: what a result needs to be reproduced."""
    from importlib import metadata

    from whsumo import __version__

    versions = {"whsumo": __version__, "python": platform.python_version()}
    for package in ("eclipse-sumo", "numpy", "networkx"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return versions
