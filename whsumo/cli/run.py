"""The `whsumo run` subcommand: options, progress, and the end summary.

Options override the scenario file by building a new scenario (`whsumo.config.apply_overrides`
from a plain dict); the run folder gets summary.json, tasks.csv, steps.csv and the rest (see
`whsumo.api.run`). Exit code 0 when every task finished with no conflict and no deadlock, 1
when the run ended otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from whsumo.api import CONTROLLERS, ENGINES, run
from whsumo.cli.common import add_run_options, add_scenario, run_options
from whsumo.config import apply_overrides, load_scenario, resolve_scenario
from whsumo.errors import InputError


def add_parser(sub) -> None:
    """Register `whsumo run`."""
    parser = sub.add_parser("run", help="run a scenario: tasks, planner, robots; writes "
                            "summary.json, tasks.csv, steps.csv",
                            description="Run the lifelong warehouse on a scenario.")
    add_scenario(parser, optional=True)
    parser.add_argument("--engine", choices=ENGINES, default="sumo",
                        help="sumo: SUMO moves the robots, whsumo commands them (default); "
                        "discrete: the paper's lock-step model, no SUMO")
    sumo = parser.add_argument_group("SUMO engine")
    sumo.add_argument("--gui", action="store_true",
                      help="watch the run in sumo-gui (through traci; needs a display)")
    sumo.add_argument("--sumo-output", action="store_true",
                      help="keep SUMO's statistics, summary and tripinfo files in the run "
                      "folder's sumo/")
    sumo.add_argument("--controller", choices=CONTROLLERS, default="whsumo",
                      help="whsumo: the hierarchical planner (default); sumo: baseline, SUMO "
                      "routes and resolves conflicts on its own (may collide or lock up)")
    parser.add_argument("--out", help="run folder (default: runs/<scenario>-<engine>-s<seed>)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_run_options(parser)
    parser.set_defaults(handler=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    if args.engine == "discrete" and (args.gui or args.sumo_output
                                      or args.step_length is not None):
        raise InputError("--engine", "engine", "--gui, --sumo-output and --step-length need "
                         "--engine sumo")
    scenario = load_scenario(resolve_scenario(args.scenario))
    scenario = apply_overrides(scenario, run_options(args))
    label = args.engine if args.controller == "whsumo" else f"{args.engine}-{args.controller}"
    out = Path(args.out or f"runs/{scenario.name}-{label}-s{scenario.seed}")
    progress, close = _progress_bar(scenario, args.quiet)
    try:
        result = run(scenario, engine=args.engine, controller=args.controller, gui=args.gui,
                     sumo_output=args.sumo_output, progress=progress, out_dir=out)
    finally:
        close()
    print_summary(result.summary, out)
    summary = result.summary
    ok = (summary["outcome"] == "finished" and summary["conflicts"] == 0
          and summary["deadlocks"] == 0 and summary.get("collisions", 0) == 0
          and summary.get("teleports", 0) == 0)
    return 0 if ok else 1


def _progress_bar(scenario, quiet: bool):
    """A rich progress bar over finished tasks on a terminal; nothing elsewhere."""
    if quiet or not sys.stderr.isatty():
        return None, lambda: None
    bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("step {task.fields[step]} waiting {task.fields[waiting]} "
                              "lost {task.fields[lost]}{task.fields[safety]}"),
                   TimeElapsedColumn(), transient=True)
    bar.start()
    task = bar.add_task(scenario.name, total=scenario.tasks.count, step=0, waiting=0, lost=0,
                        safety="")

    def update(step: int, counts: dict[str, Any]) -> None:
        if step % 5 == 0:
            safety = (f" collisions {counts['collisions']} e-brakes "
                      f"{counts['emergency_brakes']}" if "collisions" in counts else "")
            bar.update(task, completed=counts["finished"], total=counts["total"], step=step,
                       waiting=counts["waiting"], lost=counts["lost"], safety=safety)

    return update, bar.stop


def print_summary(summary: dict[str, Any], out: Path | None) -> None:
    """The one-screen end-of-run summary."""
    lines = [
        f"{summary['config']['name']} on {summary['engine']}: {summary['outcome']} "
        f"(seed {summary['seed']}, {summary['robots']} robots, frequency "
        f"{summary['frequency']:g}, f_m {summary['fm']:g}, f_c {summary['fc']:g})",
        f"  tasks finished     {summary['tasks_finished']} / {summary['tasks_published']}",
        f"  makespan           {summary['makespan']} steps "
        f"(throughput {summary['throughput']:.2f} tasks/step)",
        f"  task waiting time  {summary['ave_task_waiting_time']:.1f} steps (publish -> pickup)",
        f"  task finish time   {summary['ave_task_finish_time']:.1f} steps "
        "(publish -> delivered)",
        f"  heat max/ave-max/ave {summary['max_max_heat']:.3f} / {summary['ave_max_heat']:.3f} "
        f"/ {summary['ave_ave_heat']:.3f}",
        f"  delayed / lost     {summary['ave_delay']:.1f} / {summary['ave_lost']:.1f} "
        "robots per step",
        f"  controller time    {1000 * summary['ave_cal_time']:.1f} ms/step mean, "
        f"{1000 * summary['p95_cal_time']:.1f} ms p95",
        f"  safety             {summary['conflicts']} conflicts, {summary['deadlocks']} "
        f"deadlocked robots, {summary['safety_stops']} onboard stops",
    ]
    if "collisions" in summary:
        lines.append(f"  in SUMO            {summary['collisions']} collisions, "
                     f"{summary['teleports']} teleports, {summary['emergency_brakes']} "
                     f"emergency brakes ({summary.get('controller', 'whsumo')} controller)")
    if summary["deadlocks"]:
        lines.append(f"  deadlocked robots: {summary['deadlocked_robots']}")
        for d in summary.get("deadlock_detail", [])[:5]:
            where = f" on {d['lane']} at {d['pos']} m" if "lane" in d else ""
            lines.append(f"    robot {d['robot']} ({d['state']}) at cell {d['cell']} "
                         f"(x {d['x']}, y {d['y']}){where}, no progress for "
                         f"{d['waiting_steps']} steps")
    if out is not None:
        lines.append(f"  results in {out}/ (summary.json, tasks.csv, steps.csv)")
    print("\n".join(lines))
