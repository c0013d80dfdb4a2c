"""The Python API the CLI wraps: load a scenario, export it to SUMO, run it.

`run(scenario, engine=..., ...)` composes a run: the floor, one world (`LockstepWorld`, or
`SumoWorld` over a fresh SUMO export), one controller (the paper's `HierarchicalController`
with the default or the caller's policies, or the SUMO-routing baseline), the fault models on
their own seeded streams, and the loop's observers (the metrics recorder, a progress callback).
It returns a `RunResult` whose `summary`, `tasks` and `steps` are what the run folder's
summary.json, tasks.csv and steps.csv hold.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import platform
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from whsumo._version import __version__
from whsumo.atomic import WRITE_ERRNOS, check_target, replace_dir, work_dir, write_atomic
from whsumo.config import (
    CONTROLLERS,
    ENGINES,
    SNAPSHOT_SIZE,
    MapLayoutConfig,
    Scenario,
    load_scenario,
    random_streams,
    to_dict,
)
from whsumo.engine.books import WarehouseSystem
from whsumo.engine.collector_policy import quiet_collector
from whsumo.engine.faults import FaultInjector, fault_injector
from whsumo.engine.lockstep import LockstepWorld
from whsumo.engine.loop import FINISHED, STALL, Loop, Observer, StepInfo
from whsumo.engine.move_check import KEEP
from whsumo.engine.sumo_twoway import TwoWaySumoWorld
from whsumo.engine.sumo_world import SumoWorld
from whsumo.errors import InputError, SimError
from whsumo.layout import build_layout, validate_layout
from whsumo.layout.endpoints import cell_label, start_cells
from whsumo.layout.floor import Layout
from whsumo.layout.lorr import read_task_file
from whsumo.metrics.collector import RunRecorder, TrajectoryObserver
from whsumo.metrics.records import (
    RUN_MARKER,
    StepRecord,
    is_run_dir,
    summarise,
    task_rows,
    write_run,
)
from whsumo.metrics.runfiles import InputFile, Summary, read_summary, sha256_file
from whsumo.metrics.trajectory import TRAJECTORY_FILE
from whsumo.metrics.tripinfo import write_tripinfo
from whsumo.net import export_scenario
from whsumo.net.export import MANIFEST_FILE, is_export_dir
from whsumo.net.outputs import (
    TRIPINFO_FILE,
    as_arguments,
    output_options,
    sumo_options,
    write_output_additional,
)
from whsumo.net.twoway_export import is_two_way
from whsumo.plan.allocation import Allocator
from whsumo.plan.baseline import SumoRoutingController
from whsumo.plan.controller import HierarchicalController
from whsumo.plan.coordination import Coordinator
from whsumo.plan.joint import (
    JOINT_PLANNERS,
    PAPER,
    PLANNERS,
    JointController,
    JointPlanner,
    check_joint_floor,
    tie_stream,
)
from whsumo.plan.routing import Router
from whsumo.sim import (
    COMMANDS_FILE,
    CommandLog,
    SumoSim,
    TwoWaySim,
    fit_picture,
    read_commands,
    require_display,
)

__all__ = [
    "CONTROLLERS",
    "ENGINES",
    "PLANNERS",
    "ReplayResult",
    "RunResult",
    "Scenario",
    "Summary",
    "export",
    "load_scenario",
    "replay",
    "run",
    "simulation",
]

CUSTOM = "custom"  # the planner of a run given a joint planner object of the caller's
UNSAFE = "unsafe"  # every task finished, but with collisions (the independent monitor's or
# SUMO's), conflicts, emergency braking or planner errors (commands the world refused as
# illegal on the floor)
UNSAFE_COUNTS = (
    "conflicts",
    "collisions",
    "sumo_collisions",
    "teleports",
    "emergency_brakes",
    "planner_errors",
)
SUMO_DIR = "sumo"  # the run folder's SUMO files (the export, and SUMO's own outputs)
REPLAY_FILE = "replay.json"  # in SUMO_DIR: the run's steps and final robot positions
RUN_FOLDER = "a whsumo run (or holds a sumo/ folder that is not a whsumo export)"
# The copies a run folder keeps of the files its scenario read (summary.json's `inputs`).
INPUT_COPIES = {"map": "input-map", "tasks": "input-tasks"}

Progress = Callable[[int, dict[str, Any]], None]
Stage = Callable[[str], None]  # told what a run is doing before its first step


@dataclass
class RunResult:
    """A finished run: summary.json's content, tasks.csv's rows and steps.csv's records."""

    summary: Summary
    tasks: list[dict[str, Any]]
    steps: list[StepRecord]
    kept: tuple[str, ...] = ()  # files of the user's that a rerun carried into its folder


