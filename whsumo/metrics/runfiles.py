"""The typed files of a run folder and of a sweep: summary.json and results.csv.

`Summary` is summary.json, field by field: the paper's indices, the run's outcome and safety
counts, and what reproduces it (seed, versions, the effective configuration, the `inputs` the
folder keeps a copy of). `ResultRow` is one row of a sweep's results.csv; its fields, in order,
are the file's columns (`RESULT_COLUMNS`), declared here once. Both are plain dataclasses that
pydantic validates when a file is read, as the scenario's are (whsumo.config): one schema
library types what a run reads and what it writes. Building one in a run costs no validation;
reading one checks every field's type, so a damaged file is one `InputError` naming the file,
the field (or line) and the reason, never a `KeyError` later on. Fields with a default are
left out of summary.json while they hold it (a discrete run has no SUMO collision counts), so
the file keeps the keys it always had. A summary of an earlier whsumo has no `sumo_collisions`
(its SUMO run's `collisions` were SUMO's own) and still reads.

Goals and tasks are counted apart (`goals`, `tasks_finished`): a task of the field's errand
model is several goals, a kiva goal is a task of one, and a paper task is two goals (its pickup
and its delivery). `throughput` stays tasks per step; `goals_per_step` and `goals_per_hour`
(of simulated time) are what the field's benchmarks report.

AveCalTime (`ave_cal_time`) and `p95_cal_time` are taken over the steps after the first
`warmup_steps` (`WARMUP_STEPS`, steps 1 to 5): numba compiles the sector search when the
first task is planned and SUMO inserts the fleet, which takes seconds once, not per step. The
mean of those steps is `warmup_cal_time`. A summary without `warmup_steps` (an earlier whsumo)
set no step apart: its `ave_cal_time` is over every step.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import json
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from whsumo.atomic import atomic_open
from whsumo.errors import InputError

WARMUP_STEPS = 5  # control steps 1-5: set apart from AveCalTime (see module doc)
SUMMARY_FILE = "summary.json"
RESULTS_FILE = "results.csv"
# The paper's indices plus throughput, in the order reports show them.
INDEX_COLUMNS = (
    "makespan",
    "ave_cal_time",
    "ave_delay",
    "ave_lost",
    "ave_task_waiting_time",
    "ave_task_finish_time",
    "max_max_heat",
    "ave_max_heat",
    "ave_ave_heat",
    "throughput",
)
NOT_COMPLETE = ("error", "interrupted", "pending")  # outcomes of a run with no summary.json


@dataclass(frozen=True, kw_only=True)
class InputFile:
    """A file a run read (its map, its task file): where it was, its SHA-256, and the name of
    the copy the run folder keeps; `count` is the task file's number of tasks."""

    path: str
    sha256: str
    copy: str
    count: int | None = None


@dataclass(frozen=True, kw_only=True)
class Summary:
    """summary.json: one run's indices, outcome, safety counts and provenance."""

    # The paper's indices (None: nothing to measure, e.g. the makespan of an unfinished run).
    makespan: int | None
    steps: int
    warmup_steps: int = 0
    warmup_cal_time: float | None = None  # seconds per step, mean of the warm-up steps
    ave_cal_time: float | None  # seconds per step, after the warm-up steps
    p95_cal_time: float | None
    ave_delay: float | None
    ave_lost: float | None
    ave_task_waiting_time: float | None
    ave_task_finish_time: float | None
    max_max_heat: float | None
    ave_max_heat: float | None
    ave_ave_heat: float | None
    tasks_published: int
    tasks_finished: int
    throughput: float | None  # tasks delivered per control step of the run
    # The task model that ran ("" in a summary of an earlier whsumo: the paper's) and the goals
    # its robots reached: errands (kiva goals), or the paper's pickups and deliveries.
    task_model: str = ""
    goals: int | None = None
    goals_per_step: float | None = None
    goals_per_hour: float | None = None  # per hour of simulated time (sim.control_step_s)
    safety_stops: int | None  # None: the world does not count them (SUMO)
    # How the run ended.
    engine: str
    controller: str
    # The motion level of whsumo's controller: "paper" or a joint planner ("pibt"); "" in a
    # summary of an earlier whsumo (the paper's) or of the SUMO-routing baseline.
    planner: str = ""
    outcome: str
    safe: bool
    ok: bool
    stall_reason: str | None = None
    conflicts: int
    planner_errors: int  # commands the world refused as illegal on the floor
    planner_error_detail: list[dict[str, Any]] = field(default_factory=list)  # first 10
    # The independent monitor's collisions (both worlds: robots closer than their length in
    # SUMO, vertex and swap conflicts of the executed moves on the lock-step floor); None in
    # an earlier whsumo's discrete run, SUMO's own count in an earlier whsumo's SUMO run.
    collisions: int | None = None
    sumo_collisions: int | None = None  # SUMO's own counts; a discrete run has none
    teleports: int | None = None
    emergency_brakes: int | None = None
    emergency_stops: int | None = None
    deadlocks: int
    deadlocked_robots: list[int]
    deadlock_detail: list[dict[str, Any]]
    # What was run, and what reproduces it.
    seed: int
    robots: int
    frequency: float
    faults: str
    fm: float
    fc: float
    tasks_total: int
    wall_time_s: float
    sumo: dict[str, Any] | None = None  # SUMO's diagnostics (SUMO engine only)
    versions: dict[str, str]
    config: dict[str, Any]  # the effective scenario (a task file by path, digest and count)
    inputs: dict[str, InputFile] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.config.get("name", ""))

    @property
    def tasks_unfinished(self) -> int:
        return self.tasks_total - self.tasks_finished


