"""A sweep's machine-readable results: DIR/results.csv, one row per run, readable by pandas.

A row (`whsumo.metrics.runfiles.ResultRow`, whose fields are the file's columns) holds the
run's coordinates (experiment, variant, frequency, level, trial), its seed and key, every index
of summary.json, the safety counts, the outcome and the error. It is built from the run folder
alone (summary.json, or error.txt for a failed run), so results.csv can always be rebuilt from
DIR/runs/. Timing columns (`TIMING_COLUMNS`) are the only ones that differ between two sweeps
of the same spec.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from whsumo.errors import InputError
from whsumo.metrics.runfiles import (
    INDEX_COLUMNS,
    NOT_COMPLETE,
    RESULT_COLUMNS,
    SAFETY_COLUMNS,
    SUMMARY_FILE,
    TIMING_COLUMNS,
    ResultRow,
    Summary,
    read_results,
    write_results,
)
from whsumo.metrics.runfiles import read_summary as _read_summary
from whsumo.sweep.plan import RunPoint

__all__ = [
    "INDEX_COLUMNS",
    "NOT_COMPLETE",
    "RESULT_COLUMNS",
    "SAFETY_COLUMNS",
    "TIMING_COLUMNS",
    "ResultRow",
    "read_results",
    "read_summary",
    "result_row",
    "write_results",
]


def result_row(point: RunPoint, run_dir: Path, status: str | None = None) -> ResultRow:
    """The row of one run: from its summary.json when complete, else `status` (error,
    interrupted, pending) and the first line of its error.txt."""
    where: dict[str, Any] = {  # ResultRow's coordinate fields (it declares their types)
        "experiment": point.experiment,
        "variant": point.variant,
        "frequency": point.frequency,
        "level": point.level,
        "trial": point.trial,
        "seed": point.seed,
        "key": point.key,
        "label": point.label,
        "engine": point.engine,
        "planner": point.planner,
        "command": point.command,
    }
    summary = read_summary(run_dir)
    if summary is None:
        error = run_dir / "error.txt"
        lines = error.read_text().splitlines() if error.is_file() else []
        return ResultRow(
            **where,
            outcome=status or ("error" if error.is_file() else "pending"),
            error=lines[0] if lines else "",
        )
    s = summary
    return ResultRow(
        **where,
        **{index: getattr(s, index) for index in INDEX_COLUMNS},
        p95_cal_time=s.p95_cal_time,
        warmup_cal_time=s.warmup_cal_time,
        tasks_published=s.tasks_published,
        tasks_finished=s.tasks_finished,
        tasks_total=s.tasks_total,
        collisions=s.collisions,
        # SUMO's own counts: the discrete engine has none (None = n.a.)
        sumo_collisions=s.sumo_collisions,
        teleports=s.teleports,
        emergency_brakes=s.emergency_brakes,
        deadlocks=s.deadlocks,
        conflicts=s.conflicts,
        planner_errors=s.planner_errors,
        safety_stops=s.safety_stops,
        tasks_unfinished=s.tasks_unfinished,
        steps=s.steps,
        outcome=s.outcome,
        wall_time_s=s.wall_time_s,
        task_model=s.task_model or "paper",
        goals=s.goals,
        goals_per_step=s.goals_per_step,
        goals_per_hour=s.goals_per_hour,
    )


def read_summary(run_dir: Path) -> Summary | None:
    """A complete run's summary.json, or None (missing or unreadable: the run is not done)."""
    try:
        return _read_summary(run_dir / SUMMARY_FILE)
    except InputError:
        return None