def export(scenario: Scenario, out_dir: str | Path):
    """Write the self-contained SUMO scenario of `scenario` into `out_dir` (see whsumo.net)."""
    return export_scenario(scenario, Path(out_dir))


@dataclass
class Simulation:
    """A run being stepped: its loop (controller, world, observers), floor and recorder."""

    loop: Loop
    layout: Layout
    recorder: RunRecorder

    @property
    def controller(self):
        return self.loop.controller

    @property
    def world(self):
        return self.loop.world

    @property
    def books(self) -> WarehouseSystem:
        """The warehouse system's books: tasks, goals, deadlock, the run's end."""
        return self.loop.books

    def step(self):
        """One control step (see `whsumo.engine.loop.Loop.step`)."""
        return self.loop.step()


@contextmanager
def simulation(
    scenario: Scenario,
    engine: str = "sumo",
    *,
    controller: str = "whsumo",
    planner: str = PAPER,
    allocator: Allocator | None = None,
    router: Router | None = None,
    coordinator: Coordinator | None = None,
    joint_planner: JointPlanner | None = None,
    gui: bool = False,
    sumo_output: bool = False,
    sumo_option: Sequence[str] = (),
    observers: tuple = (),
    faults: FaultInjector | None = None,
    layout: Layout | None = None,
    out_dir: str | Path | None = None,
    planner_workers: int = 1,
    stage: Stage | None = None,
) -> Iterator[Simulation]:
    """A run ready to step: the loop over one controller and one world (see `run`), with a
    `RunRecorder` among its observers; SUMO, if any, is open inside the `with` block and
    closed on every way out of it. `faults` replaces the fault models the scenario's
    `[uncertainty]` selects (e.g. a scripted one, in tests); `layout` is the scenario's floor
    when the caller has built and validated it already; `planner_workers` processes plan the
    sectors of a step side by side (the same plans, sooner where there are cores);
    `sumo_option` are "KEY=VALUE" options for sumo (see `run`); `stage(text)` is told what is
    being set up (the floor, the SUMO export, SUMO's start, the controller); `planner` is
    the motion level (see `run`)."""
    _check_choices(engine, controller, allocator, router, coordinator, gui, sumo_output)
    planner = _planner_name(planner, joint_planner)
    _check_planner(planner, controller, router, coordinator, planner_workers)
    passed = _check_sumo_options(engine, sumo_option)
    _check_planner_workers(planner_workers, scenario, controller, coordinator)
    stage = stage or _no_stage
    if layout is None:
        stage("building the floor")
        layout = build_layout(scenario)
        validate_layout(layout, scenario)
    if planner != PAPER:
        check_joint_floor(layout, scenario, planner, engine)
    _check_execute(layout, scenario, engine)
    streams = random_streams(scenario.seed)
    robots = scenario.fleet.robots
    # Where the robots start is decided here, for the world alone: the books and the
    # controller learn it from the world's first report.
    starts = start_cells(layout, scenario)
    with ExitStack() as stack:
        if faults is None:
            faults = fault_injector(scenario.uncertainty, robots, streams.delays, streams.links)
        world: LockstepWorld | SumoWorld | TwoWaySumoWorld
        if engine == "discrete":
            world = LockstepWorld(layout, starts, scenario.planner.k, faults)
        else:
            sim = _open_sumo(scenario, layout, out_dir, sumo_output, passed, gui, stack, stage)
            if isinstance(sim, TwoWaySim):
                world = TwoWaySumoWorld(scenario, layout, starts, sim, faults)
            else:
                world = SumoWorld(scenario, layout, starts, sim, faults)
        stage("setting up the controller")
        brain: SumoRoutingController | HierarchicalController | JointController
        if controller == "sumo":
            brain = SumoRoutingController(scenario, layout, allocator=allocator)
        elif planner != PAPER:
            joint = joint_planner or JOINT_PLANNERS[planner](scenario, tie_stream(scenario.seed))
            brain = JointController(
                scenario, layout, joint, allocator=allocator, rotations=engine != "sumo"
            )
        else:
            brain = HierarchicalController(
                scenario,
                layout,
                allocator=allocator,
                router=router,
                coordinator=coordinator,
                reanchor_plans=engine == "sumo",
                planner_workers=planner_workers,
            )
        stack.callback(brain.close)
        recorder = RunRecorder(len(layout.sectors))
        books = WarehouseSystem(scenario, layout, streams.tasks)
        loop = Loop(brain, world, books, [recorder, *observers], max_steps=scenario.sim.max_steps)
        stack.enter_context(quiet_collector())  # everything long-lived exists now
        yield Simulation(loop, layout, recorder)


