"""What a sweep runs: its experiments, their points, and each run's seed, key and command line.

A `SweepSpec` names the scenario, the `whsumo run` options every run shares, and the experiments:
A (indices vs task frequency at one uncertainty level), B (indices vs uncertainty level at one
frequency) and grid (every frequency x every level). `plan_runs` expands it into `RunPoint`s, one
per (experiment, frequency, level, trial, variant). The variants are the paper's planner's
(heat-aware, and with `baseline` its shortest-path baseline) and, for every other planner of
`planners` (`whsumo run --planner`), that planner (variant "pibt"): a joint planner has no
heat-aware routing to switch off, so it is one variant of its own. A run's seed comes from
the root seed and the point's coordinates through a stable hash (never Python's `hash()`), so
a point can be rerun alone with its recorded `whsumo run` command. The heat-aware run
and its shortest-path baseline share a seed on purpose: same task stream, same fault draws, a
paired comparison, and so do the planners' runs of one point. A run's key is a hash of its
engine (with its planner, for a joint planner) and effective configuration, which names
its folder `runs/<key>/` and makes a sweep resumable.
"""

from __future__ import annotations

import hashlib
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from whsumo.config import (
    PLANNERS,
    RUN_KNOBS,
    Scenario,
    apply_overrides,
    option_dest,
    parse_scenario,
    resolve_scenario,
    seeded_config_keys,
    to_dict,
)
from whsumo.errors import InputError

PAPER = PLANNERS[0]  # the paper's planner (whsumo.plan.joint.PAPER)


def read_scenario(path: str | Path) -> Scenario:
    """The scenario a sweep runs (a scenario file, or a problem file of the field); the floor
    code is imported on first use, so `whsumo --help` stays light."""
    from whsumo.layout.mapimport import read_scenario as read

    return read(path)


EXPERIMENTS = ("A", "B", "grid")
KEEPABLE = ("trajectories",)
DEFAULT_FREQUENCIES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
DEFAULT_LEVELS = (1, 2, 3, 4, 5)
DEFAULT_TRIALS = 5
# The paper's fixed coordinate of each experiment: A at level 1, B at frequency 5.
PAPER_LEVEL = 1
PAPER_FREQUENCY = 5.0
VARIANTS = ("heat", "shortest")
# At most this many runs per sweep: checked before anything is planned (10^5 plan in seconds
# and record in ~100 MB; 10^6 would take gigabytes before the first run).
MAX_RUNS = 100_000

# `whsumo run` options in the order the recorded command line lists them (argparse dest, flag).
RUN_FLAGS = tuple((option_dest(k), k.option) for k in RUN_KNOBS if k.option)  # each has one
RUN_OPTIONS = tuple(dest for dest, _ in RUN_FLAGS)


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: scenario (file or shipped name, as typed), shared run options, experiments.

    `options` holds `whsumo run` options by argparse name (robots, kh, no_rolling, ...);
    `options["frequency"]` is experiment B's frequency and `options["level"]` experiment A's
    level (the paper's 5 and 1 when absent). `seed` is the root seed (the scenario's if None).
    `keep` names what each run keeps beside its results ("trajectories": trajectory.npz and
    view.html); it does not change a run's key.
    """

    scenario: str = "paper"
    engine: str = "discrete"
    experiments: tuple[str, ...] = ("A", "B")
    frequencies: tuple[float, ...] = DEFAULT_FREQUENCIES
    levels: tuple[int, ...] = DEFAULT_LEVELS
    trials: int = DEFAULT_TRIALS
    seed: int | None = None
    baseline: bool = False
    options: dict[str, Any] = field(default_factory=dict)
    keep: tuple[str, ...] = ()  # what each run keeps beyond its results: "trajectories"
    planners: tuple[str, ...] = (PAPER,)  # the motion levels side by side (module doc)


@dataclass(frozen=True)
class RunPoint:
    """One run of a sweep: its coordinates, seed, key, effective config and command line."""

    experiment: str
    frequency: float
    level: int
    trial: int
    variant: str
    seed: int
    key: str
    engine: str
    config: dict[str, Any]
    command: str
    planner: str = PAPER

    @property
    def label(self) -> str:
        """A short human name, e.g. A-f5-l1-t2-heat (also what WHSUMO_SWEEP_FAIL matches)."""
        return f"{self.experiment}-f{self.frequency:g}-l{self.level}-t{self.trial}-{self.variant}"

    def as_dict(self) -> dict[str, Any]:
        """Plain data for point.json and sweep.json."""
        return {
            "experiment": self.experiment,
            "frequency": self.frequency,
            "level": self.level,
            "trial": self.trial,
            "variant": self.variant,
            "seed": self.seed,
            "key": self.key,
            "label": self.label,
            "engine": self.engine,
            "command": self.command,
            **({"planner": self.planner} if self.planner != PAPER else {}),
        }


def run_seed(root: int, experiment: str, frequency: float, level: int, trial: int) -> int:
    """The seed of one point: a stable hash (BLAKE2b, never Python's `hash()`) of the root seed
    and the point's coordinates, 63 bits (a scenario seed's range): 10^5 trials share no seed
    (32 bits made two pairs collide) and cost microseconds."""
    text = f"{int(root)}|{experiment}|{float(frequency)!r}|{int(level)}|{int(trial)}".encode()
    return int.from_bytes(hashlib.blake2b(text, digest_size=8).digest(), "big") >> 1


def run_command(
    scenario_arg: str, engine: str, options: dict[str, Any], out_dir: Path, planner: str = PAPER
) -> str:
    """The `whsumo run` command line that reproduces one run of the sweep."""
    rest = {k: v for k, v in options.items() if k != "seed"}
    head = _command_head(scenario_arg, engine, rest, planner)
    return _command(head, options.get("seed"), str(out_dir))


def _command_head(
    scenario_arg: str, engine: str, options: dict[str, Any], planner: str = PAPER
) -> str:
    """The command line up to its seed (the last run option): shared by a point's trials."""
    words = ["whsumo", "run", scenario_arg, "--engine", engine]
    if planner != PAPER:
        words += ["--planner", planner]
    for dest, flag in RUN_FLAGS:
        value = options.get(dest)
        if value is None or value is False:
            continue
        if value is True:
            words.append(flag)
        else:
            words += [flag, repr(float(value)) if isinstance(value, float) else str(value)]
    return shlex.join(words)


