"""Scenario files: TOML read with tomllib into frozen, validated dataclasses.

A scenario names the floor (layout generator and its parameters), the fleet, the task stream, the
planner's coefficients, the uncertainty level and the simulation timing. Every key is declared
once, here, as a field whose type carries its default, bounds, unit and meaning (`whsumo.knobs`);
pydantic validates the dataclasses against those declarations, the rules between keys follow
(`_cross_checked`), and the `whsumo run` flags, the JSON Schema, the docs' key table and the
`whsumo import` template are generated from the same declarations. Unknown keys, wrong types and
out-of-range values raise `InputError` naming the file, the dotted key and the reason. Loaded
configs are never mutated: overrides (from the CLI or a sweep) build a new one with
`with_overrides`.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import io
import json
import math
import re
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BeforeValidator,
    ConfigDict,
    Discriminator,
    StrictBool,
    StrictFloat,
    StrictInt,
    Tag,
    TypeAdapter,
    ValidationError,
)
from pydantic.json_schema import SkipJsonSchema

from whsumo.assets import asset_dir
from whsumo.errors import InputError
from whsumo.inputs import read_text_file, shown_path, whole_number
from whsumo.knobs import Knob, fail, input_error, knob, knobs

# The paper's uncertainty levels (f_m, f_c). The paper prints level 2's f_m as 0.05, which breaks
# its own sequence 0.01, ?, 0.02, 0.025, 0.03; we ship 0.015 (docs/design.md).
UNCERTAINTY_LEVELS: dict[int, tuple[float, float]] = {
    0: (0.0, 1.0),
    1: (0.01, 0.3),
    2: (0.015, 0.25),
    3: (0.02, 0.2),
    4: (0.025, 0.15),
    5: (0.03, 0.1),
}

STATION_KINDS = ("robot", "task", "working")
# What a number may ask for: bounds that keep every run inside what a machine can build and run
# (a 1e300 m cell or a billion robots is refused before any work starts).
# sumo-gui snapshots (`whsumo replay --snapshot`), in pixels: a robot is visible on any screen
SNAPSHOT_SIZE = (1600, 1000)
ENGINES = ("sumo", "discrete")  # what moves the robots: SUMO, or the lock-step world
CONTROLLERS = ("whsumo", "sumo")  # who commands them: whsumo's, or SUMO's own routing
# whsumo's motion level: the paper's, the field's PIBT, PIBT rolled out K steps ahead, or PIBT
# on a crisscross guidance
PLANNERS = ("paper", "pibt", "pibt-window", "pibt-guided")
MAX_STEPS = 10_000_000  # control steps: ~116 days of 1 s steps, far inside SUMO's clock
MAX_ROBOTS = 1_000_000
MAX_TASKS = 10_000_000
MAX_FLOOR_M = 10_000.0  # a side of a generated floor (10 km); its cells: whsumo.layout.limits
MAX_CELL_M = 100.0
MAX_WEIGHT = 1_000_000.0
MAX_BODY = 100.0  # metres, m/s, m/s^2 of a robot's body and drive
MAX_SECONDS = 86_400.0

# Every config table rejects unknown keys and non-finite numbers.
_TABLE = ConfigDict(extra="forbid", allow_inf_nan=False)


def _as_floor(value: Any) -> tuple[float, float]:
    """layout.floor_m: [width, height], both finite, > 0 and at most MAX_FLOOR_M."""
    if not isinstance(value, list | tuple):
        raise fail(f"must be a list, got {type(value).__name__}")
    if len(value) != 2 or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        raise fail("must be [width, height] in metres")
    if not all(math.isfinite(v) and 0 < v <= MAX_FLOOR_M for v in value):
        raise fail(
            f"width and height must be finite, > 0 and <= {MAX_FLOOR_M:g}, got {list(value)}"
        )
    return (float(value[0]), float(value[1]))


def _as_start(value: Any) -> str | tuple[str, ...]:
    """fleet.start: "spread", or distinct station names."""
    if isinstance(value, list | tuple):
        if not all(isinstance(s, str) for s in value) or len(set(value)) != len(value):
            raise fail("must be distinct station names")
        return tuple(value)
    if value != "spread":
        got = repr(value) if isinstance(value, str) else type(value).__name__
        raise fail(f'must be "spread" or a list of robot station names, got {got}')
    return value


@dataclass(frozen=True)
class BlockSpec:
    """Station blocks of one kind: how many blocks, stations per block, optional area names."""

    __pydantic_config__ = _TABLE

    blocks: Annotated[StrictInt, knob("blocks of this kind", "blocks", ge=1, le=100_000)]
    block_size: Annotated[StrictInt, knob("stations per block", "stations", ge=1, le=1000)]
    areas: Annotated[
        tuple[str, ...],
        knob("area names, one per block (tasks may name an area)"),
    ] = ()


# The paper's station blocks: each kind's defaults when its table gives only some keys.
_ROBOT_BLOCKS = BlockSpec(84, 12)
_TASK_BLOCKS = BlockSpec(294, 12)
_WORKING_BLOCKS = BlockSpec(54, 8)


def _filled_from(default: BlockSpec) -> BeforeValidator:
    """A station-block table's missing keys taken from its kind's `default`."""

    def fill(value: Any) -> Any:
        if not isinstance(value, dict):
            return value
        return {"blocks": default.blocks, "block_size": default.block_size, **value}

    return BeforeValidator(fill)


@dataclass(frozen=True)
class LayoutConfig:
    """Parameters of the grid floor generator (see whsumo.layout.grid)."""

    __pydantic_config__ = _TABLE

    generator: Annotated[
        Literal["grid"], knob('the floor\'s source: "grid" (generated) or "map" (a map file)')
    ] = "grid"
    floor_m: Annotated[
        tuple[float, float],
        BeforeValidator(_as_floor),
        knob("[width, height] of the floor, each > 0 and <= 10000", "m"),
    ] = (160.0, 100.0)
    cell_m: Annotated[
        StrictFloat, knob("size of a floor cell (one station)", "m", gt=0.0, le=MAX_CELL_M)
    ] = 1.0
    face_cells: Annotated[
        StrictInt,
        knob("bays along a street face between two intersections", "cells", ge=2, le=1000),
    ] = 12
    split_blocks: Annotated[
        StrictBool, knob("let a block continue on the next face (small floors)")
    ] = False
    robot: Annotated[
        BlockSpec,
        _filled_from(_ROBOT_BLOCKS),
        knob("robot stations: where idle robots park"),
    ] = _ROBOT_BLOCKS
    task: Annotated[
        BlockSpec,
        _filled_from(_TASK_BLOCKS),
        knob("task pickup stations (inventory pods)"),
    ] = _TASK_BLOCKS
    working: Annotated[
        BlockSpec,
        _filled_from(_WORKING_BLOCKS),
        knob("working stations, where tasks end"),
    ] = _WORKING_BLOCKS


# What a map symbol can mean ([layout.symbols]): a station of a kind, travel (optionally with a
# fixed lane direction), or blocked.
SymbolMeaning = Literal[
    "travel", "blocked", "robot", "task", "working", "east", "west", "north", "south"
]
SYMBOL_MEANINGS: tuple[str, ...] = typing.get_args(SymbolMeaning)

# The conventions of the maps the field shares, plus whsumo's own (r/t/w, arrows); a scenario's
# [layout.symbols] adds to or overrides these. MovingAI game maps use S for swamp (passable):
# declare S = "travel" for them.
DEFAULT_SYMBOLS: dict[str, SymbolMeaning] = {
    ".": "travel",
    "G": "travel",  # MovingAI passable
    "@": "blocked",  # MovingAI obstacle; Kiva pod
    "O": "blocked",  # MovingAI out of bounds
    "T": "blocked",  # MovingAI trees
    "W": "blocked",  # MovingAI water
    "e": "task",  # Kiva-style endpoint: a pick face beside a pod
    "r": "robot",  # Kiva-style robot home
    "S": "task",  # competition service point (a pick face)
    "E": "working",  # competition emitter (where goods leave)
    "t": "task",  # whsumo's own station symbols (r is the robot's)
    "w": "working",
    ">": "east",  # whsumo's fixed lane directions
    "<": "west",
    "^": "north",
    "v": "south",
}
RobotStations = Literal["symbols", "free"]
ROBOT_STATION_SOURCES: tuple[str, ...] = typing.get_args(RobotStations)
FloorKind = Literal["one-way", "two-way"]
FLOOR_KINDS: tuple[str, ...] = typing.get_args(FloorKind)


@dataclass(frozen=True)
class MapLayoutConfig:
    """A floor read from a grid map file (see whsumo.layout.mapfloor).

    `map` is the map file (a relative path in a scenario file is relative to that file's folder;
    it is stored resolved); `cell_m` is a map cell's size; `lanes_per_cell` 1 makes each map
    cell one cell of one one-way lane, 2 splits it into 2 x 2 cells (a lane each way);
    `open_pitch` is the spacing, in map cells, of the lanes laid through open areas;
    `robot_stations` "symbols" takes robot homes from the map, "free" makes the free cells beside
    lanes robot stations too; `symbols` is the full symbol table (defaults plus the scenario's).
    `floor` "one-way" builds the paper's floor of one-way lanes and bays from the map, "two-way"
    the field's grid floor (every free cell a cell, moves both ways between neighbours, stations
    drivable: whsumo.layout.twoway); `lanes_per_cell`, `open_pitch` and `robot_stations` shape
    one-way floors only and are refused with "two-way" when set.
    """

    __pydantic_config__ = _TABLE

    generator: Annotated[
        Literal["map"], knob('the floor\'s source: "grid" (generated) or "map" (a map file)')
    ] = "map"
    map: Annotated[str, knob("the grid map file, relative to the scenario file's folder")] = ""
    floor: Annotated[
        FloorKind,
        knob(
            '"one-way": lanes and bays (the paper\'s floor); "two-way": every free map cell a '
            "cell, joined both ways to its neighbours (the field's grid floor)"
        ),
    ] = "one-way"
    cell_m: Annotated[StrictFloat, knob("size of a map cell", "m", gt=0.0, le=MAX_CELL_M)] = 1.0
    lanes_per_cell: Annotated[
        StrictInt,
        knob("1: a one-way lane per map cell; 2: 2 x 2 cells, a lane each way", ge=1, le=2),
    ] = 1
    open_pitch: Annotated[
        StrictInt,
        knob("map cells between the lanes laid through open floor", "cells", ge=2, le=100),
    ] = 3
    robot_stations: Annotated[
        RobotStations,
        knob('"symbols": robot homes drawn on the map; "free": also the free cells by lanes'),
    ] = "symbols"
    symbols: Annotated[
        dict[str, SymbolMeaning],
        knob("what a map symbol means (adds to the defaults)"),
    ] = field(default_factory=lambda: dict(DEFAULT_SYMBOLS))


def _generator(raw: Any) -> str:
    """The layout table's generator tag ("grid" when not given, or not a table)."""
    if isinstance(raw, dict):
        return raw.get("generator", "grid")
    return getattr(raw, "generator", "grid")