def run(
    scenario: Scenario,
    engine: str = "sumo",
    *,
    controller: str = "whsumo",
    planner: str = PAPER,
    allocator: Allocator | None = None,
    router: Router | None = None,
    coordinator: Coordinator | None = None,
    joint_planner: JointPlanner | None = None,
    seed: int | None = None,
    gui: bool = False,
    sumo_output: bool = False,
    sumo_option: Sequence[str] = (),
    progress: Progress | None = None,
    out_dir: str | Path | None = None,
    trajectory: bool = True,
    planner_workers: int = 1,
    stage: Stage | None = None,
) -> RunResult:
    """Run `scenario` on `engine` ("sumo" or "discrete"); write the run folder if `out_dir`.

    `controller` is "whsumo" (the paper's, whose `allocator`, `router` and `coordinator`
    policies may be replaced by any object implementing the protocols of
    `whsumo.plan.policies`) or "sumo" (the SUMO-routing baseline, SUMO engine only). `seed`
    replaces the scenario's root seed. `gui` watches the run in sumo-gui (needs a display),
    `sumo_output` keeps SUMO's own outputs in the run folder's sumo/ (FCD, edgeData and
    laneData, collisions, summary, statistics, and a tripinfo per leg: see docs/sumo-outputs.md);
    `sumo_option` are "KEY=VALUE" options passed to sumo (refused where they would break the
    run).
    `progress(step, counts)` is called after every step, `stage(text)` before the first one
    with what is being done (building the floor, exporting to SUMO, starting SUMO, ...). With
    `out_dir`, the run folder also gets trajectory.npz (every robot at every step;
    `trajectory=False` skips it) and, for the SUMO engine, the commands SUMO was given (what
    `whsumo replay` re-drives SUMO with).
    `planner_workers` > 1 plans the sectors of each step in that many processes (the same
    decisions). `planner` is the motion level of whsumo's controller: "paper" (sector routing
    and per-sector CA*/CBS, the default) or a joint planner of the field's
    (`whsumo.plan.joint.JOINT_PLANNERS`: "pibt", "pibt-window"; two-way floors only) under the
    same task level; `joint_planner`, any object implementing `whsumo.plan.policies.
    JointPlanner`, is a joint planner of your own (summary.json's planner: "custom").
    """
    if seed is not None:
        scenario = scenario.with_overrides(seed=seed)
    planner = _planner_name(planner, joint_planner)
    _check_choices(engine, controller, allocator, router, coordinator, gui, sumo_output)
    _check_planner(planner, controller, router, coordinator, planner_workers)
    _check_planner_workers(planner_workers, scenario, controller, coordinator)
    _check_sumo_options(engine, sumo_option)
    target = None if out_dir is None else Path(out_dir).absolute()
    if target is not None:
        check_target(target, _is_our_run, RUN_FOLDER)
    stage = stage or _no_stage
    inputs = input_files(scenario)  # before the floor is read from its map
    stage("building and checking the floor")
    layout = build_layout(scenario)
    validate_layout(layout, scenario)
    if planner != PAPER:
        check_joint_floor(layout, scenario, planner, engine)
    _check_execute(layout, scenario, engine)
    # Everything is checked: the run is built beside its folder, which it replaces only
    # when all of it is written (a failed or killed run leaves the last result as it was).
    work = None if target is None else work_dir(target)
    try:
        result = _run_in(
            scenario,
            layout,
            inputs,
            progress,
            work,
            trajectory and work is not None,
            dict(
                engine=engine,
                controller=controller,
                planner=planner,
                joint_planner=joint_planner,
                allocator=allocator,
                router=router,
                coordinator=coordinator,
                gui=gui,
                sumo_output=sumo_output,
                sumo_option=sumo_option,
                planner_workers=planner_workers,
                stage=stage,
            ),
        )
        if work is not None and target is not None:  # both or neither
            kept = replace_dir(work, target, _is_our_run, RUN_FOLDER, keep=_users_file)
            result = dataclasses.replace(result, kept=tuple(kept))
    except BaseException as exc:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)
            full = isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS  # e.g. a full disk
            if full and isinstance(exc, OSError) and target is not None:
                earlier = "the earlier run there is kept" if target.exists() else "nothing written"
                raise InputError(
                    str(target), "", f"cannot write the run: {exc.strerror}; {earlier}"
                ) from None
        raise
    return result


