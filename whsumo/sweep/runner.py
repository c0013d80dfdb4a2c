"""Running a sweep: plan, skip what is done, dispatch the rest, store every answer, keep going.

`run_sweep(spec, out_dir, ...)` is the API behind `whsumo sweep`. The sweep folder holds
sweep.json (the spec and every planned run), runs/<key>/ per run (point.json, then the run's files
with summary.json last, or error.txt) and results.csv, rewritten as runs finish and at the end. A
run whose summary.json exists is complete and skipped on restart; a failed run is recorded and the
others go on; on Ctrl-C the workers are stopped, everything finished is kept, and the runs cut
short are recorded as interrupted. A folder is only ever resumed by the same sweep: a user's folder,
or a sweep of other options (whose results.csv would be overwritten, named option by option), is
refused.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from whsumo.atomic import check_target, write_atomic
from whsumo.errors import InputError
from whsumo.layout import build_layout, validate_layout
from whsumo.metrics.trajectory import TRAJECTORY_FILE
from whsumo.sweep.executors import make_backend
from whsumo.sweep.plan import RunPoint, SweepSpec, first_scenario, plan_runs, root_seed
from whsumo.sweep.results import NOT_COMPLETE, ResultRow, read_summary, result_row, write_results

Progress = Callable[[int, int, str], None]


@dataclass
class SweepOutcome:
    """What happened: the planned points, results rows, and which runs ran, were skipped,
    failed or were cut short."""

    directory: Path
    points: list[RunPoint]
    rows: list[ResultRow]
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    interrupted: list[str] = field(default_factory=list)
    cancelled: bool = False
    seconds: float = 0.0

    @property
    def unsafe(self) -> list[ResultRow]:
        """Complete runs that did not finish every task safely."""
        return [
            r
            for r in self.rows
            if r.outcome not in NOT_COMPLETE
            and (
                r.outcome != "finished"
                or r.collisions
                or r.conflicts
                or r.planner_errors
                or r.deadlocks
            )
        ]

    @property
    def exit_code(self) -> int:
        """130 interrupted, 1 a run failed or ended unsafely, 0 otherwise (as `whsumo run`)."""
        if self.cancelled:
            return 130
        return 1 if self.failed or self.unsafe else 0


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
) -> SweepOutcome:
    """Run every point of `spec` not yet complete in `out_dir`; see the module docstring.

    `executor` is "local" (`workers` processes; 1 = in this process; default: every core) or
    "dask" (`scheduler` address). A KeyboardInterrupt is caught: the outcome says what was cut.
    """
    if workers is not None and workers < 1:
        raise InputError("--workers", "", f"must be at least 1, got {workers}")
    directory = Path(out_dir)
    _check_sweep_folder(directory, spec)
    points = plan_runs(spec, directory)
    # The floor is the same at every point: a broken one is bad input, not 130 failed runs.
    scenario = first_scenario(points)
    validate_layout(build_layout(scenario), scenario)
    runs_dir = directory / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    _write_sweep_json(directory, spec, points)
    jobs = _jobs(spec, points)
    by_key: dict[str, list[int]] = {}
    for index, point in enumerate(points):
        by_key.setdefault(point.key, []).append(index)
    outcome = SweepOutcome(directory, points, [])
    todo = _prepare(jobs, points, by_key, runs_dir, outcome)
    status: dict[str, str] = {}
    outcome.rows = [result_row(p, runs_dir / p.key) for p in points]
    last_write = {"at": float("-inf"), "took": 0.0}

    def refresh(keys: list[str] | None = None, force: bool = True) -> None:
        """Rebuild the rows of `keys` (all when None); rewrite results.csv, after a run only
        when it costs at most ~5 % of the time (10^5 rows take a while to write)."""
        for key in by_key if keys is None else keys:
            for index in by_key[key]:
                point = points[index]
                outcome.rows[index] = result_row(point, runs_dir / key, status.get(key))
        now = time.perf_counter()
        if force or now - last_write["at"] >= 20 * last_write["took"]:
            write_results(directory / "results.csv", outcome.rows)
            last_write.update(at=time.perf_counter(), took=time.perf_counter() - now)

    started = time.perf_counter()
    if progress is not None:
        progress(len(outcome.skipped), len(jobs), "")
    workers = min(workers or os.cpu_count() or 1, len(todo))
    backend = make_backend(executor, workers, scheduler) if todo else None
    try:
        if backend is not None:
            _dispatch(backend, todo, runs_dir, outcome, len(jobs), refresh, progress)
    except KeyboardInterrupt:
        _interrupted(backend, todo, runs_dir, outcome, status)
        backend = None
    finally:
        if backend is not None:
            backend.close()
        outcome.seconds = time.perf_counter() - started
        refresh()
    return outcome


def _spec_record(spec: SweepSpec) -> dict[str, Any]:
    """The spec as sweep.json stores it."""
    return {
        "scenario": spec.scenario,
        "engine": spec.engine,
        "experiments": list(spec.experiments),
        "frequencies": list(spec.frequencies),
        "levels": list(spec.levels),
        "trials": spec.trials,
        "seed": spec.seed,
        "root_seed": root_seed(spec),
        "baseline": spec.baseline,
        "options": spec.options,
        # only when set: the specs of earlier sweeps (the paper's planner alone) stay equal
        **({"planners": list(spec.planners)} if spec.planners != ("paper",) else {}),
    }


def _check_sweep_folder(directory: Path, spec: SweepSpec) -> None:
    """Refuse a non-empty folder that is not a sweep, and a sweep of other options."""
    marker = directory / "sweep.json"
    check_target(directory, lambda d: (d / "sweep.json").is_file(), "a whsumo sweep")
    if not marker.is_file():
        return
    try:
        stored = json.loads(marker.read_text())["spec"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(str(marker), "spec", f"cannot be read: {exc}") from None
    wanted = json.loads(json.dumps(_spec_record(spec)))
    changed = spec_differences(stored, wanted)
    if changed:
        raise InputError(
            str(marker),
            "",
            f"holds a sweep made with other options: {'; '.join(changed)}; resume it with "
            "its own options or choose another --out",
        )


# How sweep.json's spec entries are typed on the command line.
SPEC_FLAGS = {
    "engine": "--engine",
    "experiments": "--experiments",
    "frequencies": "--frequencies",
    "levels": "--levels",
    "trials": "--trials",
    "seed": "--seed",
    "baseline": "--baseline",
    "planners": "--planners",
}


def spec_differences(stored: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """Each option in which two sweep specs differ, named as typed and with both values, e.g.
    "--trials 5 there, 1 asked" or "--no-rolling on there, off asked"."""

    def shown(value: Any, other: Any) -> str:
        if value is None:
            return "off" if isinstance(other, bool) else "unset"
        if isinstance(value, bool):
            return "on" if value else "off"
        if isinstance(value, list):
            return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
        return f"{value:g}" if isinstance(value, float) else str(value)

    def flat(spec: dict[str, Any]) -> dict[str, Any]:
        entries = {k: v for k, v in spec.items() if k not in ("options", "root_seed")}
        for name, value in (spec.get("options") or {}).items():
            if value is not None and value is not False:
                entries["--" + name.replace("_", "-")] = value
        return entries

    there, asked = flat(stored), flat(wanted)
    lines = []
    for name in sorted(there.keys() | asked.keys(), key=lambda n: (n.startswith("--"), n)):
        if there.get(name) != asked.get(name):
            flag = SPEC_FLAGS.get(name, name)
            one, two = there.get(name), asked.get(name)
            lines.append(f"{flag} {shown(one, two)} there, {shown(two, one)} asked")
    if not lines and stored.get("root_seed") != wanted.get("root_seed"):
        lines.append(
            f"root seed {stored.get('root_seed')} there, {wanted.get('root_seed')} asked "
            "(the scenario's seed changed)"
        )
    return lines


def _write_sweep_json(directory: Path, spec: SweepSpec, points: list[RunPoint]) -> None:
    _write_json(
        directory / "sweep.json",
        {"spec": _spec_record(spec), "runs": [p.as_dict() for p in points]},
    )


def _jobs(spec: SweepSpec, points: list[RunPoint]) -> dict[str, dict[str, Any]]:
    """One job per distinct run (points that share a key share a run)."""
    jobs: dict[str, dict[str, Any]] = {}
    for point in points:
        jobs.setdefault(
            point.key,
            {
                "key": point.key,
                "label": point.label,
                "engine": point.engine,
                "planner": point.planner,
                "config": point.config,
                "keep": spec.keep,
            },
        )
    return jobs


def _prepare(
    jobs: dict[str, dict[str, Any]],
    points: list[RunPoint],
    by_key: dict[str, list[int]],
    runs_dir: Path,
    outcome: SweepOutcome,
) -> list[dict[str, Any]]:
    """The jobs still to run (complete runs are skipped, unless the sweep keeps trajectories
    and a run has none: its rerun makes the same decisions), each with its run folder ready."""
    todo = []
    for key, job in jobs.items():
        run_dir = runs_dir / key
        lacking = "trajectories" in job["keep"] and not (run_dir / TRAJECTORY_FILE).is_file()
        if read_summary(run_dir) is not None and not lacking:
            outcome.skipped.append(key)
            continue
        run_dir.mkdir(exist_ok=True)
        (run_dir / "error.txt").unlink(missing_ok=True)  # a failure of an earlier attempt
        _write_json(
            run_dir / "point.json",
            {"runs": [points[i].as_dict() for i in by_key[key]], "config": job["config"]},
        )
        todo.append(job)
    return todo


def _dispatch(
    backend,
    todo: list[dict[str, Any]],
    runs_dir: Path,
    outcome: SweepOutcome,
    total: int,
    refresh,
    progress: Progress | None,
) -> None:
    """Store every answer as it comes: the run's files, or its error."""
    done = len(outcome.skipped)
    for job, answer in backend.results(todo):
        run_dir = runs_dir / job["key"]
        if "error" in answer:
            _record_error(run_dir, answer)
            outcome.failed[job["key"]] = answer["error"]
        else:
            _store_run(run_dir, answer["files"])
        outcome.ran.append(job["key"])
        done += 1
        refresh([job["key"]], force=False)
        if progress is not None:
            progress(done, total, job["label"])


