"""Per-step and per-task records, the paper's indices, and the run folder's files.

An engine returns one `StepRecord` per control step; `summarise` computes the run's `Summary`
(whsumo.metrics.runfiles) with the indices the paper defines (Makespan, AveCalTime, AveDelay,
AveLost, AveTaskWaitingTime, AveTaskFinishTime, MaxMaxHeatValue, AveMaxHeatValue,
AveAveHeatValue) plus throughput (tasks, and goals, per step) and safety counts.
`write_run` writes summary.json, tasks.csv and steps.csv atomically: each file is written to a
temporary name and renamed, so a half-written file never looks whole.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.atomic import atomic_open
from whsumo.metrics.runfiles import SUMMARY_FILE, WARMUP_STEPS, Summary, summary_json
from whsumo.plan.contract import FaultEvent

TASK_COLUMNS = ("task", "published", "assigned", "picked", "finished", "robot", "pickup", "working")
ERRANDS_COLUMN = "errands"  # tasks.csv's last column in a run of the field's task models
TIMING_COLUMNS = ("cal_time",)
RUN_MARKER = "whsumo-run.json"  # marks a folder as a whsumo run folder
FAULT_COLUMNS = ("step", "robot", "event", "duration")


@dataclass
class StepRecord:
    step: int
    cal_time: float
    delayed: int
    lost: int
    max_heat: float
    mean_heat: float
    tasks_waiting: int
    tasks_in_progress: int
    tasks_finished: int
    moving: int
    safety_stops: int | None  # None: the world does not count them (SUMO)


def summarise(
    steps: list[StepRecord], tasks: list, published: int, total: int, **run: Any
) -> Summary:
    """The run's indices, and `run`'s other fields of `Summary` (engine, outcome, safety
    counts, provenance): summary.json's content.

    An index with nothing to measure is None (null in summary.json, "n/a" on the terminal),
    never 0: the makespan of a run that did not finish its `total` tasks, the waiting time
    when no task was picked up, the finish time when none was delivered, anything per step
    of a run of no steps. AveCalTime leaves out the first `WARMUP_STEPS` steps (their mean
    is `warmup_cal_time`): their one-off compilation is not the controller's cost per step.
    """
    finished = [t for t in tasks if t.finished is not None]
    picked = [t for t in tasks if t.picked is not None]

    def mean(values: list[float]) -> float | None:
        return float(np.mean(values)) if values else None

    def stat(name: str, how, over: list[StepRecord] = steps) -> float | None:
        return float(how(np.array([getattr(s, name) for s in over]))) if over else None

    warmup, timed = steps[:WARMUP_STEPS], steps[WARMUP_STEPS:]
    complete = len(finished) == total
    # a paper task's goals are its pickup and its delivery; a field task counts its errands
    if run.get("task_model", "paper") == "paper":
        goals = len(picked) + len(finished)
    else:
        goals = sum(t.errands_done for t in tasks)
    step_s = float(run.get("config", {}).get("sim", {}).get("control_step_s", 1.0))
    return Summary(
        makespan=max(t.finished for t in finished) if complete and finished else None,
        steps=len(steps),
        warmup_steps=len(warmup),
        warmup_cal_time=stat("cal_time", np.mean, warmup),
        ave_cal_time=stat("cal_time", np.mean, timed),
        p95_cal_time=stat("cal_time", lambda a: np.percentile(a, 95), timed),
        ave_delay=stat("delayed", np.mean),
        ave_lost=stat("lost", np.mean),
        ave_task_waiting_time=mean([t.picked - t.published for t in picked]),
        ave_task_finish_time=mean([t.finished - t.published for t in finished]),
        max_max_heat=stat("max_heat", np.max),
        ave_max_heat=stat("max_heat", np.mean),
        ave_ave_heat=stat("mean_heat", np.mean),
        tasks_published=int(published),
        tasks_finished=len(finished),
        # tasks delivered per control step of the run (a finished run ends with its last task)
        throughput=len(finished) / len(steps) if steps else None,
        goals=goals,
        goals_per_step=goals / len(steps) if steps else None,
        goals_per_hour=goals / (len(steps) * step_s) * 3600.0 if steps else None,
        safety_stops=None
        if any(s.safety_stops is None for s in steps)
        else int(sum(s.safety_stops or 0 for s in steps)),  # none is None here
        **run,
    )


def task_rows(
    tasks: list, station_names: list[str], cell_names: Callable[[int], str] | None = None
) -> list[dict[str, Any]]:
    """One row per task, columns TASK_COLUMNS (empty where an instant has not happened). A
    task of the field's models (errands, kiva) names cells, not stations: its pickup and
    working are empty and ERRANDS_COLUMN lists its goal cells by `cell_names`, in order
    ("picked" is then its first errand's step)."""
    rows = []
    for t in sorted(tasks, key=lambda t: t.id):
        row = {
            "task": t.id,
            "published": t.published,
            "assigned": "" if t.assigned is None else t.assigned,
            "picked": "" if t.picked is None else t.picked,
            "finished": "" if t.finished is None else t.finished,
            "robot": "" if t.robot is None else t.robot,
        }
        if t.goals:
            name = cell_names or str
            row.update(pickup="", working="")
            row[ERRANDS_COLUMN] = " ".join(name(c) for c in t.goals)
        else:
            row["pickup"] = station_names[t.pickup]
            row["working"] = "" if t.working is None else station_names[t.working]
        rows.append(row)
    return rows


def _atomic_write(path: Path, write) -> None:
    with atomic_open(path, "w") as handle:
        write(handle)


def write_run(
    out_dir: Path,
    summary: Summary,
    tasks: list[dict[str, Any]],
    steps: list[StepRecord],
    sector_heat: tuple[np.ndarray, np.ndarray] | None = None,
    faults: list[FaultEvent] | None = None,
) -> None:
    """Write summary.json, tasks.csv, steps.csv (and sector_heat.csv: per-sector mean and peak
    heat over the run; faults.csv: step, robot, event, duration of every fault) into
    `out_dir`, and the marker that makes it a run folder; summary.json goes last, so a folder
    with a summary.json holds a complete run."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / SUMMARY_FILE).unlink(missing_ok=True)
    marker = {
        "whsumo_run": 1,
        "whsumo": summary.versions.get("whsumo"),
        "engine": summary.engine,
        "controller": summary.controller,
    }
    _atomic_write(out_dir / RUN_MARKER, lambda h: h.write(json.dumps(marker) + "\n"))

    def write_tasks(handle) -> None:
        errands = any(ERRANDS_COLUMN in row for row in tasks)
        columns = (*TASK_COLUMNS, ERRANDS_COLUMN) if errands else TASK_COLUMNS
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(tasks)

    def write_steps(handle) -> None:
        names = [f.name for f in fields(StepRecord)]
        writer = csv.DictWriter(handle, fieldnames=names)
        writer.writeheader()
        for record in steps:
            row = asdict(record)
            row["cal_time"] = f"{record.cal_time:.6f}"
            row["max_heat"] = f"{record.max_heat:.6f}"
            row["mean_heat"] = f"{record.mean_heat:.6f}"
            writer.writerow(row)

    def write_heat(handle) -> None:
        writer = csv.writer(handle)
        writer.writerow(["sector", "mean_heat", "peak_heat"])
        if sector_heat is None:  # written only when given
            raise ValueError("no sector heat to write")
        mean, peak = sector_heat
        for sector, (m, p) in enumerate(zip(mean, peak, strict=True)):
            writer.writerow([sector, f"{m:.6f}", f"{p:.6f}"])

    def write_faults(handle) -> None:
        writer = csv.writer(handle)
        if faults is None:  # written only when given
            raise ValueError("no faults to write")
        writer.writerow(FAULT_COLUMNS)
        writer.writerows((e.step, e.robot, e.kind, e.duration) for e in faults)

    _atomic_write(out_dir / "tasks.csv", write_tasks)
    _atomic_write(out_dir / "steps.csv", write_steps)
    if sector_heat is not None:
        _atomic_write(out_dir / "sector_heat.csv", write_heat)
    if faults is not None:
        _atomic_write(out_dir / "faults.csv", write_faults)
    _atomic_write(out_dir / SUMMARY_FILE, lambda h: h.write(summary_json(summary)))


def is_run_dir(path: Path) -> bool:
    """Whether `path` holds a whsumo run (ours to replace): our marker, or the summary.json an
    earlier whsumo version wrote (one with its engine and full configuration)."""
    if (path / RUN_MARKER).is_file():
        return True
    try:
        summary = json.loads((path / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and {"engine", "config", "versions"} <= set(summary)