def _run_in(
    scenario: Scenario,
    layout: Layout,
    inputs: dict[str, InputFile],
    progress: Progress | None,
    out_dir: Path | None,
    trajectory: bool,
    choices: dict[str, Any],
) -> RunResult:
    """`run`, into the folder `out_dir` (or none); `choices` are `simulation`'s options."""
    engine, controller = choices["engine"], choices["controller"]
    observers: list[Observer] = []
    if progress is not None:
        observers.append(_ProgressObserver(progress, _task_total(scenario)))
    recording = None
    if trajectory:
        robot_m = (scenario.robot.length_m, scenario.robot.width_m)
        recording = TrajectoryObserver(
            layout, scenario.fleet.robots, robot_m, scenario.sim.control_step_s
        )
        observers.append(recording)
    with simulation(
        scenario, observers=tuple(observers), layout=layout, out_dir=out_dir, **choices
    ) as sim:
        log = None
        if engine == "sumo" and out_dir is not None:  # kept for `whsumo replay`
            log = sim.world.sim.recording = CommandLog(out_dir / SUMO_DIR / COMMANDS_FILE)
        choices["stage"]("first control step")
        started = time.perf_counter()
        try:
            outcome = sim.loop.run()
        finally:
            if log is not None:
                log.close()
        wall = time.perf_counter() - started
        books, world = sim.books, sim.world
        if log is not None and out_dir is not None:  # a log is kept in out_dir
            _write_replay_check(out_dir / SUMO_DIR / REPLAY_FILE, sim.loop.step_index, world.states)
        trips = world.sim.trips if engine == "sumo" else None
        if trips is not None:
            trips.finish(world.sim.robot_ids)  # SUMO is still open: the legs still under way
        deadlock_detail = [
            {**books.describe(r, sim.loop.step_index), **world.describe(r)}
            for r in books.deadlocked[:10]
        ]
    recorder = sim.recorder
    safety = sim.loop.safety()  # after SUMO has closed: final counts
    unsafe = {k: v for k, v in safety.items() if k in UNSAFE_COUNTS and v}
    if outcome == FINISHED and unsafe:
        outcome = UNSAFE  # every task done, but not safely: never "finished"
    run_facts = {
        "engine": engine,
        "controller": controller,
        "planner": choices["planner"] if controller == "whsumo" else "",
        "task_model": scenario.tasks.model,
        "outcome": outcome,
        "safe": not unsafe,
        "ok": outcome == FINISHED,
        **({"stall_reason": _stall_reason(scenario)} if outcome == STALL else {}),
        **safety,
        "planner_error_detail": (world.planner_errors() + books.errors.first)[:KEEP],
        "deadlocks": len(books.deadlocked),
        "deadlocked_robots": books.deadlocked[:50],
        "deadlock_detail": deadlock_detail,
        "seed": scenario.seed,
        "robots": scenario.fleet.robots,
        "frequency": scenario.tasks.frequency,
        "faults": scenario.uncertainty.describe(),
        "fm": scenario.uncertainty.rates[0],
        "fc": scenario.uncertainty.rates[1],
        "tasks_total": books.count,
        "wall_time_s": wall,
        **({"sumo": world.diagnostics()} if engine == "sumo" else {}),
        "versions": _versions(),
        "config": to_dict(scenario),
        "inputs": inputs,
    }
    summary = summarise(recorder.steps, books.tasks, books.published, books.count, **run_facts)
    tasks = task_rows(
        books.tasks, [s.name for s in layout.stations], functools.partial(cell_label, layout)
    )
    if out_dir is not None and trips is not None:
        step_s = scenario.sim.control_step_s
        write_tripinfo(out_dir / SUMO_DIR / TRIPINFO_FILE, trips.trips, books.tasks, layout, step_s)
    if out_dir is not None:
        keep_inputs(inputs, out_dir)
        if recording is not None:
            recording.save(out_dir, books.tasks)
        write_run(out_dir, summary, tasks, recorder.steps, recorder.sector_heat(), recorder.faults)
    return RunResult(summary, tasks, recorder.steps)