Layout = Annotated[
    Annotated[LayoutConfig, Tag("grid")] | Annotated[MapLayoutConfig, Tag("map")],
    Discriminator(_generator),
]


@dataclass(frozen=True)
class FleetConfig:
    """How many robots, and where they start: "spread" over all robot stations or named ones."""

    __pydantic_config__ = _TABLE

    robots: Annotated[
        StrictInt, knob("fleet size", "robots", ge=1, le=MAX_ROBOTS, option="robots")
    ] = 1008
    start: Annotated[
        str | tuple[str, ...],
        BeforeValidator(_as_start),
        knob('"spread" over the robot stations, or one station name per robot'),
    ] = "spread"
    # Read with the floor (a start is a map location: whether it is free is the floor's to say).
    start_file: Annotated[
        str,
        knob(
            "a LoRR agent file (count line, then one start location row*width+col per line), "
            "relative to the scenario file; replaces start"
        ),
    ] = ""


@dataclass(frozen=True)
class TaskSpec:
    """One fixed task: publish time in control steps, pickup station name, working station/area."""

    __pydantic_config__ = _TABLE

    publish: Annotated[
        StrictInt, knob("when the task is published", "steps", ge=0, le=MAX_STEPS)
    ] = 0
    pickup: Annotated[str, knob("pickup station (a name or row:col)", min_length=1)] = ""
    working: Annotated[str, knob("working station or area", min_length=1)] = ""


