"""`whsumo sweep` and `whsumo report`: thin shells over whsumo.sweep and whsumo.metrics.report.

`sweep` takes every `whsumo run` option (shared by all runs), the lists to sweep and where to run;
it prints a progress bar on a terminal (a line per finished run elsewhere) and a short end
summary, and exits 0 when every run finished its tasks safely, 1 when a run failed or ended
otherwise (naming it), 130 on Ctrl-C and 2 for bad input. `report` writes report.md and
report.html beside a sweep's or a run's files.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from whsumo.cli.common import add_run_options, add_scenario, check_processes, run_options
from whsumo.cli.progress import sweep_progress
from whsumo.config import ENGINES
from whsumo.errors import InputError
from whsumo.sweep.plan import (
    DEFAULT_FREQUENCIES,
    DEFAULT_TRIALS,
    SweepSpec,
    default_experiments,
    root_seed,
)

SWEEP_HELP = """\
Experiments (--experiments, default A,B: the paper's two; B alone when the scenario has a
fixed task list, as lab has):
  A     indices vs task frequency (--frequencies) at one uncertainty level (--level, default 1)
  B     indices vs uncertainty level (--levels) at one task frequency (--frequency, default 5)
  grid  every frequency x every level
Each point runs --trials times; --baseline adds the shortest-path baseline (--kh 0 --kl 0)
beside every run, with the same seed; --planners paper,pibt adds a PIBT run (variant pibt)
beside every run of the paper's planner, with the same seed. Every run's seed derives from
the root seed (--seed) and the point, and results.csv records the `whsumo run` command that
reproduces it alone.
Results: DIR/results.csv, DIR/runs/<key>/ per run; rerunning the same command resumes.
"""


def add_parsers(sub) -> None:
    """Register `whsumo sweep` and `whsumo report`."""
    sweep = sub.add_parser(
        "sweep",
        help="run the paper's experiments (indices vs task frequency and vs "
        "uncertainty level), in parallel and resumable",
        description="Sweep task frequency and uncertainty level over a scenario: every run's\n"
        "files go to DIR/runs/<key>/, one row per run to DIR/results.csv.",
        epilog=SWEEP_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scenario(sweep, optional=True)
    sweep.add_argument(
        "--engine",
        choices=ENGINES,
        default="discrete",
        help="engine of every run (default: discrete)",
    )
    sweep.add_argument(
        "--out", metavar="DIR", help="sweep folder (default: sweeps/<scenario>-<engine>-s<seed>)"
    )
    sweep.add_argument(
        "--experiments",
        metavar="LIST",
        help="comma list of A, B, grid (default: A,B; B alone for a scenario with a fixed "
        "task list, e.g. lab)",
    )
    sweep.add_argument(
        "--frequencies",
        metavar="LIST",
        help="task frequencies of experiments A and grid (default: 1,2,3,4,5,6,7,8)",
    )
    sweep.add_argument(
        "--levels",
        default="1,2,3,4,5",
        metavar="LIST",
        help="uncertainty levels of experiments B and grid (default: 1,2,3,4,5)",
    )
    sweep.add_argument(
        "--trials",
        type=int,
        default=DEFAULT_TRIALS,
        metavar="N",
        help=f"runs per point, each with its own seed (default: {DEFAULT_TRIALS})",
    )
    sweep.add_argument(
        "--baseline",
        action="store_true",
        help="add the shortest-path baseline (--kh 0 --kl 0) beside every run",
    )
    sweep.add_argument(
        "--planners",
        default="paper",
        metavar="LIST",
        help="motion levels side by side, each run of a point with the same seed: paper "
        "(default), pibt, pibt-window, pibt-guided (the field's joint planner; on one-way "
        "floors lock-step only)",
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="local worker processes (default: every core; 1 = in this process)",
    )
    sweep.add_argument(
        "--executor",
        choices=("local", "dask"),
        default="local",
        help="local processes (default) or a Dask cluster (--scheduler)",
    )
    sweep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://HOST:8786 (needs the extra: "
        "pip install 'whsumo[cluster]')",
    )
    sweep.add_argument(
        "--keep",
        default="",
        metavar="LIST",
        help="what each run keeps beside its results: trajectories "
        "(trajectory.npz and view.html per run; ~5-15 MB each at 1008 robots)",
    )
    sweep.add_argument(
        "--dry-run", action="store_true", help="list the runs and their commands; run nothing"
    )
    sweep.add_argument(
        "--quiet",
        action="store_true",
        help="no progress (a bar on a terminal; elsewhere, e.g. piped, a line per finished run)",
    )
    add_run_options(sweep)
    sweep.set_defaults(handler=_cmd_sweep)

    report = sub.add_parser(
        "report",
        help="write report.md and report.html (with PNG figures) for a sweep or a run folder",
        description="Figures and tables of a sweep (indices vs frequency and level, baseline "
        "comparison, floor heat maps, safety) or of one run (time series, heat map).",
    )
    report.add_argument(
        "directory", help="a sweep folder (results.csv) or a `whsumo run` folder (summary.json)"
    )
    report.set_defaults(handler=_cmd_report)


def sweep_spec(args: argparse.Namespace) -> SweepSpec:
    """The `SweepSpec` the parsed options describe."""
    options = {k: v for k, v in run_options(args).items() if k != "seed"}
    if args.experiments is not None:
        experiments = tuple(_words(args.experiments))
    else:
        experiments = default_experiments(args.scenario)
        if "A" not in experiments and args.frequencies is not None:
            raise InputError(
                "--frequencies",
                "",
                f"does not apply: {args.scenario} has a fixed task list (tasks.fixed), so its "
                "sweep varies the uncertainty level only (experiment B)",
            )
    frequencies = (
        DEFAULT_FREQUENCIES
        if args.frequencies is None
        else tuple(_numbers("--frequencies", args.frequencies, float))
    )
    return SweepSpec(
        scenario=args.scenario,
        engine=args.engine,
        experiments=experiments,
        frequencies=frequencies,
        levels=tuple(_numbers("--levels", args.levels, int)),
        trials=args.trials,
        seed=args.seed,
        baseline=args.baseline,
        options=options,
        keep=tuple(_words(args.keep)),
        planners=tuple(_words(args.planners)),
    )


def _cmd_sweep(args: argparse.Namespace) -> int:
    from whsumo.sweep import plan_runs, run_sweep

    check_processes("--workers", args.workers)
    if args.engine == "discrete" and args.step_length is not None:
        raise InputError("--step-length", "", "is a SUMO step: it needs --engine sumo")
    spec = sweep_spec(args)
    out = Path(args.out or f"sweeps/{Path(spec.scenario).stem}-{spec.engine}-s{root_seed(spec)}")
    if args.dry_run:
        points = plan_runs(spec, out)
        for point in points:
            print(f"{point.label:<24} seed {point.seed:<19} {point.command}")
        print(f"{len(points)} runs ({len({p.key for p in points})} distinct) into {out}/")
        return 0
    display = sweep_progress(args.quiet)
    try:
        outcome = run_sweep(
            spec,
            out,
            executor=args.executor,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=display.run_done,
        )
    finally:
        display.close()
    _print_summary(outcome, args)
    return outcome.exit_code


def _print_summary(outcome, args: argparse.Namespace) -> None:
    labels = {p.key: p.label for p in outcome.points}
    where = (
        f"on {args.scheduler}"
        if args.executor == "dask"
        else f"on {args.workers} worker{'s' * (args.workers != 1)}"
    )
    total = len(labels)
    print(
        f"sweep {outcome.directory}: {total} runs: {len(outcome.ran)} ran, "
        f"{len(outcome.skipped)} skipped (complete), {len(outcome.failed)} failed, "
        f"{len(outcome.interrupted)} interrupted; {outcome.seconds:.1f} s {where}"
    )
    finished = [r for r in outcome.rows if r.outcome == "finished"]
    if finished:
        makespans = [r.makespan for r in finished]
        print(
            f"  finished runs      {len(finished)}; makespan {min(makespans)}-"
            f"{max(makespans)} steps"
        )
    print(
        f"  results            {outcome.directory / 'results.csv'} (one row per run); "
        f"figures: whsumo report {outcome.directory}"
    )
    for key, error in outcome.failed.items():
        print(
            f"  FAILED {labels[key]} ({outcome.directory / 'runs' / key / 'error.txt'}): {error}",
            file=sys.stderr,
        )
    for row in outcome.unsafe:
        print(
            f"  UNSAFE {labels[row.key]}: {row.outcome}, {row.conflicts} conflicts, "
            f"{row.planner_errors or 0} planner errors, "
            f"{row.deadlocks} deadlocks, {row.tasks_unfinished} tasks unfinished",
            file=sys.stderr,
        )
    if outcome.cancelled:
        names = ", ".join(labels[k] for k in outcome.interrupted) or "none"
        print(
            f"whsumo: sweep interrupted; finished runs are kept; cut short: {names}. "
            "Run the same command again to resume.",
            file=sys.stderr,
        )


def _cmd_report(args: argparse.Namespace) -> int:
    from whsumo.metrics.report import write_report

    result = write_report(args.directory)
    print(f"report: {result.markdown} and {result.html} ({len(result.figures)} figures)")
    for note in result.notes:
        print(f"  note: {note}")
    return 0


def _words(text: str) -> list[str]:
    return [w.strip() for w in text.split(",") if w.strip()]


def _numbers(option: str, text: str, kind: type) -> list:
    values = []
    for word in _words(text):
        try:
            values.append(kind(word))
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise InputError(option, "", f"{word!r} is not {what}") from None
    return values
