"""Running a scenario end to end: build the floor, drive an engine, collect the results.

`run(scenario, engine=..., ...)` is the API behind `whsumo run`; it returns a `RunResult` whose
`summary`, `tasks` and `steps` are exactly what the run folder's summary.json, tasks.csv and
steps.csv hold. A run stops when every task is finished, on a deadlock, or at max_steps.
"""

from __future__ import annotations

import platform
import tempfile
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from whsumo.config import Scenario, to_dict
from whsumo.engine.discrete import DiscreteEngine, run_options
from whsumo.errors import InputError
from whsumo.layout import build_layout, validate_layout
from whsumo.metrics.records import StepRecord, summarise, task_rows, write_run


@dataclass
class RunResult:
    summary: dict[str, Any]
    tasks: list[dict[str, Any]]
    steps: list[StepRecord]


ENGINES = ("sumo", "discrete")
CONTROLLERS = ("whsumo", "sumo")
SUMO_DIR = "sumo"  # the run folder's SUMO files (the export, and SUMO's own outputs)


@dataclass(frozen=True)
class SumoOptions:
    """How the SUMO engine runs: SUMO's step, watching in sumo-gui, keeping SUMO's outputs,
    and which controller is in command ("whsumo", or "sumo": SUMO routes on its own)."""

    step_length_s: float | None = None
    gui: bool = False
    sumo_output: bool = False
    controller: str = "whsumo"


def run(scenario: Scenario, engine: str = "sumo",
        progress: Callable[[int, dict[str, Any]], None] | None = None,
        out_dir: str | Path | None = None, sumo: SumoOptions = SumoOptions()) -> RunResult:
    """Run `scenario` on `engine` ("sumo" or "discrete"); write the run folder if `out_dir`."""
    if engine not in ENGINES:
        raise InputError("--engine", "engine", f"unknown engine {engine!r} "
                         f"(available: {', '.join(ENGINES)})")
    if sumo.controller not in CONTROLLERS:
        raise InputError("--controller", "controller", f"unknown controller "
                         f"{sumo.controller!r} (available: {', '.join(CONTROLLERS)})")
    if engine == "discrete" and sumo.controller != "whsumo":
        raise InputError("--controller", "controller", "the discrete engine has only whsumo's "
                         "controller; --controller sumo needs --engine sumo")
    if sumo.step_length_s is not None:
        scenario = scenario.with_overrides(sim={"step_length_s": sumo.step_length_s})
    layout = build_layout(scenario)
    validate_layout(layout, scenario)
    options = run_options(scenario)
    if out_dir is not None:
        # a rerun that fails must not leave the last run's results beside its new SUMO files
        (Path(out_dir) / "summary.json").unlink(missing_ok=True)
    with ExitStack() as stack:
        if engine == "discrete":
            sim = DiscreteEngine(scenario, layout, options)
        else:
            sim = _sumo_engine(scenario, layout, options, sumo, out_dir, stack)
        steps, outcome, wall = _loop(sim, options, progress)
    safety = sim.safety() if engine == "sumo" else {}  # after SUMO has closed: final counts
    extra = {
        "engine": engine,
        "controller": sumo.controller,
        "outcome": outcome,
        "conflicts": sim.conflicts,
        **safety,
        "deadlocks": len(sim.deadlocked),
        "deadlocked_robots": sim.deadlocked[:50],
        "deadlock_detail": [sim.describe(r) for r in sim.deadlocked[:10]],
        "seed": scenario.seed,
        "robots": options.robots,
        "frequency": options.frequency,
        "fm": options.fm,
        "fc": options.fc,
        "wall_time_s": wall,
        **({"sumo": sim.diagnostics()} if engine == "sumo" else {}),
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


def _sumo_engine(scenario: Scenario, layout, options, sumo: SumoOptions,
                 out_dir: str | Path | None, stack: ExitStack):
    """Export the scenario (into the run folder, or a temporary one), open SUMO on it and
    build the engine; `stack` closes SUMO and removes temporary files on every exit path."""
    from whsumo.engine.cosim import SumoEngine
    from whsumo.engine.sumo_baseline import SumoBaselineEngine
    from whsumo.net import export_scenario
    from whsumo.sim import SumoSim

    if out_dir is None:
        export_dir = Path(stack.enter_context(tempfile.TemporaryDirectory())) / SUMO_DIR
    else:
        export_dir = Path(out_dir) / SUMO_DIR
    export_scenario(scenario, export_dir, layout=layout)
    extra_args = []
    if sumo.sumo_output:
        extra_args += ["--statistic-output", str(export_dir / "statistics.xml"),
                       "--summary-output", str(export_dir / "summary.xml"),
                       "--tripinfo-output", str(export_dir / "tripinfo.xml"),
                       "--tripinfo-output.write-unfinished", "true"]
    sim = stack.enter_context(SumoSim(export_dir, extra_args=extra_args, gui=sumo.gui))
    if sumo.controller == "sumo":
        return SumoBaselineEngine(scenario, layout, options, sim)
    return SumoEngine(scenario, layout, options, sim)


def _loop(sim, options, progress) -> tuple[list[StepRecord], str, float]:
    """Step `sim` until every task is finished, a deadlock, or max_steps."""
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
            live = {"finished": record.tasks_finished, "total": options.tasks,
                    "waiting": record.tasks_waiting, "lost": record.lost}
            if hasattr(sim, "safety"):
                live.update(sim.safety())
            progress(record.step, live)
        if sim.deadlocked:
            outcome = "deadlock"
            break
    return steps, outcome, time.perf_counter() - started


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