def input_files(scenario: Scenario) -> dict[str, InputFile]:
    """The files `scenario` reads (its map, its task file), each with its SHA-256 and the name
    of the copy a run folder keeps (`INPUT_COPIES`)."""
    files = {}
    if isinstance(scenario.layout, MapLayoutConfig):
        path = Path(scenario.layout.map)
        try:
            digest = sha256_file(path)
        except OSError as exc:
            reason = f"cannot read map file: {exc.strerror or exc}"
            raise InputError(str(path), "", reason) from None
        files["map"] = InputFile(
            path=str(path), sha256=digest, copy=INPUT_COPIES["map"] + path.suffix
        )
    tasks = scenario.tasks
    if tasks.file:
        files["tasks"] = InputFile(
            path=tasks.file,
            sha256=tasks.sha256,
            copy=INPUT_COPIES["tasks"] + Path(tasks.file).suffix,
            count=len(tasks.fixed),
        )
    return files


def keep_inputs(inputs: dict[str, InputFile], run_dir: Path) -> None:
    """Copy every input file into the run folder, checking that the copy has the digest the
    run recorded (a file replaced while the run read it is not the run's input)."""
    for name, source in sorted(inputs.items()):
        copy = run_dir / source.copy
        try:
            shutil.copyfile(source.path, copy)
        except OSError as exc:
            raise InputError(source.path, "", f"cannot copy the {name} file: {exc}") from None
        if sha256_file(copy) != source.sha256:
            raise InputError(source.path, "", f"the {name} file changed during the run")


# Every name whsumo writes in a run folder: the run's files (some only with some options: a
# rerun without them must not keep the old ones), the copies of its inputs, and what `whsumo
# view` and `whsumo report` made from the earlier run (they would show the old run). Every
# other entry is the user's and moves into the new folder.
WHSUMO_FILES = frozenset(
    {
        "summary.json",
        "tasks.csv",
        "steps.csv",
        "sector_heat.csv",
        "faults.csv",
        RUN_MARKER,
        TRAJECTORY_FILE,
        SUMO_DIR,
        "view.html",
        "report.md",
        "report.html",
    }
)


def _users_file(name: str) -> bool:
    """A run folder's entry that neither a run nor view/report wrote (nor a write cut short)."""
    figure = name.startswith("fig_") and name.endswith(".png")
    if any(name.startswith(f"{copy}.") for copy in INPUT_COPIES.values()):
        return False  # the earlier run's copy of its map or task file
    leftover = name.startswith(".") and name.endswith(".tmp")
    return name not in WHSUMO_FILES and not figure and not leftover


def _is_our_run(folder: Path) -> bool:
    """A whsumo run folder, whose sumo/ (if any) is whsumo's export: ours to replace."""
    sumo = folder / SUMO_DIR
    return is_run_dir(folder) and (not sumo.exists() or is_export_dir(sumo))


def _write_replay_check(path: Path, steps: int, states) -> None:
    """What a replay must end with: the run's steps and every robot's final lane and position."""
    n = len(states.lane)
    write_atomic(
        path,
        json.dumps(
            {
                "steps": steps,
                "lanes": [states.lane_id(r) for r in range(n)],
                "pos": [round(float(p), 6) for p in states.pos],
            }
        )
        + "\n",
    )


@dataclass(frozen=True)
class ReplayResult:
    """A replay: how many steps, and how many robots ended where the run left it; for a
    snapshot, the picture (the replay stops once it is taken: robots are not checked)."""

    steps: int
    robots: int
    same: int
    seconds: float
    snapshot: Path | None = None

    @property
    def identical(self) -> bool:
        return self.same == self.robots


MIN_SPEED = 0.01  # simulated seconds per wall second: a 1 s control step every 100 s
ReplayProgress = Callable[[int, int], None]


