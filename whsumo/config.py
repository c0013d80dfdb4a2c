"""Scenario files: TOML read with tomllib into frozen, validated dataclasses.

A scenario names the floor (layout generator and its parameters), the fleet, the task stream, the
planner's coefficients, the uncertainty level and the simulation timing. Every key has a named
default here, in one place; unknown keys, wrong types and out-of-range values raise `InputError`
naming the file, the dotted key and the reason. Loaded configs are never mutated: overrides (from
the CLI or a sweep) build a new one with `with_overrides`.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.assets import asset_dir
from whsumo.errors import InputError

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
MAX_STEPS = 10_000_000  # control steps: ~116 days of 1 s steps, far inside SUMO's clock


@dataclass(frozen=True)
class BlockSpec:
    """Station blocks of one kind: how many blocks, stations per block, optional area names."""

    blocks: int
    block_size: int
    areas: tuple[str, ...] = ()


@dataclass(frozen=True)
class LayoutConfig:
    """Parameters of the grid floor generator (see whsumo.layout.grid)."""

    floor_m: tuple[float, float] = (160.0, 100.0)
    cell_m: float = 1.0
    face_cells: int = 12
    split_blocks: bool = False
    robot: BlockSpec = BlockSpec(84, 12)
    task: BlockSpec = BlockSpec(294, 12)
    working: BlockSpec = BlockSpec(54, 8)
    generator: str = "grid"


# What a map symbol can mean ([layout.symbols]): a station of a kind, travel (optionally with a
# fixed lane direction), or blocked.
SYMBOL_MEANINGS = ("travel", "blocked", *STATION_KINDS, "east", "west", "north", "south")

# The conventions of the maps the field shares, plus whsumo's own (r/t/w, arrows); a scenario's
# [layout.symbols] adds to or overrides these. MovingAI game maps use S for swamp (passable):
# declare S = "travel" for them.
DEFAULT_SYMBOLS: dict[str, str] = {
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
ROBOT_STATION_SOURCES = ("symbols", "free")


@dataclass(frozen=True)
class MapLayoutConfig:
    """A floor read from a grid map file (see whsumo.layout.mapfloor).

    `map` is the map file (a relative path in a scenario file is relative to that file's folder;
    it is stored resolved); `cell_m` is a map cell's size; `lanes_per_cell` 1 makes each map
    cell one cell of one one-way lane, 2 splits it into 2 x 2 cells (a lane each way);
    `open_pitch` is the spacing, in map cells, of the lanes laid through open areas;
    `robot_stations` "symbols" takes robot homes from the map, "free" makes the free cells beside
    lanes robot stations too; `symbols` is the full symbol table (defaults plus the scenario's).
    """

    map: str = ""
    cell_m: float = 1.0
    lanes_per_cell: int = 1
    open_pitch: int = 3
    robot_stations: str = "symbols"
    symbols: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_SYMBOLS))
    generator: str = "map"


@dataclass(frozen=True)
class FleetConfig:
    """How many robots, and where they start: "spread" over all robot stations or named ones."""

    robots: int = 1008
    start: tuple[str, ...] | str = "spread"


@dataclass(frozen=True)
class TaskSpec:
    """One fixed task: publish time in control steps, pickup station name, working station/area."""

    publish: int
    pickup: str
    working: str


@dataclass(frozen=True)
class TasksConfig:
    """The online task stream: `count` random tasks at `frequency` per step, or a fixed list."""

    count: int = 3000
    frequency: float = 5.0
    fixed: tuple[TaskSpec, ...] = ()


@dataclass(frozen=True)
class PlannerConfig:
    """Coefficients of the method: K-step redundancy, heat and abnormality weights, horizon."""

    k: int = 3
    kh: float = 10.0
    kl: float = 50.0
    horizon: int = 16
    rolling: bool = True
    reroute_threshold: float = 0.25
    deadlock_steps: int = 300
    unjam_steps: int = 20


DELAY_MODELS = ("paper", "bernoulli", "poisson")
DELAY_DURATIONS = ("uniform", "gaussian")
LINK_MODELS = ("paper", "per_robot")


@dataclass(frozen=True)
class UncertaintyConfig:
    """Fault injection: a paper level (0 = none) or explicit f_m / f_c that override it; the
    delay and link-loss models (see whsumo.engine.faults) and their parameters."""

    level: int = 1
    fm: float | None = None
    fc: float | None = None
    model: str = "paper"
    delay_p: float = 0.01
    delay_duration: str = "uniform"
    delay_min: int = 1
    delay_max: int = 5
    delay_mean: float = 3.0
    delay_sd: float = 1.0
    link_model: str = "paper"
    link_p: float = 0.001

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

    length_m: float = 0.8
    width_m: float = 0.6
    max_speed: float = 1.0
    accel: float = 1.0
    decel: float = 1.5


@dataclass(frozen=True)
class SimConfig:
    """Timing: control step (one cell at nominal speed), SUMO step length, station service time."""

    control_step_s: float = 1.0
    step_length_s: float = 0.25
    service_s: float = 2.0
    max_steps: int = 20000


@dataclass(frozen=True)
class Scenario:
    """A whole, validated scenario. `source` is the file it came from (for error messages)."""

    name: str
    seed: int = 1
    description: str = ""
    layout: LayoutConfig | MapLayoutConfig = LayoutConfig()
    fleet: FleetConfig = FleetConfig()
    tasks: TasksConfig = TasksConfig()
    planner: PlannerConfig = PlannerConfig()
    uncertainty: UncertaintyConfig = UncertaintyConfig()
    robot: RobotConfig = RobotConfig()
    sim: SimConfig = SimConfig()
    source: str = field(default="<memory>", compare=False)

    def with_overrides(self, **sections: dict[str, Any]) -> Scenario:
        """A new scenario with some keys replaced, e.g. `with_overrides(fleet={"robots": 250})`.

        Values are validated like file values; the source of an error is "--override".
        """
        raw = _merged(to_dict(self), sections)
        # The file was valid before, so a problem now is the override's; the result keeps the file.
        return dataclasses.replace(parse_scenario(raw, source="--override"), source=self.source)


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


# Flat run options (what `whsumo run` and sweeps take) -> the scenario key each one replaces.
RUN_OVERRIDES: dict[str, tuple[str, str]] = {
    "robots": ("fleet", "robots"),
    "tasks": ("tasks", "count"),
    "frequency": ("tasks", "frequency"),
    "level": ("uncertainty", "level"),
    "fm": ("uncertainty", "fm"),
    "fc": ("uncertainty", "fc"),
    "k": ("planner", "k"),
    "kh": ("planner", "kh"),
    "kl": ("planner", "kl"),
    "horizon": ("planner", "horizon"),
    "max_steps": ("sim", "max_steps"),
    "step_length": ("sim", "step_length_s"),
}
RUN_OPTION_NAMES = (*RUN_OVERRIDES, "no_rolling", "seed")


def override_sections(options: dict[str, Any]) -> dict[str, Any]:
    """The scenario sections a dict of flat run options replaces (None and False: unset).

    `robots` also spreads the fleet over the robot stations; `no_rolling` turns rolling
    planning off; `seed` replaces the root seed.
    """
    unknown = sorted(set(options) - set(RUN_OPTION_NAMES))
    if unknown:
        raise InputError("--override", unknown[0], "unknown run option")
    sections: dict[str, Any] = {}
    for option, (section, key) in RUN_OVERRIDES.items():
        value = options.get(option)
        if value is not None:
            sections.setdefault(section, {})[key] = value
    if options.get("robots") is not None:
        sections["fleet"]["start"] = "spread"
    if options.get("no_rolling"):
        sections.setdefault("planner", {})["rolling"] = False
    if options.get("seed") is not None:
        sections["seed"] = options["seed"]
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
        raise InputError(_flag_of(exc.key), exc.key, exc.reason) from None


def _flag_of(key: str) -> str:
    """The run option that sets the scenario `key` ("tasks.count" -> "--tasks")."""
    for option, (section, name) in RUN_OVERRIDES.items():
        if key == f"{section}.{name}":
            return "--" + option.replace("_", "-")
    return "--seed" if key == "seed" else "--override"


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
            return {
                f.name: plain(getattr(value, f.name))
                for f in dataclasses.fields(value)
                if f.name != "source"
            }
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value

    raw = plain(scenario)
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
    source = str(path)
    if path.is_dir():
        raise InputError(source, "", "is a folder, not a scenario file (give the .toml file)")
    if not path.is_file():
        raise InputError(source, "", "no such file")
    try:
        with path.open("rb") as handle:
            raw = tomllib.load(handle)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, "", f"malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "", f"cannot read file: {exc}") from None
    if not raw:
        raise InputError(
            source,
            "",
            "is empty: a scenario names at least itself (name = "
            '"..."); start from a shipped one, e.g. scenarios/paper.toml',
        )
    raw.setdefault("name", path.stem)
    return parse_scenario(raw, source=source)


class _Table:
    """Reads one TOML table, checking keys and types; `done()` rejects any key left unread."""

    def __init__(self, raw: Any, source: str, prefix: str) -> None:
        if not isinstance(raw, dict):
            raise InputError(source, prefix, f"must be a table, got {type(raw).__name__}")
        self.raw = raw
        self.source = source
        self.prefix = prefix
        self.seen: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str, reason: str) -> InputError:
        return InputError(self.source, self.key(name), reason)

    def get(self, name: str, kind: type | tuple[type, ...], default: Any) -> Any:
        self.seen.add(name)
        if name not in self.raw:
            return default
        value = self.raw[name]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        # bool is an int in Python; never accept it where a number is meant.
        if isinstance(value, bool) and bool not in kinds:
            raise self.error(name, f"must be {_kind_name(kinds)}, got a boolean")
        if float in kinds and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kinds):
            raise self.error(name, f"must be {_kind_name(kinds)}, got {type(value).__name__}")
        return value

    def number(
        self,
        name: str,
        default: float,
        low: float,
        high: float = float("inf"),
        low_open: bool = False,
    ) -> float:
        value = self.get(name, float, default)
        # TOML allows nan and inf; neither is a usable size, rate or weight.
        if not math.isfinite(value) or (value <= low if low_open else value < low) or value > high:
            bound = f"> {low}" if low_open else f">= {low}"
            upper = "" if high == float("inf") else f" and <= {high}"
            raise self.error(name, f"must be {bound}{upper}, got {value}")
        return value

    def integer(self, name: str, default: int, low: int, high: int | None = None) -> int:
        value = self.get(name, int, default)
        if value < low or (high is not None and value > high):
            upper = "" if high is None else f" and <= {high}"
            raise self.error(name, f"must be an integer >= {low}{upper}, got {value}")
        return value

    def table(self, name: str) -> _Table:
        self.seen.add(name)
        return _Table(self.raw.get(name, {}), self.source, self.key(name))

    def done(self) -> None:
        unknown = sorted(set(self.raw) - self.seen)
        if unknown:
            raise self.error(unknown[0], "unknown key")


def _kind_name(kinds: tuple[type, ...]) -> str:
    names = {
        int: "an integer",
        float: "a number",
        str: "a string",
        bool: "a boolean",
        list: "a list",
        dict: "a table",
    }
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def parse_scenario(raw: dict[str, Any], source: str = "<memory>") -> Scenario:
    """Validate TOML-shaped data into a `Scenario` (the file loader and overrides both use this)."""
    top = _Table(raw, source, "")
    name = top.get("name", str, "scenario")
    seed = top.integer("seed", 1, 0, 2**63 - 1)
    description = top.get("description", str, "")
    layout = _parse_layout(top.table("layout"))
    fleet = _parse_fleet(top.table("fleet"))
    tasks = _parse_tasks(top.table("tasks"))
    planner = _parse_planner(top.table("planner"))
    uncertainty = _parse_uncertainty(top.table("uncertainty"))
    robot = _parse_robot(top.table("robot"))
    sim = _parse_sim(top.table("sim"))
    top.done()
    return Scenario(
        name=name,
        seed=seed,
        description=description,
        layout=layout,
        fleet=fleet,
        tasks=tasks,
        planner=planner,
        uncertainty=uncertainty,
        robot=robot,
        sim=sim,
        source=source,
    )


def _parse_layout(t: _Table) -> LayoutConfig | MapLayoutConfig:
    d = LayoutConfig()
    generator = t.get("generator", str, d.generator)
    if generator == "map":
        return _parse_map_layout(t)
    if generator != "grid":
        raise t.error("generator", f"unknown generator {generator!r} (known: grid, map)")
    floor = t.get("floor_m", list, list(d.floor_m))
    if len(floor) != 2 or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in floor
    ):
        raise t.error("floor_m", "must be [width, height] in metres")
    if not all(v > 0 and math.isfinite(v) for v in floor):
        raise t.error("floor_m", f"width and height must be finite and > 0, got {floor}")
    cell = t.number("cell_m", d.cell_m, 0.0, low_open=True)
    face = t.integer("face_cells", d.face_cells, 2, 1000)
    split = t.get("split_blocks", bool, d.split_blocks)
    specs = {}
    for kind in STATION_KINDS:
        sub = t.table(kind)
        default = getattr(d, kind)
        blocks = sub.integer("blocks", default.blocks, 1 if kind != "working" else 1)
        size = sub.integer("block_size", default.block_size, 1)
        areas = sub.get("areas", list, [])
        if areas and (len(areas) != blocks or not all(isinstance(a, str) and a for a in areas)):
            raise sub.error("areas", f"must list {blocks} non-empty names, one per block")
        if len(set(areas)) != len(areas):
            raise sub.error("areas", "names must be unique")
        if size > face and not split:
            raise sub.error(
                "block_size",
                f"{size} stations do not fit a street face of "
                f"{face} cells (layout.face_cells); set layout.split_blocks = true",
            )
        sub.done()
        specs[kind] = BlockSpec(blocks, size, tuple(areas))
    all_areas = [a for s in specs.values() for a in s.areas]
    if len(set(all_areas)) != len(all_areas):
        raise t.error("areas", "area names must be unique across station kinds")
    t.done()
    return LayoutConfig(
        floor_m=(float(floor[0]), float(floor[1])),
        cell_m=cell,
        face_cells=face,
        split_blocks=split,
        generator=generator,
        **specs,
    )


def _parse_map_layout(t: _Table) -> MapLayoutConfig:
    d = MapLayoutConfig()
    path = t.get("map", str, "")
    if not path:
        raise t.error("map", 'is required with generator = "map" (the grid map file)')
    lanes = t.integer("lanes_per_cell", d.lanes_per_cell, 1, 2)
    out = MapLayoutConfig(
        map=_beside(t.source, path),
        cell_m=t.number("cell_m", d.cell_m, 0.0, low_open=True),
        lanes_per_cell=lanes,
        open_pitch=t.integer("open_pitch", d.open_pitch, 2, 100),
        robot_stations=t.get("robot_stations", str, d.robot_stations),
        symbols=_parse_symbols(t.table("symbols")),
    )
    if out.robot_stations not in ROBOT_STATION_SOURCES:
        raise t.error(
            "robot_stations",
            f'must be "symbols" (robot homes drawn on the map) or '
            f'"free" (free cells beside lanes), got {out.robot_stations!r}',
        )
    t.done()
    return out


def _parse_symbols(t: _Table) -> dict[str, str]:
    symbols = dict(DEFAULT_SYMBOLS)
    for symbol in t.raw:
        meaning = t.get(symbol, str, "")
        if len(symbol) != 1 or symbol.isspace() or not symbol.isprintable():
            raise t.error(symbol, "a map symbol is one printable, non-blank character")
        if meaning not in SYMBOL_MEANINGS:
            raise t.error(symbol, f"must be one of {', '.join(SYMBOL_MEANINGS)}, got {meaning!r}")
        symbols[symbol] = meaning
    t.done()
    return symbols


def _beside(source: str, path: str) -> str:
    """`path` as written in scenario file `source`: relative to that file's folder, resolved (so
    the scenario still finds it once rebuilt from its dictionary, e.g. in a sweep worker)."""
    if Path(path).is_absolute() or not Path(source).is_file():
        return path
    return str((Path(source).parent / path).resolve())


_ROW_COL = re.compile(r"^\s*(\d+)\s*:\s*(\d+)\s*$")


def read_task_file(path: str | Path) -> tuple[TaskSpec, ...]:
    """Fixed tasks from a CSV file `publish,pickup,working` (a header line of those names is
    optional): pickup and working are station names, a working area, or a map position
    `row:col` (written back as "row:col", the name of a map floor's station there)."""
    source = str(path)
    try:
        with Path(path).open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except OSError as exc:
        raise InputError(source, "", f"cannot read task file: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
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
        if not publish.isdigit():
            raise InputError(
                source,
                f"line {line}:col 1",
                f"publish must be a whole number of control steps >= 0, got {publish!r}",
            )
        for col, value in ((2, pickup), (3, working)):
            if not value:
                raise InputError(source, f"line {line}:col {col}", "empty station")
        tasks.append(TaskSpec(int(publish), _station_ref(pickup), _station_ref(working)))
    if not tasks:
        raise InputError(source, "", "the task file holds no tasks")
    return tuple(tasks)


def _station_ref(text: str) -> str:
    match = _ROW_COL.match(text)
    return f"{int(match.group(1))}:{int(match.group(2))}" if match else text


def _parse_fleet(t: _Table) -> FleetConfig:
    d = FleetConfig()
    robots = t.integer("robots", d.robots, 1)
    start = t.get("start", (str, list), d.start)
    if isinstance(start, str):
        if start != "spread":
            raise t.error(
                "start", f'must be "spread" or a list of robot station names, got {start!r}'
            )
    else:
        if len(start) != robots:
            raise t.error("start", f"lists {len(start)} stations for {robots} robots")
        if not all(isinstance(s, str) for s in start) or len(set(start)) != len(start):
            raise t.error("start", "must be distinct station names")
        start = tuple(start)
    t.done()
    return FleetConfig(robots=robots, start=start)


def _parse_tasks(t: _Table) -> TasksConfig:
    d = TasksConfig()
    count = t.integer("count", d.count, 0)
    frequency = t.number("frequency", d.frequency, 0.0, low_open=True)
    fixed_raw = t.get("fixed", list, [])
    task_file = t.get("file", str, "")
    if task_file and fixed_raw:
        raise t.error("file", "give the tasks either in a file or as a fixed list, not both")
    fixed = list(read_task_file(_beside(t.source, task_file))) if task_file else []
    for i, item in enumerate(fixed_raw):
        sub = _Table(item, t.source, f"{t.key('fixed')}[{i}]")
        publish = sub.integer("publish", 0, 0)
        pickup = sub.get("pickup", str, "")
        working = sub.get("working", str, "")
        if not pickup or not working:
            raise sub.error("pickup" if not pickup else "working", "is required")
        sub.done()
        fixed.append(TaskSpec(publish, pickup, working))
    if fixed:
        count = len(fixed)
    elif count < 1:
        raise t.error("count", "must be at least 1: a run without tasks has nothing to do")
    t.done()
    return TasksConfig(count=count, frequency=frequency, fixed=tuple(fixed))


def _parse_planner(t: _Table) -> PlannerConfig:
    d = PlannerConfig()
    out = PlannerConfig(
        k=t.integer("k", d.k, 1, 100),
        kh=t.number("kh", d.kh, 0.0),
        kl=t.number("kl", d.kl, 0.0),
        horizon=t.integer("horizon", d.horizon, 2, 1000),
        rolling=t.get("rolling", bool, d.rolling),
        reroute_threshold=t.number("reroute_threshold", d.reroute_threshold, 0.0),
        deadlock_steps=t.integer("deadlock_steps", d.deadlock_steps, 10),
        unjam_steps=t.integer("unjam_steps", d.unjam_steps, 1),
    )
    t.done()
    return out


def _parse_uncertainty(t: _Table) -> UncertaintyConfig:
    d = UncertaintyConfig()
    level = t.integer("level", 1, 0, 5)
    fm = t.get("fm", float, None)
    fc = t.get("fc", float, None)
    if fm is not None and not 0.0 <= fm <= 1.0:
        raise t.error("fm", f"must be a fraction in [0, 1], got {fm}")
    if fc is not None and not 0.0 < fc <= 1.0:
        raise t.error("fc", f"must be a probability in (0, 1], got {fc}")
    model = _choice(t, "model", DELAY_MODELS, d.model)
    duration = _choice(t, "delay_duration", DELAY_DURATIONS, d.delay_duration)
    link_model = _choice(t, "link_model", LINK_MODELS, d.link_model)
    delay_min = t.integer("delay_min", d.delay_min, 1)
    delay_max = t.integer("delay_max", d.delay_max, 1)
    if delay_max < delay_min:
        raise t.error("delay_max", f"must be >= delay_min ({delay_min}), got {delay_max}")
    out = UncertaintyConfig(
        level=level,
        fm=fm,
        fc=fc,
        model=model,
        delay_p=t.number("delay_p", d.delay_p, 0.0, high=1.0 if model == "bernoulli" else 50.0),
        delay_duration=duration,
        delay_min=delay_min,
        delay_max=delay_max,
        delay_mean=t.number("delay_mean", d.delay_mean, 0.0),
        delay_sd=t.number("delay_sd", d.delay_sd, 0.0),
        link_model=link_model,
        link_p=t.number("link_p", d.link_p, 0.0, high=1.0),
    )
    t.done()
    return out


def _choice(t: _Table, name: str, choices: tuple[str, ...], default: str) -> str:
    value = t.get(name, str, default)
    if value not in choices:
        raise t.error(name, f"must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _parse_robot(t: _Table) -> RobotConfig:
    d = RobotConfig()
    out = RobotConfig(
        length_m=t.number("length_m", d.length_m, 0.0, low_open=True),
        width_m=t.number("width_m", d.width_m, 0.0, low_open=True),
        max_speed=t.number("max_speed", d.max_speed, 0.0, low_open=True),
        accel=t.number("accel", d.accel, 0.0, low_open=True),
        decel=t.number("decel", d.decel, 0.0, low_open=True),
    )
    t.done()
    return out


def _parse_sim(t: _Table) -> SimConfig:
    d = SimConfig()
    control = t.number("control_step_s", d.control_step_s, 0.0, low_open=True)
    step = t.number("step_length_s", d.step_length_s, 0.0, high=control, low_open=True)
    substeps = control / step
    if abs(substeps - round(substeps)) > 1e-6:
        raise t.error(
            "step_length_s",
            f"must divide control_step_s ({control:g} s) into whole SUMO steps, got {step:g} s",
        )
    out = SimConfig(
        control_step_s=control,
        step_length_s=step,
        service_s=t.number("service_s", d.service_s, 0.0),
        max_steps=t.integer("max_steps", d.max_steps, 1, MAX_STEPS),
    )
    t.done()
    return out
