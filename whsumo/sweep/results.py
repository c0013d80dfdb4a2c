"""A sweep's machine-readable results: DIR/results.csv, one row per run, readable by pandas.

A row holds the run's coordinates (experiment, variant, frequency, level, trial), its seed and
key, every index of summary.json, the safety counts, the outcome and the error. It is built from
the run folder alone (summary.json, or error.txt for a failed run), so results.csv can always be
rebuilt from DIR/runs/. Timing columns (`TIMING_COLUMNS`) are the only ones that differ between
two sweeps of the same spec.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from whsumo.atomic import atomic_open
from whsumo.metrics.report import INDEX_COLUMNS, NOT_COMPLETE, read_results_csv
from whsumo.sweep.plan import RunPoint

SAFETY_COLUMNS = (
    "collisions",
    "teleports",
    "emergency_brakes",
    "deadlocks",
    "conflicts",
    "planner_errors",
    "safety_stops",
    "tasks_unfinished",
)
RESULT_COLUMNS = (
    "experiment",
    "variant",
    "frequency",
    "level",
    "trial",
    "seed",
    "key",
    "label",
    *INDEX_COLUMNS,
    "p95_cal_time",
    "tasks_published",
    "tasks_finished",
    "tasks_total",
    *SAFETY_COLUMNS,
    "steps",
    "outcome",
    "error",
    "engine",
    "wall_time_s",
    "command",
)
TIMING_COLUMNS = ("ave_cal_time", "p95_cal_time", "wall_time_s")
__all__ = [
    "INDEX_COLUMNS",
    "NOT_COMPLETE",
    "RESULT_COLUMNS",
    "TIMING_COLUMNS",
    "read_results",
    "read_summary",
    "result_row",
    "write_results",
]


def result_row(point: RunPoint, run_dir: Path, status: str | None = None) -> dict[str, Any]:
    """The row of one run: from its summary.json when complete, else `status` (error,
    interrupted, pending) and the first line of its error.txt."""
    row: dict[str, Any] = {
        "experiment": point.experiment,
        "variant": point.variant,
        "frequency": point.frequency,
        "level": point.level,
        "trial": point.trial,
        "seed": point.seed,
        "key": point.key,
        "label": point.label,
        "engine": point.engine,
        "command": point.command,
    }
    summary = read_summary(run_dir)
    if summary is None:
        error = run_dir / "error.txt"
        row["outcome"] = status or ("error" if error.is_file() else "pending")
        if error.is_file():
            lines = error.read_text().splitlines()
            row["error"] = lines[0] if lines else ""
        return {c: row.get(c, "") for c in RESULT_COLUMNS}
    for column in (
        *INDEX_COLUMNS,
        "p95_cal_time",
        "tasks_published",
        "tasks_finished",
        "conflicts",
        "planner_errors",
        "deadlocks",
        "safety_stops",
        "steps",
        "outcome",
        "wall_time_s",
    ):
        row[column] = summary.get(column, "")
    total = summary.get("tasks_total", summary.get("tasks_published", 0))
    row["tasks_total"] = total
    row["tasks_unfinished"] = total - summary.get("tasks_finished", 0)
    # The discrete engine has neither (its moves are checked cell by cell): empty = n.a.
    row["collisions"] = summary.get("collisions", "")
    row["teleports"] = summary.get("teleports", "")
    row["emergency_brakes"] = summary.get("emergency_brakes", "")
    return {c: row.get(c, "") for c in RESULT_COLUMNS}


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    """A complete run's summary.json, or None (missing or unreadable: the run is not done)."""
    try:
        return json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def write_results(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write results.csv atomically (temporary name, then rename)."""
    with atomic_open(path, "w") as handle:
        writer = csv.DictWriter(handle, fieldnames=RESULT_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def read_results(path: Path) -> list[dict[str, Any]]:
    """results.csv as dicts with numbers parsed (empty cells are None)."""
    return read_results_csv(Path(path))