def replay(
    run_dir: str | Path,
    *,
    gui: bool = False,
    from_step: int | None = None,
    speed: float | None = None,
    snapshot: str | Path | None = None,
    snapshot_size: tuple[int, int] | None = None,
    progress: ReplayProgress | None = None,
) -> ReplayResult:
    """Drive SUMO through a finished SUMO run again, from the commands it gave (the run
    folder's sumo/), and check that every robot ends where the run left it.

    With `gui`, in sumo-gui: steps before `from_step` go by as fast as SUMO can, the rest at
    `speed` simulated seconds per wall second (as fast as it can when None); `snapshot` saves
    the view at `from_step` as a PNG of `snapshot_size` (width, height) pixels and ends the
    replay there. `progress(step, steps)` is called after every step.
    """
    run_dir = Path(run_dir)
    sumo_dir, log, expected = _replay_inputs(run_dir, gui, from_step, speed, snapshot)
    size = _snapshot_size(snapshot_size, snapshot)
    start_at = from_step or 0
    steps = start_at + 1 if snapshot is not None else expected["steps"]
    started = time.perf_counter()
    session = TwoWaySim if _export_floor(sumo_dir) == "two-way" else SumoSim
    with (
        tempfile.TemporaryDirectory() as tmp,
        session(
            sumo_dir,
            gui=gui,
            log_file=Path(tmp) / "replay-messages.log",
            window=size if gui else None,
        ) as sim,
    ):
        tick = None if speed is None else sim.control_step_s / speed  # wall s per step
        next_at: float | None = None

        def watch(step: int) -> None:
            """Before each step: progress so far, the snapshot, and from `from_step` on, the
            pace (sumo-gui draws every step as it comes)."""
            nonlocal next_at
            if progress is not None and step > 0:
                progress(step, steps)
            if step == start_at and snapshot is not None:
                sim.screenshot(snapshot)
            if tick is not None and step >= start_at:
                now = time.perf_counter()
                if next_at is not None and next_at > now:
                    time.sleep(next_at - now)
                next_at = max(now, next_at or now) + tick

        try:
            sim.replay(read_commands(log), steps, watch, reads=True)
        except (OSError, EOFError, ValueError) as exc:  # gzip, JSON: a damaged command log
            raise InputError(str(log), "", f"cannot be read: {exc}") from None
        if progress is not None:
            progress(steps, steps)
        final = sim.read_states()
        lanes = [final.lane_id(r) for r in range(len(final.lane))]
    seconds = time.perf_counter() - started
    if snapshot is not None:
        picture = Path(snapshot)
        if not picture.is_file():
            raise SimError(f"sumo-gui saved no picture at {picture}")
        fit_picture(picture, size)
        return ReplayResult(steps, len(lanes), 0, seconds, snapshot=picture)
    same = sum(
        1
        for r, lane in enumerate(lanes)
        if lane == expected["lanes"][r] and abs(float(final.pos[r]) - expected["pos"][r]) < 1e-3
    )
    return ReplayResult(steps, len(lanes), same, seconds)