def _command(head: str, seed: int | None, out_dir: str) -> str:
    seed_words = "" if seed is None else f" --seed {int(seed)}"
    return f"{head}{seed_words} --out {shlex.quote(out_dir)} --quiet"


def scenario_argument(scenario: str) -> tuple[str, Path]:
    """(what the recorded commands say, the file to load): a shipped name stays a name, a file
    path becomes absolute so the command works from any folder."""
    path = resolve_scenario(scenario)
    if path != Path(scenario):
        return scenario, path
    return str(path.resolve()), path


def plan_runs(spec: SweepSpec, out_dir: str | Path) -> list[RunPoint]:
    """Every run of `spec`, in report order (experiment, variant, frequency, level, trial).

    Raises `InputError` for a bad list, experiment or override before anything runs.
    """
    _check_spec(spec)
    scenario_arg, path = scenario_argument(spec.scenario)
    base = read_scenario(path)
    root = base.seed if spec.seed is None else spec.seed
    runs_dir = Path(out_dir).resolve() / "runs"
    shared = {k: v for k, v in spec.options.items() if k in RUN_OPTIONS and v is not None}
    fixed_level = shared.pop("level", PAPER_LEVEL)
    fixed_frequency = float(shared.pop("frequency", PAPER_FREQUENCY))
    shared.pop("seed", None)
    if base.tasks.fixed:
        _check_fixed_tasks(spec, base)
        fixed_frequency = base.tasks.frequency  # a coordinate only: the list sets the times
    if any(p != PAPER for p in spec.planners):
        _check_joint_floor(base, [p for p in spec.planners if p != PAPER][0], spec.engine)
    arms = _arms(spec)
    points: list[RunPoint] = []
    for experiment in spec.experiments:
        coordinates = _coordinates(experiment, spec, fixed_level, fixed_frequency)
        for variant, planner in arms:
            engine_key = spec.engine if planner == PAPER else f"{spec.engine}/{planner}"
            for frequency, level in coordinates:
                point_options = dict(shared, level=int(level))
                if not base.tasks.fixed:
                    point_options["frequency"] = float(frequency)
                if variant == "shortest":
                    point_options.update(kh=0.0, kl=0.0)
                # Trials differ only in the seed: validate and encode the point once.
                point_config = to_dict(apply_overrides(base, point_options))
                head = _command_head(scenario_arg, spec.engine, point_options, planner)
                trials = range(1, spec.trials + 1)
                seeds = [run_seed(root, experiment, frequency, level, t) for t in trials]
                keys = seeded_config_keys(engine_key, point_config, seeds)
                for trial, seed, key in zip(trials, seeds, keys, strict=True):
                    config = {**point_config, "seed": seed}
                    command = _command(head, seed, f"{runs_dir}/{key}")
                    points.append(
                        RunPoint(
                            experiment,
                            float(frequency),
                            int(level),
                            trial,
                            variant,
                            seed,
                            key,
                            spec.engine,
                            config,
                            command,
                            planner,
                        )
                    )
    return points


def _arms(spec: SweepSpec) -> list[tuple[str, str]]:
    """(variant, planner) of every run of a point: the paper's planner heat-aware (and its
    shortest-path baseline), then each other planner as a variant of its own."""
    arms: list[tuple[str, str]] = []
    for planner in spec.planners:
        if planner == PAPER:
            arms += [(v, PAPER) for v in (VARIANTS if spec.baseline else VARIANTS[:1])]
        else:
            arms.append((planner, planner))
    return arms