TASK_MODELS = ("paper", "errands", "kiva")


@dataclass(frozen=True)
class TasksConfig:
    """The online task stream: `count` random tasks at `frequency` per step, or a fixed list.

    `model` chooses what a task is: "paper" (pickup and working station, C3/C4), "errands"
    (LoRR: an ordered list of goal cells, `reveal` tasks per robot revealed at once, from
    `file` or `count` random tasks of `errands` goals) or "kiva" (RHCR: every robot always has
    a next goal, drawn at random from the floor's endpoint cells; the run ends at max_steps).
    """

    __pydantic_config__ = _TABLE

    model: Annotated[
        Literal["paper", "errands", "kiva"],
        knob(
            'what a task is: "paper" (pickup -> working station), "errands" (LoRR: ordered '
            'goal cells) or "kiva" (RHCR: a random next goal per robot, until max_steps)'
        ),
    ] = "paper"
    count: Annotated[
        StrictInt,
        knob(
            "online tasks (random pickup and working stations)",
            "tasks",
            ge=0,
            le=MAX_TASKS,
            option="tasks",
        ),
    ] = 3000
    frequency: Annotated[
        StrictFloat,
        knob(
            "tasks published per control step",
            "tasks/step",
            gt=0.0,
            le=10_000.0,
            option="frequency",
        ),
    ] = 5.0
    fixed: Annotated[
        tuple[TaskSpec, ...],
        knob("a fixed task list instead of the online stream (publish, pickup, working)"),
    ] = ()
    # Read into `fixed` on load; the effective configuration names the file by its resolved
    # path, digest and task count, not task by task (a task list may be huge).
    file: Annotated[
        str,
        knob(
            "a CSV task file (publish,pickup,working lines), relative to the scenario file; "
            'with model = "errands" a LoRR task file (count line, then per line a task\'s '
            "errand locations row*width+col, comma separated)"
        ),
    ] = ""
    sha256: Annotated[
        str,
        knob("the task file's SHA-256, if given checked on load (a run's folder records it)"),
    ] = ""
    reveal: Annotated[
        StrictFloat,
        knob(
            "errands: tasks revealed per robot at once (LoRR's numTasksReveal: int(reveal x "
            "robots) tasks, at least one); one more is revealed when one finishes",
            "tasks/robot",
            gt=0.0,
            le=1000.0,
        ),
    ] = 1.0
    dwell_s: Annotated[
        StrictFloat,
        knob("errands: time a robot stays on an errand's cell", "s", ge=0.0, le=MAX_SECONDS),
    ] = 0.0
    errands: Annotated[
        StrictInt,
        knob("errands: goals per random errand task (no task file)", "goals", ge=1, le=1000),
    ] = 2


@dataclass(frozen=True)
class PlannerConfig:
    """Coefficients of the method: K-step redundancy, heat and abnormality weights, horizon."""

    __pydantic_config__ = _TABLE

    k: Annotated[
        StrictInt,
        knob("K-step redundancy for disconnected robots", "steps", ge=1, le=100, option="k"),
    ] = 3
    kh: Annotated[
        StrictFloat,
        knob(
            "weight of sector heat in the sector-graph edge cost (0 with kl 0: shortest path)",
            ge=0.0,
            le=MAX_WEIGHT,
            option="kh",
        ),
    ] = 10.0
    kl: Annotated[
        StrictFloat,
        knob(
            "weight of abnormal (delayed or disconnected) robots",
            ge=0.0,
            le=MAX_WEIGHT,
            option="kl",
        ),
    ] = 50.0
    horizon: Annotated[
        StrictInt, knob("space-time planning window", "steps", ge=2, le=1000, option="horizon")
    ] = 16
    rolling: Annotated[
        StrictBool,
        knob(
            "replan every robot every step (false: plan each leg once, wait on conflict)",
            option="no-rolling",
        ),
    ] = True
    reroute_threshold: Annotated[
        StrictFloat,
        knob(
            "relative change of a sector-path cost that triggers rerouting", ge=0.0, le=MAX_WEIGHT
        ),
    ] = 0.25
    deadlock_steps: Annotated[
        StrictInt,
        knob(
            "a robot with a task that has not advanced this long is a deadlock",
            "steps",
            ge=10,
            le=MAX_STEPS,
        ),
    ] = 300
    unjam_steps: Annotated[
        StrictInt,
        knob(
            "a robot stuck this long takes another exit of its sector", "steps", ge=1, le=MAX_STEPS
        ),
    ] = 20
    jam_steps: Annotated[
        StrictInt,
        knob(
            "two-way floors: robots stuck this long are moved jointly by one PIBT step (0: never)",
            "steps",
            ge=0,
            le=MAX_STEPS,
        ),
    ] = 5