def _interrupted(
    backend,
    todo: list[dict[str, Any]],
    runs_dir: Path,
    outcome: SweepOutcome,
    status: dict[str, str],
) -> None:
    """Ctrl-C: stop the workers; the runs cut short say so, the others stay pending."""
    outcome.cancelled = True
    cut = [job["key"] for job in backend.in_flight] if backend is not None else []
    if backend is not None:
        backend.close()
    for key in cut:
        if read_summary(runs_dir / key) is None:
            _record_error(
                runs_dir / key,
                {
                    "error": "interrupted (Ctrl-C) before this run finished; rerun the sweep "
                    "to resume",
                    "traceback": "",
                },
            )
            status[key] = "interrupted"
            outcome.interrupted.append(key)
    started_keys = set(outcome.ran) | set(cut)
    for job in todo:
        if job["key"] not in started_keys:
            status[job["key"]] = "pending"


def _store_run(run_dir: Path, files: dict[str, bytes]) -> None:
    """Write a run's files atomically, summary.json last (its presence marks the run done)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "summary.json").unlink(missing_ok=True)
    for name in sorted(files, key=lambda n: n == "summary.json"):
        _atomic_bytes(run_dir / name, files[name])
    (run_dir / "error.txt").unlink(missing_ok=True)


def _record_error(run_dir: Path, answer: dict[str, Any]) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    text = (
        answer["error"] + "\n" + (("\n" + answer["traceback"]) if answer.get("traceback") else "")
    )
    _atomic_bytes(run_dir / "error.txt", text.encode())


def _write_json(path: Path, data: Any) -> None:
    _atomic_bytes(path, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def _atomic_bytes(path: Path, data: bytes) -> None:
    write_atomic(path, data)