def _check_joint_floor(base: Scenario, planner: str, engine: str) -> None:
    """A joint planner's floor must let every cell reach every other: refused before any
    run is planned."""
    from whsumo.layout import build_layout
    from whsumo.plan.joint import check_joint_floor

    check_joint_floor(build_layout(base), base, planner, engine)


def default_experiments(scenario: str) -> tuple[str, ...]:
    """The experiments a sweep of `scenario` runs unless told: the paper's two (A, B), or B
    alone for a scenario with a fixed task list (e.g. lab) or a task model of the field."""
    base = read_scenario(scenario_argument(scenario)[1])
    # no task frequency to vary: a fixed task list (the lab), or the field's task models
    return ("B",) if base.tasks.fixed or base.tasks.model != "paper" else ("A", "B")


def run_count(spec: SweepSpec) -> int:
    """How many runs `spec` plans (points x trials x variants), counted before any is built."""
    points = 0
    for experiment in spec.experiments:
        if experiment == "A":
            points += len(spec.frequencies)
        elif experiment == "B":
            points += len(spec.levels)
        else:
            points += len(spec.frequencies) * len(spec.levels)
    return points * spec.trials * len(_arms(spec))


def root_seed(spec: SweepSpec) -> int:
    """The root seed: the spec's, else the scenario file's."""
    if spec.seed is not None:
        return spec.seed
    return read_scenario(scenario_argument(spec.scenario)[1]).seed


def first_scenario(points: list[RunPoint]) -> Scenario:
    """The scenario of the first point (its floor is every point's floor)."""
    return parse_scenario(points[0].config, source="--override")


def _check_fixed_tasks(spec: SweepSpec, base: Scenario) -> None:
    """A scenario with a fixed task list has no task frequency to vary or set."""
    if "frequency" in spec.options:
        raise InputError(
            "--frequency",
            "tasks.frequency",
            f"does not apply: {base.source} has "
            f"a fixed task list (tasks.fixed, {len(base.tasks.fixed)} tasks)",
        )
    varying = [e for e in spec.experiments if e in ("A", "grid")]
    if varying:
        raise InputError(
            "--experiments",
            "",
            f"experiment {varying[0]} varies the task "
            f"frequency, but {base.source} has a fixed task list (tasks.fixed): "
            "only experiment B (uncertainty levels) applies (--experiments B)",
        )


def _coordinates(
    experiment: str, spec: SweepSpec, level: int, frequency: float
) -> list[tuple[float, int]]:
    if experiment == "A":
        return [(f, level) for f in spec.frequencies]
    if experiment == "B":
        return [(frequency, lv) for lv in spec.levels]
    return [(f, lv) for f in spec.frequencies for lv in spec.levels]


def _check_spec(spec: SweepSpec) -> None:
    for name in spec.experiments:
        if name not in EXPERIMENTS:
            raise InputError(
                "--experiments",
                "",
                f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})",
            )
    if not spec.experiments:
        raise InputError("--experiments", "", "names no experiment")
    if len(set(spec.experiments)) != len(spec.experiments):
        raise InputError("--experiments", "", "lists an experiment twice")
    if not spec.frequencies or any(not f > 0 for f in spec.frequencies):
        raise InputError("--frequencies", "", f"must be numbers > 0, got {list(spec.frequencies)}")
    if len(set(spec.frequencies)) != len(spec.frequencies):
        raise InputError("--frequencies", "", "lists a frequency twice")
    if not spec.levels or any(lv not in range(0, 6) for lv in spec.levels):
        raise InputError("--levels", "", f"must be levels 0-5, got {list(spec.levels)}")
    if len(set(spec.levels)) != len(spec.levels):
        raise InputError("--levels", "", "lists a level twice")
    if spec.trials < 1:
        raise InputError("--trials", "", f"must be >= 1, got {spec.trials}")
    _check_planners(spec.planners)
    _check_size(spec)
    for item in spec.keep:
        if item not in KEEPABLE:
            raise InputError("--keep", "", f"unknown {item!r} (known: {', '.join(KEEPABLE)})")


def _check_planners(planners: tuple[str, ...]) -> None:
    if not planners:
        raise InputError("--planners", "", "names no planner")
    for planner in planners:
        if planner not in PLANNERS:
            raise InputError(
                "--planners", "", f"unknown planner {planner!r} (known: {', '.join(PLANNERS)})"
            )
    if len(set(planners)) != len(planners):
        raise InputError("--planners", "", "lists a planner twice")


def _check_size(spec: SweepSpec) -> None:
    """Refuse a sweep too big to plan before a single run is built."""
    runs = run_count(spec)
    if runs > MAX_RUNS:
        raise InputError(
            "--trials",
            "",
            f"{spec.trials:,} trials make {runs:,} runs; a sweep holds at most {MAX_RUNS:,} "
            "(split it into sweeps with fewer trials, frequencies or levels)",
        )