DelayModel = Literal["paper", "bernoulli", "poisson"]
DelayDuration = Literal["uniform", "gaussian"]
LinkModel = Literal["paper", "per_robot"]
DELAY_MODELS: tuple[str, ...] = typing.get_args(DelayModel)
DELAY_DURATIONS: tuple[str, ...] = typing.get_args(DelayDuration)
LINK_MODELS: tuple[str, ...] = typing.get_args(LinkModel)


@dataclass(frozen=True)
class UncertaintyConfig:
    """Fault injection: a paper level (0 = none) or explicit f_m / f_c that override it; the
    delay and link-loss models (see whsumo.engine.faults) and their parameters."""

    __pydantic_config__ = _TABLE

    level: Annotated[
        StrictInt,
        knob(
            "the paper's uncertainty level 1-5 (0 = no faults); sets f_m and f_c",
            ge=0,
            le=5,
            option="level",
        ),
    ] = 1
    fm: (
        Annotated[
            StrictFloat,
            knob(
                "f_m: fraction of robots delayed each step (unset: from the level)",
                ge=0.0,
                le=1.0,
                option="fm",
            ),
        ]
        | None
    ) = None
    fc: (
        Annotated[
            StrictFloat,
            knob(
                "f_c: probability a disconnected robot reconnects each step (unset: from the "
                "level)",
                gt=0.0,
                le=1.0,
                option="fc",
            ),
        ]
        | None
    ) = None
    model: Annotated[
        DelayModel,
        knob(
            'delays: "paper" (f_m of the robots each step), "bernoulli" or "poisson" '
            "(per robot, lasting delay_duration)"
        ),
    ] = "paper"
    delay_p: Annotated[
        StrictFloat,
        knob(
            "per-robot delay probability (bernoulli, <= 1) or rate (poisson) per step",
            ge=0.0,
            le=50.0,
        ),
    ] = 0.01
    delay_duration: Annotated[
        DelayDuration,
        knob('how long a delay lasts: "uniform" in delay_min..delay_max, or "gaussian"'),
    ] = "uniform"
    delay_min: Annotated[
        StrictInt, knob("shortest delay (uniform)", "steps", ge=1, le=MAX_STEPS)
    ] = 1
    delay_max: Annotated[
        StrictInt, knob("longest delay (uniform), >= delay_min", "steps", ge=1, le=MAX_STEPS)
    ] = 5
    delay_mean: Annotated[
        StrictFloat, knob("mean delay (gaussian)", "steps", ge=0.0, le=float(MAX_STEPS))
    ] = 3.0
    delay_sd: Annotated[
        StrictFloat,
        knob("standard deviation of a delay (gaussian)", "steps", ge=0.0, le=float(MAX_STEPS)),
    ] = 1.0
    link_model: Annotated[
        LinkModel,
        knob('link loss: "paper" (one robot a step) or "per_robot" (each with link_p)'),
    ] = "paper"
    link_p: Annotated[
        StrictFloat, knob("per-robot link-loss probability per step (per_robot)", ge=0.0, le=1.0)
    ] = 0.001

    @property
    def rates(self) -> tuple[float, float]:
        """The effective (f_m, f_c)."""
        base_fm, base_fc = UNCERTAINTY_LEVELS[self.level]
        return (base_fm if self.fm is None else self.fm, base_fc if self.fc is None else self.fc)

    def describe(self) -> str:
        """The faults in a few words, naming only the parameters the models use."""
        fm, fc = self.rates
        if self.model == "paper":
            delays = f"f_m {fm:g}"
        else:
            lasting = (
                f"{self.delay_min}-{self.delay_max}"
                if self.delay_duration == "uniform"
                else f"{self.delay_mean:g}+/-{self.delay_sd:g}"
            )
            delays = f"{self.model} delays p {self.delay_p:g} lasting {lasting} steps"
        if self.link_model == "paper":
            if self.model == "paper" and fm == 0 and fc >= 1:
                return "no faults (f_m 0, f_c 1)"
            return f"{delays}, f_c {fc:g}"
        return f"{delays}, link loss p {self.link_p:g} per robot, f_c {fc:g}"


@dataclass(frozen=True)
class RobotConfig:
    """The robot's body and drive, used for the SUMO vType (sizes in metres, speeds in m/s)."""

    __pydantic_config__ = _TABLE

    length_m: Annotated[StrictFloat, knob("body length", "m", gt=0.0, le=MAX_BODY)] = 0.8
    width_m: Annotated[StrictFloat, knob("body width", "m", gt=0.0, le=MAX_BODY)] = 0.6
    max_speed: Annotated[StrictFloat, knob("nominal speed", "m/s", gt=0.0, le=MAX_BODY)] = 1.0
    accel: Annotated[StrictFloat, knob("acceleration", "m/s^2", gt=0.0, le=MAX_BODY)] = 1.0
    decel: Annotated[StrictFloat, knob("braking deceleration", "m/s^2", gt=0.0, le=MAX_BODY)] = 1.5


