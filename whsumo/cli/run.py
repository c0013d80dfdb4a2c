"""The `whsumo run` subcommand: options, progress (see `whsumo.cli.progress`), and the end
summary.

Options override the scenario file by building a new scenario (`whsumo.config.apply_overrides`
from a plain dict); the run folder gets summary.json, tasks.csv, steps.csv and the rest (see
`whsumo.api.run`). Exit code 0 when every task finished with no conflict and no deadlock, 1
when the run ended otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from whsumo.api import CONTROLLERS, ENGINES, run
from whsumo.atomic import safe_name
from whsumo.cli.common import add_run_options, add_scenario, check_processes, run_options
from whsumo.cli.progress import run_progress
from whsumo.config import apply_overrides, config_key, load_scenario, resolve_scenario, to_dict
from whsumo.errors import InputError


def add_parser(sub) -> None:
    """Register `whsumo run`."""
    parser = sub.add_parser(
        "run",
        help="run a scenario: tasks, planner, robots; writes summary.json, tasks.csv, steps.csv",
        description="Run the lifelong warehouse on a scenario.",
    )
    add_scenario(parser, optional=True)
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default="sumo",
        help="sumo: SUMO moves the robots, whsumo commands them (default); "
        "discrete: the paper's lock-step model, no SUMO",
    )
    sumo = parser.add_argument_group("SUMO engine")
    sumo.add_argument(
        "--gui",
        action="store_true",
        help="watch the run in sumo-gui (through traci; needs a display)",
    )
    sumo.add_argument(
        "--sumo-output",
        action="store_true",
        help="keep SUMO's statistics, summary and tripinfo files in the run folder's sumo/",
    )
    sumo.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="whsumo",
        help="whsumo: the hierarchical planner (default); sumo: baseline, SUMO "
        "routes and resolves conflicts on its own (may collide or lock up)",
    )
    parser.add_argument(
        "--out",
        help="run folder (default: runs/<scenario>-<engine>-s<seed>-"
        "<key>, the key a hash of the effective configuration)",
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress (a bar on a terminal, else lines)"
    )
    parser.add_argument(
        "--progress-every",
        type=int,
        metavar="N",
        help="a plain progress line every N control steps (default: on a terminal a bar; "
        "elsewhere, e.g. piped or in a log, a line about every 20 s of work)",
    )
    parser.add_argument(
        "--planner-workers",
        type=int,
        default=1,
        metavar="N",
        help="plan the sectors of each step in N processes (the same decisions; faster where "
        "cores are free)",
    )
    parser.add_argument(
        "--no-trajectory",
        action="store_true",
        help="do not keep trajectory.npz (every robot at every step: what whsumo view plays)",
    )
    add_run_options(parser)
    parser.set_defaults(handler=_cmd_run)


# Options the SUMO-routing baseline has nothing to apply to (it has no sectors, routes or plans).
NOT_FOR_BASELINE = ("k", "kh", "kl", "horizon", "no_rolling")


def _cmd_run(args: argparse.Namespace) -> int:
    if args.engine == "discrete" and (args.gui or args.sumo_output or args.step_length is not None):
        raise InputError(
            "--engine", "engine", "--gui, --sumo-output and --step-length need --engine sumo"
        )
    check_processes("--planner-workers", args.planner_workers)
    options = run_options(args)
    if args.controller == "sumo":
        for name in NOT_FOR_BASELINE:
            if name in options:
                flag = "--" + name.replace("_", "-")
                raise InputError(
                    flag,
                    "controller",
                    "does not apply to --controller sumo "
                    "(SUMO routes its robots: no sectors, routes or plans)",
                )
    scenario = apply_overrides(load_scenario(resolve_scenario(args.scenario)), options)
    out = Path(args.out) if args.out else default_run_dir(scenario, args.engine, args.controller)
    if args.progress_every is not None and args.progress_every < 1:
        raise InputError("--progress-every", "", f"must be at least 1, got {args.progress_every}")
    display = run_progress(scenario.name, args.quiet, args.progress_every)
    try:
        result = run(
            scenario,
            engine=args.engine,
            controller=args.controller,
            gui=args.gui,
            sumo_output=args.sumo_output,
            progress=display.step,
            stage=display.stage,
            out_dir=out,
            trajectory=not args.no_trajectory,
            planner_workers=args.planner_workers,
        )
    finally:
        display.close()
    print_summary(result.summary, out, result.kept)
    return 0 if result.summary["ok"] else 1


def default_run_dir(scenario, engine: str, controller: str) -> Path:
    """runs/<name>-<engine>[-<controller>]-s<seed>-<key>: one folder per effective
    configuration, so a run with other options never replaces an earlier one."""
    label = engine if controller == "whsumo" else f"{engine}-{controller}"
    key = config_key(f"{engine}/{controller}", to_dict(scenario))[:8]
    return Path("runs") / f"{safe_name(scenario.name)}-{label}-s{scenario.seed}-{key}"


def _n(value: Any, digits: int = 1, unit: str = "") -> str:
    """A number for the summary, "n/a" when there is nothing to measure."""
    if value is None:
        return "n/a"
    return f"{value:.{digits}f}{unit}"


def headline(summary: dict[str, Any]) -> str:
    """What happened, in words that agree with the exit code."""
    outcome = summary["outcome"]
    finished, total = summary["tasks_finished"], summary.get("tasks_total", "?")
    counts = [
        f"{summary[k]} {label}"
        for k, label in (
            ("collisions", "collisions"),
            ("conflicts", "conflicts"),
            ("teleports", "teleports"),
            ("emergency_brakes", "emergency brakes"),
        )
        if summary.get(k)
    ]
    if "collisions" in summary:  # in SUMO a conflict is a collision: say it once
        counts = [c for c in counts if not c.endswith(" conflicts")]
    unsafe = f", UNSAFE: {', '.join(counts)}" if counts else ""
    if outcome == "finished":
        return f"finished: all {total} tasks, safely"
    if outcome == "unsafe":
        return f"UNSAFE: all {total} tasks finished, but with {', '.join(counts)}"
    if outcome == "deadlock":
        return f"DEADLOCK after {finished} of {total} tasks{unsafe}"
    if outcome == "stall":
        return f"STALLED after {finished} of {total} tasks: {summary['stall_reason']}{unsafe}"
    if outcome == "max_steps":
        return (
            f"STOPPED at max_steps ({summary['steps']} steps) after {finished} of "
            f"{total} tasks{unsafe}"
        )
    return f"{outcome}{unsafe}"


def print_summary(summary: dict[str, Any], out: Path | None, kept: tuple[str, ...] = ()) -> None:
    """The one-screen end-of-run summary (`kept`: the user's files the rerun carried over)."""
    throughput = summary["throughput"]
    makespan = summary["makespan"]
    fixed = summary["config"]["tasks"]["fixed"]
    tasks = (
        f"{len(fixed)} fixed tasks" if fixed else f"frequency {summary['frequency']:g} tasks/step"
    )
    lines = [
        f"{summary['config']['name']} on {summary['engine']}: {headline(summary)}",
        f"  run                seed {summary['seed']}, {summary['robots']} robots, {tasks}, "
        f"{summary['faults']}, {summary['controller']} controller",
        f"  tasks finished     {summary['tasks_finished']} / {summary['tasks_published']} "
        f"published",
        f"  makespan           {'n/a' if makespan is None else f'{makespan} steps'} "
        f"(throughput {_n(throughput, 2)} tasks/step over {summary['steps']} steps)",
        f"  task waiting time  {_n(summary['ave_task_waiting_time'], unit=' steps')} "
        "(publish -> pickup)",
        f"  task finish time   {_n(summary['ave_task_finish_time'], unit=' steps')} "
        "(publish -> delivered)",
        f"  heat max/ave-max/ave {_n(summary['max_max_heat'], 3)} / "
        f"{_n(summary['ave_max_heat'], 3)} / {_n(summary['ave_ave_heat'], 3)}",
        f"  delayed / lost     {_n(summary['ave_delay'])} / {_n(summary['ave_lost'])} "
        "robots per step",
        f"  controller time    {_ms(summary['ave_cal_time'])} ms/step mean, "
        f"{_ms(summary['p95_cal_time'])} ms p95",
        f"  safety             {summary['conflicts']} conflicts, {summary['deadlocks']} "
        f"deadlocked robots"
        + (
            ""
            if summary["safety_stops"] is None
            else f"; {summary['safety_stops']} onboard stops (moves the robots' own "
            "collision avoidance held back)"
        ),
    ]
    if "collisions" in summary:
        lines.append(
            f"  in SUMO            {summary['collisions']} collisions, "
            f"{summary['teleports']} teleports, {summary['emergency_brakes']} "
            f"emergency brakes"
        )
    if summary["deadlocks"]:
        lines.append(f"  deadlocked robots: {summary['deadlocked_robots']}")
        for d in summary.get("deadlock_detail", [])[:5]:
            where = f" on {d['lane']} at {d['pos']} m" if "lane" in d else ""
            lines.append(
                f"    robot {d['robot']} ({d['state']}) at cell {d['cell']} "
                f"(x {d['x']}, y {d['y']}){where}, no progress for "
                f"{d['waiting_steps']} steps"
            )
    if out is not None:
        lines.append(f"  results in {out}/ (summary.json, tasks.csv, steps.csv)")
    if kept:
        lines.append(
            f"  kept in {out}/: {', '.join(kept)} (not whsumo's: carried over from the earlier "
            "run's folder)"
        )
    print("\n".join(lines))


def _ms(seconds: float | None) -> str:
    return "n/a" if seconds is None else f"{1000 * seconds:.1f}"