def _export_floor(sumo_dir: Path) -> str:
    """The floor kind of an export ("one-way" in a manifest written before two-way floors)."""
    try:
        manifest = json.loads((sumo_dir / MANIFEST_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "one-way"  # `_replay_inputs` has checked the folder; SumoSim names what is wrong
    return str(manifest.get("floor", "one-way")) if isinstance(manifest, dict) else "one-way"


def _snapshot_size(size: tuple[int, int] | None, snapshot) -> tuple[int, int]:
    """The picture's size, checked: from 200 x 150 to 8000 x 8000 pixels."""
    if size is None:
        return SNAPSHOT_SIZE
    if snapshot is None:
        raise InputError("--snapshot-size", "", "is the size of the --snapshot picture")
    width, height = size
    if not (200 <= width <= 8000 and 150 <= height <= 8000):
        raise InputError(
            "--snapshot-size", "", f"must be 200x150 to 8000x8000 pixels, got {width}x{height}"
        )
    return width, height


def _replay_inputs(
    run_dir: Path, gui: bool, from_step: int | None, speed: float | None, snapshot
) -> tuple[Path, Path, dict[str, Any]]:
    """(the run's SUMO folder, its command log, its replay check), every option checked."""
    sumo_dir = run_dir / SUMO_DIR
    summary_path = run_dir / "summary.json"
    if not summary_path.is_file():
        raise InputError(str(run_dir), "", "is not a finished whsumo run (no summary.json)")
    summary = read_summary(summary_path)
    if summary.engine != "sumo":
        raise InputError(
            str(run_dir),
            "engine",
            f"is a {summary.engine} run: only SUMO "
            "runs have SUMO commands to replay; watch it with whsumo view",
        )
    log, check = sumo_dir / COMMANDS_FILE, sumo_dir / REPLAY_FILE
    if not log.is_file() or not check.is_file():
        raise InputError(
            str(run_dir),
            "",
            f"has no {SUMO_DIR}/{COMMANDS_FILE} (a run made by "
            "an earlier whsumo, or without a run folder): run it again",
        )
    for option, value in (("--from", from_step), ("--speed", speed), ("--snapshot", snapshot)):
        if value is not None and not gui:
            raise InputError(option, "", "is for watching in sumo-gui (--gui)")
    if speed is not None and not (math.isfinite(speed) and speed >= MIN_SPEED):
        raise InputError(
            "--speed",
            "",
            f"must be at least {MIN_SPEED:g} simulated seconds per wall second (finite), "
            f"got {speed}",
        )
    if snapshot is not None:
        _check_picture_target(Path(snapshot))
    if gui:
        require_display()
    expected = _replay_check(check, summary.robots)
    steps = expected["steps"]
    if from_step is not None and not 0 <= from_step < max(steps, 1):
        raise InputError("--from", "", f"must be a step of the run, 0 to {steps - 1}")
    return sumo_dir, log, expected


def _check_picture_target(path: Path) -> None:
    """A PNG in a folder that exists and can be written to."""
    if path.suffix.lower() != ".png":
        raise InputError("--snapshot", "", f"must be a .png file, got {path.name!r}")
    folder = path.absolute().parent
    if not folder.is_dir():
        raise InputError("--snapshot", "", f"{folder} is not a folder")
    if not os.access(folder, os.W_OK):
        raise InputError("--snapshot", "", f"{folder} cannot be written to")


def _replay_check(path: Path, robots) -> dict[str, Any]:
    """replay.json: the run's steps and every robot's final lane and position, one per robot
    of the run (`robots`, from its summary)."""
    try:
        data = json.loads(path.read_text())
        data["steps"] = int(data["steps"])
        if len(data["lanes"]) != len(data["pos"]):
            raise ValueError("lanes and positions differ in length")
        if robots is not None and len(data["lanes"]) != int(robots):
            raise ValueError(f"it lists {len(data['lanes'])} robots, the run has {robots}")
        data["pos"] = [float(p) for p in data["pos"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(str(path), "", f"is damaged: {exc}") from None
    return data


def _stall_reason(scenario: Scenario) -> str:
    steps = scenario.planner.deadlock_steps
    reason = f"the whole fleet was disconnected in 90 % or more of the last {steps} steps"
    uncertainty = scenario.uncertainty
    if uncertainty.link_model == "paper":
        fc = uncertainty.rates[1]
        reason += (
            f": the paper's link model takes one link per step and gives each back with "
            f"f_c = {fc:g}, so about {1 / fc:.0f} robots are disconnected whatever the fleet "
            f"size, and this fleet has {scenario.fleet.robots}; for small fleets use "
            '[uncertainty] link_model = "per_robot"'
        )
    return reason


def _check_planner_workers(workers: int, scenario: Scenario, controller: str, coordinator) -> None:
    if workers < 1:
        raise InputError("--planner-workers", "", f"must be at least 1, got {workers}")
    if workers > 1 and (
        controller == "sumo" or not scenario.planner.rolling or coordinator is not None
    ):
        raise InputError(
            "--planner-workers",
            "",
            "parallel planning is the rolling coordinator's: it does not apply with "
            "--no-rolling, --controller sumo or a coordinator of your own",
        )


def _planner_name(planner: str, joint_planner: JointPlanner | None) -> str:
    """The run's planner: `planner`, or "custom" for a joint planner object of the caller's."""
    if joint_planner is None:
        if planner == CUSTOM:
            raise InputError("--planner", "", "'custom' names a joint_planner object: pass one")
        return planner
    if planner not in (PAPER, CUSTOM):
        raise InputError(
            "--planner", "", f"give either planner {planner!r} or a joint_planner, not both"
        )
    return CUSTOM


def _check_planner(
    planner: str, controller: str, router, coordinator, planner_workers: int
) -> None:
    if planner not in (*PLANNERS, CUSTOM):
        raise InputError(
            "--planner", "", f"unknown planner {planner!r} (available: {', '.join(PLANNERS)})"
        )
    if planner == PAPER:
        return
    if controller != "whsumo":
        raise InputError("--planner", "", f"{planner!r} is a planner of whsumo's controller")
    if router is not None or coordinator is not None:
        raise InputError(
            "--planner",
            "",
            f"{planner!r} plans every robot jointly: it has no router or coordinator to replace",
        )
    if planner_workers > 1:
        raise InputError(
            "--planner-workers", "", f"plans sectors in parallel: {planner!r} has no sectors"
        )


def _check_choices(
    engine: str, controller: str, allocator, router, coordinator, gui: bool, sumo_output: bool
) -> None:
    if engine not in ENGINES:
        raise InputError(
            "--engine", "engine", f"unknown engine {engine!r} (available: {', '.join(ENGINES)})"
        )
    if controller not in CONTROLLERS:
        raise InputError(
            "--controller",
            "controller",
            f"unknown controller {controller!r} (available: {', '.join(CONTROLLERS)})",
        )
    if engine == "discrete" and controller != "whsumo":
        raise InputError(
            "--controller",
            "controller",
            "the discrete engine has only whsumo's "
            "controller; --controller sumo needs --engine sumo",
        )
    if engine == "discrete" and (gui or sumo_output):
        raise InputError("--engine", "engine", "--gui and --sumo-output need --engine sumo")
    if controller == "sumo" and (router is not None or coordinator is not None):
        raise InputError(
            "--controller",
            "controller",
            "the SUMO-routing baseline has no "
            "router or coordinator to replace (SUMO routes its robots)",
        )
    if gui:
        require_display()


def _check_execute(layout: Layout, scenario: Scenario, engine: str) -> None:
    """Refuse `sim.execute` where no world acts on it: SUMO on a two-way floor keeps its own
    grant rule (the lock-step world always carries plans out through the executor)."""
    if engine == "sumo" and scenario.sim.execute and is_two_way(layout):
        raise InputError(
            scenario.source,
            "sim.execute",
            f"{scenario.name!r} is a two-way floor, whose SUMO world does not run through the "
            "executor; leave it out (it applies to one-way lane floors)",
        )


def _check_sumo_options(engine: str, pairs: Sequence[str]) -> dict[str, str]:
    """The user's sumo options, checked (see `whsumo.net.outputs.sumo_options`)."""
    if pairs and engine != "sumo":
        raise InputError("--sumo-option", "engine", "needs --engine sumo")
    return sumo_options(pairs)


def _open_sumo(
    scenario: Scenario,
    layout,
    out_dir: str | Path | None,
    sumo_output: bool,
    passed: dict[str, str],
    gui: bool,
    stack: ExitStack,
    stage: Stage,
) -> SumoSim:
    """Export the scenario (into the run folder, or a temporary one) and open SUMO on it, with
    SUMO's outputs if `sumo_output` and the user's options `passed` (which win over whsumo's
    output settings: the checks refused those that would break the run); `stack` closes SUMO
    and removes temporary files on every exit path."""
    if out_dir is None:
        export_dir = Path(stack.enter_context(tempfile.TemporaryDirectory())) / SUMO_DIR
    else:
        export_dir = Path(out_dir) / SUMO_DIR
    stage("exporting the SUMO network")
    export = export_scenario(scenario, export_dir, layout=layout)
    options: dict[str, str] = {}
    if sumo_output:
        write_output_additional(export_dir, scenario.sim.output_interval_s)
        options = output_options(export.sumocfg, scenario.sim.control_step_s)
    options |= passed
    stage("starting SUMO")
    session = TwoWaySim if is_two_way(layout) else SumoSim
    sim = session(export_dir, extra_args=as_arguments(options), gui=gui, trips=sumo_output)
    return stack.enter_context(sim)


def _no_stage(text: str) -> None:
    """Nobody is told what a run is setting up."""


def _task_total(scenario: Scenario) -> int | None:
    """How many tasks a run publishes, for its progress: an errand file's count, none for
    kiva goals (they have no end), else `tasks.count`."""
    tasks = scenario.tasks
    if tasks.model == "kiva":
        return None
    if tasks.model == "errands" and tasks.file:
        return len(read_task_file(tasks.file))
    return tasks.count


class _ProgressObserver:
    """Calls `progress(step, counts)` after every step (the CLI's progress bar)."""

    def __init__(self, progress: Progress, total: int | None) -> None:
        self.progress = progress
        self.total = total

    def on_step(self, info: StepInfo) -> None:
        status = info.status
        live = {
            "finished": status.tasks_finished,
            "total": self.total,
            "waiting": status.tasks_waiting,
            "lost": status.lost,
            **info.safety,
        }
        self.progress(status.step, live)


def _versions() -> dict[str, str]:
    """whsumo, Python and SUMO versions: what a result needs to be reproduced."""
    versions = {"whsumo": __version__, "python": platform.python_version()}
    for package in ("eclipse-sumo", "numpy", "networkx", "numba"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return versions