@dataclass(frozen=True)
class SimConfig:
    """Timing: control step (one cell at nominal speed), SUMO step length, station service time;
    whether the SUMO world carries plans out through the executor."""

    __pydantic_config__ = _TABLE

    control_step_s: Annotated[
        StrictFloat, knob("control step: one cell at nominal speed", "s", gt=0.0, le=3600.0)
    ] = 1.0
    step_length_s: Annotated[
        StrictFloat,
        knob(
            "SUMO step length; whole SUMO steps make one control step",
            "s",
            gt=0.0,
            le=3600.0,
            option="step-length",
        ),
    ] = 0.25
    service_s: Annotated[
        StrictFloat, knob("time parked at a station to pick or drop", "s", ge=0.0, le=MAX_SECONDS)
    ] = 2.0
    max_steps: Annotated[
        StrictInt,
        knob(
            "stop a run that has not finished by then",
            "steps",
            ge=1,
            le=MAX_STEPS,
            option="max-steps",
        ),
    ] = 20000
    output_interval_s: Annotated[
        StrictFloat,
        knob(
            "interval of SUMO's edgeData and laneData outputs (with --sumo-output)",
            "s",
            gt=0.0,
            le=MAX_SECONDS,
        ),
    ] = 60.0
    execute: Annotated[
        StrictBool,
        knob(
            "SUMO, one-way floors: carry plans out through the strict executor (a robot enters "
            "a cell only once the robot before it there has left it)",
            option="execute",
        ),
    ] = False


@dataclass(frozen=True)
class Scenario:
    """A whole, validated scenario. `source` is the file it came from (for error messages)."""

    __pydantic_config__ = _TABLE

    name: Annotated[str, knob("the scenario's name (default: the file's stem)")] = "scenario"
    seed: Annotated[
        StrictInt, knob("root seed of every random draw", ge=0, le=2**63 - 1, option="seed")
    ] = 1
    description: Annotated[str, knob("what the scenario is, in a line")] = ""
    layout: Annotated[Layout, knob("the floor")] = LayoutConfig()
    fleet: Annotated[FleetConfig, knob("the robots")] = FleetConfig()
    tasks: Annotated[TasksConfig, knob("the task stream")] = TasksConfig()
    planner: Annotated[PlannerConfig, knob("the method's coefficients")] = PlannerConfig()
    uncertainty: Annotated[UncertaintyConfig, knob("fault injection")] = UncertaintyConfig()
    robot: Annotated[RobotConfig, knob("the robot's body and drive")] = RobotConfig()
    sim: Annotated[SimConfig, knob("timing")] = SimConfig()
    # Where it came from: no key of a file (parse_scenario refuses it; no knob, not in the schema).
    source: SkipJsonSchema[str] = field(default="<memory>", compare=False)

    def with_overrides(self, **sections: Any) -> Scenario:
        """A new scenario with some keys replaced, e.g. `with_overrides(fleet={"robots": 250})`.

        Values are validated like file values; the source of an error is "--override".
        """
        raw = _merged(to_dict(self), sections)
        if "fixed" in sections.get("tasks", {}):  # a task list of its own replaces the file
            raw["tasks"] = {k: v for k, v in raw["tasks"].items() if k not in ("file", "sha256")}
        # The file was valid before, so a problem now is the override's; the result keeps the file.
        return _from(parse_scenario(raw, source="--override"), self.source)


def _from(scenario: Scenario, source: str) -> Scenario:
    """`scenario` marked as read from `source`."""
    return dataclasses.replace(scenario, source=source)


@dataclass(frozen=True)
class RandomStreams:
    """One seeded generator per subsystem, all from the scenario's root seed: the task stream,
    the motion delays and the link losses (the order of `spawn` fixes which child is which)."""

    tasks: np.random.Generator
    delays: np.random.Generator
    links: np.random.Generator


def random_streams(seed: int) -> RandomStreams:
    """The run's generators: `SeedSequence(seed).spawn(...)`, one child per subsystem."""
    tasks, delays, links = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    return RandomStreams(tasks=tasks, delays=delays, links=links)


# The knobs `whsumo run` and sweeps take as flags (declared with `option=`), in declaration order.
RUN_KNOBS: tuple[Knob, ...] = tuple(k for k in knobs(Scenario) if k.option)


def option_dest(knob: Knob) -> str:
    """The run option's name (argparse dest) of a knob: "--max-steps" -> "max_steps"."""
    if knob.option is None:
        raise ValueError(f"{knob.key} is no run option")
    return knob.option.removeprefix("--").replace("-", "_")


# Flat run options -> the scenario key each one replaces (a boolean's flag sets the opposite of
# its default: --no-rolling makes planner.rolling false).
RUN_OVERRIDES: dict[str, tuple[str, ...]] = {option_dest(k): k.path for k in RUN_KNOBS}
RUN_OPTION_NAMES = tuple(RUN_OVERRIDES)
# What a run option does beyond replacing its key (said in its --help).
OVERRIDE_NOTES = {"robots": "the fleet starts spread over the robot stations"}


