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

from whsumo.atomic import safe_name
from whsumo.cli.common import add_run_options, add_scenario, check_processes, run_options
from whsumo.cli.progress import run_progress
from whsumo.config import (
    CONTROLLERS,
    ENGINES,
    PLANNERS,
    apply_overrides,
    config_key,
    to_dict,
)
from whsumo.errors import InputError
from whsumo.metrics.runfiles import Summary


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
    parser.add_argument(
        "--planner",
        choices=PLANNERS,
        default=PAPER,
        help="the motion level: paper (sector routing and per-sector CA*/CBS, default); "
        "pibt: the field's lifelong PIBT, every robot's move planned jointly (one-way floors: "
        "lock-step world only); "
        "pibt-window: PIBT rolled out K steps ahead (--k), as far as an offline robot drives; "
        "pibt-guided: PIBT on a crisscross guidance (grid floors; the strongest on kiva.map)",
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
        help="keep SUMO's own outputs in the run folder's sumo/: FCD, edgeData and laneData "
        "(every sim.output_interval_s), tripinfo per task leg, collisions, summary, statistics",
    )
    sumo.add_argument(
        "--sumo-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="pass an option to sumo, e.g. fcd-output.acceleration=true (repeatable; options "
        "that would break the run are refused)",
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


PAPER = PLANNERS[0]
# Options the SUMO-routing baseline has nothing to apply to (it has no sectors, routes or plans).
NOT_FOR_BASELINE = ("k", "kh", "kl", "horizon", "no_rolling")


def _cmd_run(args: argparse.Namespace) -> int:
    from whsumo.api import run
    from whsumo.layout.mapimport import read_scenario

    sumo_only = args.gui or args.sumo_output or args.sumo_option or args.step_length is not None
    if args.engine == "discrete" and sumo_only:
        raise InputError(
            "--engine",
            "engine",
            "--gui, --sumo-output, --sumo-option and --step-length need --engine sumo",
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
    if args.controller == "sumo" and args.planner != PAPER:
        raise InputError("--planner", "controller", "does not apply to --controller sumo")
    scenario = apply_overrides(read_scenario(args.scenario), options)
    out = (
        Path(args.out)
        if args.out
        else default_run_dir(scenario, args.engine, args.controller, args.planner)
    )
    if args.progress_every is not None and args.progress_every < 1:
        raise InputError("--progress-every", "", f"must be at least 1, got {args.progress_every}")
    display = run_progress(scenario.name, args.quiet, args.progress_every)
    try:
        result = run(
            scenario,
            engine=args.engine,
            controller=args.controller,
            planner=args.planner,
            gui=args.gui,
            sumo_output=args.sumo_output,
            sumo_option=args.sumo_option,
            progress=display.step,
            stage=display.stage,
            out_dir=out,
            trajectory=not args.no_trajectory,
            planner_workers=args.planner_workers,
        )
    finally:
        display.close()
    print_summary(result.summary, out, result.kept)
    return 0 if result.summary.ok else 1


def default_run_dir(scenario, engine: str, controller: str, planner: str = PAPER) -> Path:
    """runs/<name>-<engine>[-<controller>][-<planner>]-s<seed>-<key>: one folder per effective
    configuration, so a run with other options never replaces an earlier one."""
    label = engine if controller == "whsumo" else f"{engine}-{controller}"
    choice = f"{engine}/{controller}"
    if planner != PAPER:
        label, choice = f"{label}-{safe_name(planner)}", f"{choice}/{planner}"
    key = config_key(choice, to_dict(scenario))[:8]
    return Path("runs") / f"{safe_name(scenario.name)}-{label}-s{scenario.seed}-{key}"


def _n(value: Any, digits: int = 1, unit: str = "") -> str:
    """A number for the summary, "n/a" when there is nothing to measure."""
    if value is None:
        return "n/a"
    return f"{value:.{digits}f}{unit}"


def headline(summary: Summary) -> str:
    """What happened, in words that agree with the exit code."""
    outcome = summary.outcome
    finished, total = summary.tasks_finished, summary.tasks_total
    counts = [
        f"{value} {label}"
        for value, label in (
            (summary.collisions, "collisions"),
            (summary.sumo_collisions, "SUMO collisions"),
            # a conflict is a collision (its earlier name): say it once
            (None if summary.collisions is not None else summary.conflicts, "conflicts"),
            (summary.teleports, "teleports"),
            (summary.emergency_brakes, "emergency brakes"),
            (summary.planner_errors, "planner errors"),
        )
        if value
    ]
    unsafe = f", UNSAFE: {', '.join(counts)}" if counts else ""
    if summary.task_model == "kiva":  # its goals never run out: it ends at max_steps
        if outcome == "finished":
            return (
                f"finished: {summary.steps} steps of kiva goals ({summary.goals} reached), safely"
            )
        if outcome == "unsafe":
            return f"UNSAFE: {summary.steps} steps of kiva goals, with {', '.join(counts)}"
    if outcome == "finished":
        return f"finished: all {total} tasks, safely"
    if outcome == "unsafe":
        return f"UNSAFE: all {total} tasks finished, but with {', '.join(counts)}"
    if outcome == "deadlock":
        return f"DEADLOCK after {finished} of {total} tasks{unsafe}"
    if outcome == "stall":
        return f"STALLED after {finished} of {total} tasks: {summary.stall_reason}{unsafe}"
    if outcome == "max_steps":
        return (
            f"STOPPED at max_steps ({summary.steps} steps) after {finished} of "
            f"{total} tasks{unsafe}"
        )
    return f"{outcome}{unsafe}"


def print_summary(summary: Summary, out: Path | None, kept: tuple[str, ...] = ()) -> None:
    """The one-screen end-of-run summary: every value starts in one column; times in steps
    also in simulated seconds (`kept`: the user's files the rerun carried over)."""
    s = summary
    step_s = float(s.config["sim"]["control_step_s"])

    def steps(value: float | None) -> str:
        if value is None:
            return "n/a"
        return f"{value:.1f} steps ({_duration(value * step_s)})"

    model = s.task_model or "paper"
    fixed = "tasks" in s.inputs or bool(s.config.get("tasks", {}).get("fixed"))
    tasks = f"{s.tasks_total} fixed tasks" if fixed else f"frequency {s.frequency:g} tasks/step"
    if model == "errands":
        reveal = s.config.get("tasks", {}).get("reveal", 1)
        tasks = f"{s.tasks_total} errand tasks, {reveal} revealed per robot"
    elif model == "kiva":
        tasks = "kiva goals (a random next goal per robot)"
    makespan = (
        "n/a" if s.makespan is None else f"{s.makespan} steps ({_duration(s.makespan * step_s)})"
    )
    # an earlier whsumo had no monitor: its SUMO run's collisions were SUMO's (no
    # sumo_collisions then), its discrete run had none
    earlier = s.collisions is None or (s.sumo_collisions is None and s.teleports is not None)
    monitored = (
        f"{s.conflicts} conflicts"
        if earlier
        else f"{s.collisions} collisions (independent monitor)"
    )
    lines = [
        f"{s.name} on {s.engine}: {headline(s)}",
        f"  run                seed {s.seed}, {s.robots} robots, {tasks}, "
        f"{s.faults}, {s.controller} controller"
        + (f", {s.planner} planner" if s.planner and s.planner != PAPER else ""),
        f"  tasks finished     {s.tasks_finished} / {s.tasks_published} published",
        f"  makespan           {makespan}; "
        f"throughput {_n(s.throughput, 2)} tasks/step over {s.steps} steps",
        f"  goals reached      {_na(s.goals)} ({model} task model): "
        f"{_n(s.goals_per_step, 2)} goals/step, {_n(s.goals_per_hour, 0)} goals/hour",
        f"  task waiting time  {steps(s.ave_task_waiting_time)}, publish -> pickup",
        f"  task finish time   {steps(s.ave_task_finish_time)}, publish -> delivered",
        f"  sector heat        max {_n(s.max_max_heat, 3)}, ave-max "
        f"{_n(s.ave_max_heat, 3)}, ave {_n(s.ave_ave_heat, 3)} robots/cell",
        f"  faults             {_n(s.ave_delay)} delayed, "
        f"{_n(s.ave_lost)} disconnected robots per step",
        f"  controller time    {_ms(s.ave_cal_time)} ms/step mean, {_ms(s.p95_cal_time)} ms p95; "
        f"the first {s.warmup_steps} steps (warm-up) {_ms(s.warmup_cal_time)} ms/step",
        f"  safety             {monitored}, {s.planner_errors} planner errors, "
        f"{s.deadlocks} deadlocked robots"
        + (
            ""
            if s.safety_stops is None
            else f"; {s.safety_stops} onboard stops (moves the robots' own "
            "collision avoidance held back)"
        ),
    ]
    if s.teleports is not None:  # a SUMO run (an earlier whsumo's `collisions` were SUMO's)
        sumo_collisions = s.collisions if s.sumo_collisions is None else s.sumo_collisions
        lines.append(
            f"  in SUMO            {sumo_collisions} collisions, {s.teleports} teleports, "
            f"{s.emergency_brakes} emergency brakes"
        )
    for e in s.planner_error_detail[:5]:
        other = f" (with robot {e['with']})" if "with" in e else ""
        other += f", task {e['task']}" if "task" in e else ""
        lines.append(
            f"    planner error at step {e['step']}: robot {e['robot']}, {e['what']}{other}, "
            f"cells {e['cells']}"
        )
    if s.deadlocks:
        lines.append(f"  deadlocked robots: {s.deadlocked_robots}")
        for d in s.deadlock_detail[:5]:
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


def _duration(seconds: float) -> str:
    """Simulated time as a person reads it: "42 s", "10 min 43 s", "2 h 05 min"."""
    whole = round(seconds)
    if whole < 60:
        return f"{seconds:.3g} s" if seconds < 10 else f"{whole} s"
    if whole < 3600:
        return f"{whole // 60} min {whole % 60:02d} s"
    return f"{whole // 3600} h {whole % 3600 // 60:02d} min"


def _na(value: int | None) -> str:
    return "n/a" if value is None else str(value)


def _ms(seconds: float | None) -> str:
    return "n/a" if seconds is None else f"{1000 * seconds:.1f}"