@dataclass(kw_only=True)
class ResultRow:
    """One run of a sweep: its coordinates, seed and key, its indices and safety counts, its
    outcome and error. An index is None (an empty cell) when the run has none."""

    experiment: str
    variant: str
    frequency: float
    level: int
    trial: int
    seed: int
    key: str
    label: str
    makespan: int | None = None
    ave_cal_time: float | None = None
    ave_delay: float | None = None
    ave_lost: float | None = None
    ave_task_waiting_time: float | None = None
    ave_task_finish_time: float | None = None
    max_max_heat: float | None = None
    ave_max_heat: float | None = None
    ave_ave_heat: float | None = None
    throughput: float | None = None
    p95_cal_time: float | None = None
    warmup_cal_time: float | None = None
    tasks_published: int | None = None
    tasks_finished: int | None = None
    tasks_total: int | None = None
    collisions: int | None = None  # the independent monitor's, both worlds
    sumo_collisions: int | None = None  # SUMO's counts: None (n.a.) in a discrete run
    teleports: int | None = None
    emergency_brakes: int | None = None
    deadlocks: int | None = None
    conflicts: int | None = None
    planner_errors: int | None = None
    safety_stops: int | None = None
    tasks_unfinished: int | None = None
    steps: int | None = None
    outcome: str = "pending"
    error: str = ""
    engine: str = ""
    planner: str = ""  # whsumo's motion level ("" in a sweep of an earlier whsumo: the paper's)
    wall_time_s: float | None = None
    command: str = ""
    task_model: str = ""
    goals: int | None = None
    goals_per_step: float | None = None
    goals_per_hour: float | None = None


RESULT_COLUMNS = tuple(f.name for f in dataclasses.fields(ResultRow))
SAFETY_COLUMNS = (
    "collisions",
    "sumo_collisions",
    "teleports",
    "emergency_brakes",
    "deadlocks",
    "conflicts",
    "planner_errors",
    "safety_stops",
    "tasks_unfinished",
)
# Columns that differ between two sweeps of the same spec (wall-clock measurements).
TIMING_COLUMNS = ("ave_cal_time", "p95_cal_time", "warmup_cal_time", "wall_time_s")
_TEXT_COLUMNS = frozenset(k for k, t in typing.get_type_hints(ResultRow).items() if t is str)


@functools.cache
def _summary_type() -> TypeAdapter[Summary]:
    """summary.json's validator and writer, built on first use (tens of ms: a command that
    reads and writes no run file, `whsumo --help`, skips it)."""
    return TypeAdapter(Summary)


@functools.cache
def _result_row_type() -> TypeAdapter[ResultRow]:
    """results.csv's row validator, built on first use."""
    return TypeAdapter(ResultRow)


def summary_json(summary: Summary) -> str:
    """summary.json's text: fields at their default left out, sorted keys, two-space indent,
    the stdlib's float text."""
    fields = _summary_type().dump_python(summary, exclude_defaults=True)
    return json.dumps(fields, indent=2, sort_keys=True) + "\n"


def read_summary(path: str | Path) -> Summary:
    """A summary.json, checked field by field; `InputError` naming the file and the field."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    try:
        # strict: a number in quotes or a 1.0 for a count is damage, not something to coerce
        return _summary_type().validate_json(data, strict=True)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        if first["type"] == "json_invalid":
            raise InputError(str(path), "", f"is not JSON: {first['ctx']['error']}") from None
        field, reason = _where(exc)
        raise InputError(str(path), field, f"not a whsumo run's summary: {reason}") from None


def read_results(path: str | Path) -> list[ResultRow]:
    """A sweep's results.csv, one `ResultRow` per line (empty cells are None); a damaged file
    is an `InputError` naming the file, the line and the reason."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            rows = []
            for row in reader:
                rows.append(_result_row(path, reader.line_num, row))
    except OSError as exc:
        raise InputError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(str(path), "", f"is not a CSV file: {exc}") from None
    if reader.fieldnames is None or "outcome" not in reader.fieldnames:
        raise InputError(str(path), "line 1", "has no results.csv header (no outcome column)")
    return rows


def _result_row(path: Path, line: int, row: dict[str | None, Any]) -> ResultRow:
    if None in row or None in row.values():
        raise InputError(str(path), f"line {line}", "has not as many cells as the header")
    cells = {k: v if k in _TEXT_COLUMNS or v != "" else None for k, v in row.items()}
    try:
        # lax: a cell's text is the number it reads
        return _result_row_type().validate_python(cells)
    except ValidationError as exc:
        field, reason = _where(exc)
        reason = f"column {field}: {reason}" if field else reason
        raise InputError(str(path), f"line {line}", reason) from None


def write_results(path: str | Path, rows: list[ResultRow]) -> None:
    """Write results.csv atomically (temporary name, then rename); None is an empty cell."""
    with atomic_open(path, "w") as handle:
        writer = csv.writer(handle)
        writer.writerow(RESULT_COLUMNS)
        for row in rows:
            writer.writerow("" if v is None else v for v in dataclasses.astuple(row))


def sha256_file(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _where(exc: ValidationError) -> tuple[str, str]:
    """(the field pydantic's first error points at, the reason): a string for `steps` is
    ("steps", "input should be a valid integer, got 'many'"); a nested one is dotted
    ("inputs.map.sha256", "deadlock_detail[0]")."""
    first = exc.errors(include_url=False)[0]
    loc = "".join(f"[{part}]" if isinstance(part, int) else f".{part}" for part in first["loc"])
    if first["type"] == "missing":
        return loc.lstrip("."), "missing"
    got = first["input"]
    shown = repr(got) if isinstance(got, str | int | float | None) else type(got).__name__
    message = first["msg"]
    return loc.lstrip("."), f"{message[:1].lower()}{message[1:]}, got {shown[:40]}"