def override_sections(options: dict[str, Any]) -> dict[str, Any]:
    """The scenario sections a dict of flat run options replaces (None and False: unset).

    `robots` also spreads the fleet over the robot stations.
    """
    unknown = sorted(set(options) - set(RUN_OPTION_NAMES))
    if unknown:
        raise InputError("--override", unknown[0], "unknown run option")
    sections: dict[str, Any] = {}
    for declared in RUN_KNOBS:
        value = options.get(option_dest(declared))
        if value is None or value is False:
            continue
        if declared.kind is bool:
            value = not declared.default
        *tables, key = declared.path
        node = sections
        for table in tables:
            node = node.setdefault(table, {})
        node[key] = value
    if options.get("robots") is not None:
        sections["fleet"]["start"] = "spread"
    return sections


def apply_overrides(scenario: Scenario, options: dict[str, Any]) -> Scenario:
    """`scenario` with the flat run `options` applied (see `override_sections`); a new one.

    An option that cannot apply is refused rather than ignored: `tasks` and `frequency` on a
    scenario with a fixed task list."""
    if scenario.tasks.fixed:
        for option in ("tasks", "frequency"):
            if options.get(option) is not None:
                raise InputError(
                    f"--{option}",
                    f"tasks.{'count' if option == 'tasks' else option}",
                    f"does not apply: {scenario.source} has a fixed task list "
                    f"(tasks.fixed, {len(scenario.tasks.fixed)} tasks)",
                )
    sections = override_sections(options)
    if not sections:
        return scenario
    try:
        return scenario.with_overrides(**sections)
    except InputError as exc:  # name the option the user typed, not the override mechanism
        raise InputError(_FLAGS.get(exc.key, "--override"), exc.key, exc.reason) from None


# scenario key -> the run option that sets it ("tasks.count" -> "--tasks")
_FLAGS = {k.key: k.option for k in RUN_KNOBS if k.option}  # each has one


def config_key(engine: str, config: dict[str, Any]) -> str:
    """A run's key: a hash of its engine (and controller) and full effective configuration."""
    text = json.dumps({"engine": engine, "config": config}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def seeded_config_keys(engine: str, config: dict[str, Any], seeds: list[int]) -> list[str]:
    """`config_key(engine, {**config, "seed": s})` for every seed `s`, with the configuration
    encoded once (a sweep's trials differ only in their seed)."""
    marker = "\x00seed\x00"
    text = json.dumps(
        {"engine": engine, "config": {**config, "seed": marker}},
        sort_keys=True,
        separators=(",", ":"),
    )
    head, tail = text.split(json.dumps(marker))
    return [hashlib.sha256(f"{head}{int(s)}{tail}".encode()).hexdigest()[:16] for s in seeds]


def _merged(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """`base` with `changes` merged in, nested tables (layout.robot) key by key; a new dict."""
    out = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = value
    return out


def to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario as plain TOML-shaped data (the "full effective configuration" of a run)."""

    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            # compare=False fields (the source, the task file read into tasks.fixed) are not
            # part of what the scenario is
            return {
                f.name: plain(getattr(value, f.name))
                for f in dataclasses.fields(value)
                if f.compare
            }
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value

    raw = plain(scenario)
    if scenario.tasks.file:  # the file by path, digest and count (a task list may be huge)
        raw["tasks"] = {k: v for k, v in raw["tasks"].items() if k != "fixed"}
    else:
        raw["tasks"] = {k: v for k, v in raw["tasks"].items() if k not in ("file", "sha256")}
        raw["tasks"]["fixed"] = [dict(t) for t in raw["tasks"]["fixed"]]
    # None means "from the level": leave it out so the dict round-trips through TOML/JSON.
    raw["uncertainty"] = {k: v for k, v in raw["uncertainty"].items() if v is not None}
    return raw


def resolve_scenario(value: str) -> Path:
    """A scenario argument: a file path, or the name of a shipped scenario (paper, lab)."""
    path = Path(value)
    # is_file, not exists: a folder named like a shipped scenario (e.g. paper/) must not shadow it.
    if path.is_file() or path.suffix == ".toml" or "/" in value:
        return path
    shipped = asset_dir("scenarios") / f"{value}.toml"
    if shipped.is_file() or not path.is_dir():
        return shipped_scenario(value)
    return path  # a folder, and no shipped scenario of that name: load_scenario says so


def shipped_scenario(name: str) -> Path:
    """The path of a scenario shipped with whsumo (`paper`, `lab`), from the installed package."""
    path = asset_dir("scenarios") / f"{name}.toml"
    if not path.is_file():
        raise InputError(name, "", "no such file (and no shipped scenario of that name)")
    return path


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (or a shipped scenario by name: "paper", "lab");
    every problem is an `InputError` naming file and key."""
    path = resolve_scenario(path) if isinstance(path, str) else Path(path)
    source = str(path)  # the file's own name: relative paths inside it are found from it
    if path.is_dir():
        raise InputError(
            shown_path(path), "", "is a folder, not a scenario file (give the .toml file)"
        )
    # the guarded reader: a FIFO, a device or a huge file is refused, never waited on or read
    text = read_text_file(path, "scenario file", MAX_SCENARIO_BYTES)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, "", f"malformed TOML: {exc}") from None
    if not raw:
        raise InputError(
            source,
            "",
            "is empty: a scenario names at least itself (name = "
            '"..."); start from a shipped one, e.g. scenarios/paper.toml',
        )
    raw.setdefault("name", path.stem)
    return parse_scenario(raw, source=source)


def parse_scenario(raw: dict[str, Any], source: str = "<memory>") -> Scenario:
    """Validate TOML-shaped data into a `Scenario` (the file loader and overrides both use this):
    first the declared types and bounds of every key, then the rules that tie keys together."""
    if not isinstance(raw, dict):
        raise InputError(source, "", f"must be a table, got {type(raw).__name__}")
    if "source" in raw:  # a field of Scenario, but where it was read from, not a key
        raise InputError(source, "source", "unknown key")
    try:
        scenario = scenario_type().validate_python(raw)
    except ValidationError as exc:
        raise input_error(exc, source, Scenario) from None
    return _from(_cross_checked(scenario, source), source)


@functools.cache
def scenario_type() -> TypeAdapter:
    """The validator of a whole scenario, built from the declarations on first use (a few
    hundred ms: commands that read no scenario skip it); it also gives the JSON Schema."""
    return TypeAdapter(Scenario)


def _cross_checked(s: Scenario, source: str) -> Scenario:
    """The rules between keys (each error names the key to change); resolves the map and task
    file paths against the scenario file and completes the symbol table."""
    if isinstance(s.layout, MapLayoutConfig):
        layout: LayoutConfig | MapLayoutConfig = _checked_map_layout(s.layout, source)
    else:
        layout = _checked_grid_layout(s.layout, source)
    fleet = _checked_fleet(s.fleet, source)
    tasks = _checked_tasks(s.tasks, source)
    _check_uncertainty(s.uncertainty, source)
    _check_sim(s.sim, source)
    return dataclasses.replace(s, layout=layout, fleet=fleet, tasks=tasks)


def _checked_grid_layout(layout: LayoutConfig, source: str) -> LayoutConfig:
    for kind in STATION_KINDS:
        spec: BlockSpec = getattr(layout, kind)
        key = f"layout.{kind}"
        if spec.areas and (len(spec.areas) != spec.blocks or not all(spec.areas)):
            raise InputError(
                source, f"{key}.areas", f"must list {spec.blocks} non-empty names, one per block"
            )
        if len(set(spec.areas)) != len(spec.areas):
            raise InputError(source, f"{key}.areas", "names must be unique")
        if spec.block_size > layout.face_cells and not layout.split_blocks:
            raise InputError(
                source,
                f"{key}.block_size",
                f"{spec.block_size} stations do not fit a street face of "
                f"{layout.face_cells} cells (layout.face_cells); set layout.split_blocks = true",
            )
    all_areas = [a for kind in STATION_KINDS for a in getattr(layout, kind).areas]
    if len(set(all_areas)) != len(all_areas):
        raise InputError(source, "layout.areas", "area names must be unique across station kinds")
    return layout


def _checked_map_layout(layout: MapLayoutConfig, source: str) -> MapLayoutConfig:
    if not layout.map:
        raise InputError(
            source, "layout.map", 'is required with generator = "map" (the grid map file)'
        )
    if layout.floor == "two-way":
        defaults = MapLayoutConfig()
        for key in ("lanes_per_cell", "open_pitch", "robot_stations"):
            if getattr(layout, key) != getattr(defaults, key):
                raise InputError(
                    source,
                    f"layout.{key}",
                    'shapes one-way floors only; a floor = "two-way" has every free map cell '
                    "as a cell (leave it out)",
                )
    for symbol in layout.symbols:
        if len(symbol) != 1 or symbol.isspace() or not symbol.isprintable():
            raise InputError(
                source,
                f"layout.symbols.{symbol}",
                "a map symbol is one printable, non-blank character",
            )
    return dataclasses.replace(
        layout, map=_beside(source, layout.map), symbols={**DEFAULT_SYMBOLS, **layout.symbols}
    )


def _checked_fleet(fleet: FleetConfig, source: str) -> FleetConfig:
    if isinstance(fleet.start, tuple) and len(fleet.start) != fleet.robots:
        raise InputError(
            source, "fleet.start", f"lists {len(fleet.start)} stations for {fleet.robots} robots"
        )
    if not fleet.start_file:
        return fleet
    if fleet.start != "spread":
        raise InputError(
            source, "fleet.start_file", "give the starts either in a file or as fleet.start"
        )
    return dataclasses.replace(fleet, start_file=_beside(source, fleet.start_file))


def _checked_tasks(tasks: TasksConfig, source: str) -> TasksConfig:
    if tasks.model != "paper":
        return _checked_field_tasks(tasks, source)
    if tasks.file and tasks.fixed:
        raise InputError(
            source, "tasks.file", "give the tasks either in a file or as a fixed list, not both"
        )
    if tasks.sha256 and not tasks.file:
        raise InputError(source, "tasks.sha256", "is the digest of a task file: give the file too")
    for i, task in enumerate(tasks.fixed):
        for name in ("pickup", "working"):
            if not getattr(task, name):
                raise InputError(source, f"tasks.fixed[{i}].{name}", "is required")
    if tasks.file:
        path = _beside(source, tasks.file)
        text = read_text_file(path, "task file", MAX_TASK_FILE_BYTES)  # read once, guarded
        fixed = task_specs(text, path)
        digest = _task_file_digest(path, text, tasks.sha256)
        return TasksConfig(
            count=len(fixed), frequency=tasks.frequency, fixed=fixed, file=path, sha256=digest
        )
    if tasks.fixed:
        return TasksConfig(count=len(tasks.fixed), frequency=tasks.frequency, fixed=tasks.fixed)
    if tasks.count < 1:
        raise InputError(
            source, "tasks.count", "must be at least 1: a run without tasks has nothing to do"
        )
    return tasks


def _checked_field_tasks(tasks: TasksConfig, source: str) -> TasksConfig:
    """The keys of the field's task models (errands, kiva): a LoRR task file is found beside
    the scenario and digested here, and read with the floor (its errands are map locations)."""
    model = tasks.model
    if tasks.fixed:
        raise InputError(
            source,
            "tasks.fixed",
            f'is a list of paper tasks: it does not apply to model = "{model}"',
        )
    if tasks.sha256 and not tasks.file:
        raise InputError(source, "tasks.sha256", "is the digest of a task file: give the file too")
    if model == "kiva":
        if tasks.file:
            raise InputError(
                source, "tasks.file", 'model = "kiva" draws its goals: it reads no task file'
            )
        return tasks
    if tasks.file:
        path = _beside(source, tasks.file)
        text = read_text_file(path, "task file", MAX_TASK_FILE_BYTES)
        # its count line is the count of tasks (the floor's reader checks the rest)
        first = text.split("\n", 1)[0]
        count = whole_number(first)
        return dataclasses.replace(
            tasks,
            file=path,
            sha256=_task_file_digest(path, text, tasks.sha256),
            count=tasks.count if count is None else min(count, MAX_TASKS),
        )
    if tasks.count < 1:
        raise InputError(
            source, "tasks.count", "must be at least 1: a run without tasks has nothing to do"
        )
    return tasks


def _task_file_digest(path: str, text: str, expected: str) -> str:
    """The SHA-256 of task file `path`, whose text (strict UTF-8: the same bytes) is `text`;
    `InputError` when it is not the `expected` one (a run's configuration names its task file
    by digest: a file changed since is not that run's)."""
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    if expected and digest != expected:
        raise InputError(
            path,
            "",
            f"has changed: its SHA-256 is {digest[:12]}..., the configuration's "
            f"task file had {expected[:12]}...",
        )
    return digest


def _check_uncertainty(u: UncertaintyConfig, source: str) -> None:
    if u.delay_max < u.delay_min:
        raise InputError(
            source,
            "uncertainty.delay_max",
            f"must be >= delay_min ({u.delay_min}), got {u.delay_max}",
        )
    if u.model == "bernoulli" and u.delay_p > 1.0:
        raise InputError(
            source,
            "uncertainty.delay_p",
            f'is a probability with model = "bernoulli": must be <= 1.0, got {u.delay_p}',
        )


def _check_sim(sim: SimConfig, source: str) -> None:
    control, step = sim.control_step_s, sim.step_length_s
    if step > control:
        raise InputError(
            source,
            "sim.step_length_s",
            f"must be <= {control} (sim.control_step_s), got {step}",
        )
    substeps = control / step
    if abs(substeps - round(substeps)) > 1e-6:
        raise InputError(
            source,
            "sim.step_length_s",
            f"must divide control_step_s ({control:g} s) into whole SUMO steps, got {step:g} s",
        )
    if sim.output_interval_s < step:  # a shorter interval would measure nothing
        raise InputError(
            source,
            "sim.output_interval_s",
            f"must be >= {step:g} (sim.step_length_s), got {sim.output_interval_s:g}",
        )


def _beside(source: str, path: str) -> str:
    """`path` as written in scenario file `source`: relative to that file's folder, resolved (so
    the scenario still finds it once rebuilt from its dictionary, e.g. in a sweep worker)."""
    if Path(path).is_absolute() or not Path(source).is_file():
        return path
    return str((Path(source).parent / path).resolve())


_ROW_COL = re.compile(r"^\s*([0-9]{1,18})\s*:\s*([0-9]{1,18})\s*$")
MAX_TASK_FILE_BYTES = 64 * 1024 * 1024
MAX_SCENARIO_BYTES = 16 * 1024 * 1024  # a scenario is a few kB; its tasks may be inline


def read_task_file(path: str | Path) -> tuple[TaskSpec, ...]:
    """Fixed tasks from a CSV file `publish,pickup,working` (a header line of those names is
    optional): pickup and working are station names, a working area, or a map position
    `row:col` (written back as "row:col", the name of a map floor's station there)."""
    return task_specs(read_text_file(path, "task file", MAX_TASK_FILE_BYTES), path)


def task_specs(text: str, path: str | Path) -> tuple[TaskSpec, ...]:
    """The tasks of the text of task file `path` (see `read_task_file`)."""
    source = shown_path(path)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InputError(source, "", f"not a CSV task file: {exc}") from None
    tasks = []
    for line, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if not any(cells) or cells[0].startswith("#"):
            continue
        if line == 1 and [c.lower() for c in cells] == ["publish", "pickup", "working"]:
            continue
        if len(cells) != 3:
            raise InputError(
                source,
                f"line {line}",
                f"expected 3 fields publish,pickup,working, got {len(cells)}",
            )
        publish, pickup, working = cells
        step = whole_number(publish)
        if step is None:
            raise InputError(
                source,
                f"line {line}:col 1",
                f"publish must be a whole number of control steps >= 0, got {publish!r}",
            )
        for col, value in ((2, pickup), (3, working)):
            if not value:
                raise InputError(source, f"line {line}:col {col}", "empty station")
        tasks.append(TaskSpec(step, _station_ref(pickup), _station_ref(working)))
    if not tasks:
        raise InputError(source, "", "the task file holds no tasks")
    return tuple(tasks)


def _station_ref(text: str) -> str:
    match = _ROW_COL.match(text)
    return f"{int(match.group(1))}:{int(match.group(2))}" if match else text
