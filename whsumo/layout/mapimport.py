"""`import_map`: a commented scenario for a grid map, and what whsumo found on it.

The scenario has every knob written out with a comment, the map's own defaults filled in (the
Kiva header's agent count as the fleet, robots parked in the free cells when the map has no
robot homes, a robot body that fits a floor cell, a task rate in proportion to the fleet as in
the paper) and round-trips through `load_scenario`. The report counts cells, stations by kind,
lanes, junctions and sectors, lists dropped cells and warnings, and checks the five criteria;
`ImportReport.summary()` is what `whsumo import` prints. Building the floor is the check: a
map whsumo cannot use raises the `InputError` that names the file, line and column.
"""

from __future__ import annotations

import dataclasses
import os
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from whsumo.atomic import safe_name
from whsumo.config import (
    DEFAULT_SYMBOLS,
    MAX_STEPS,
    MAX_TASKS,
    MapLayoutConfig,
    Scenario,
    SimConfig,
    load_scenario,
    parse_scenario,
    resolve_scenario,
    to_dict,
)
from whsumo.errors import InputError
from whsumo.inputs import shown_path
from whsumo.layout.criteria import Check, check_all
from whsumo.layout.gridmap import read_map
from whsumo.layout.lorr import problem_summary, read_problem, uncertainty_table
from whsumo.layout.mapfloor import MapLayout, build_map_layout
from whsumo.layout.twoway import TwoWayLayout, build_two_way_layout
from whsumo.schema import scenario_toml

PAPER_RATE = 5.0 / 1008  # the paper's tasks per control step per robot
LANE_CELLS_PER_ROBOT = 8  # default fleet on free parking: light traffic


@dataclass(frozen=True)
class ImportReport:
    """A scenario for a map (`scenario_toml`, also parsed as `scenario`) and what it holds."""

    map_path: Path
    map_format: str
    map_size: tuple[int, int]  # rows, columns
    scenario_toml: str
    scenario: Scenario
    layout: MapLayout | TwoWayLayout
    seconds: float
    criteria: tuple[Check, ...]
    notes: tuple[str, ...]

    @property
    def cells(self) -> int:
        return self.layout.n_cells

    @property
    def stations(self) -> dict[str, int]:
        return {k: len(self.layout.stations_of_kind(k)) for k in ("robot", "task", "working")}

    @property
    def lanes(self) -> int:
        return len(self.layout.links)

    @property
    def junctions(self) -> int:
        return len(self.layout.junctions)

    @property
    def sectors(self) -> int:
        return len(self.layout.sectors)

    @property
    def dropped(self) -> tuple[tuple[int, int], ...]:
        return self.layout.dropped

    @property
    def warnings(self) -> tuple[str, ...]:
        return self.layout.warnings

    def summary(self) -> str:
        """Lines for a terminal: what was found, criteria, dropped cells, notes."""
        lay = self.layout
        width, height = lay.floor_m
        rows, cols = self.map_size
        s = self.stations
        if isinstance(lay, TwoWayLayout):
            per = "two-way: every free map cell, moves both ways"
            roads = f"  goal cells: {len(lay.goal_cells)}, sectors: {self.sectors}"
        else:
            roads = f"  lanes: {self.lanes}, junctions: {self.junctions}, sectors: {self.sectors}"
            per = "one one-way lane" if lay.lanes_per_cell == 1 else "a lane each way"
            per += " per map cell"
        lines = [
            f"{shown_path(self.map_path)}: {self.map_format} map, {rows} x {cols} cells, read in "
            f"{self.seconds:.2f} s",
            f"  floor: {width:g} m x {height:g} m, {self.cells} cells of {lay.cell_m:g} m ({per})",
            f"  stations: {s['robot']} robot, {s['task']} task, {s['working']} working; "
            f"robots: {self.scenario.fleet.robots}; task model: {self.scenario.tasks.model}",
            roads,
            "  dropped cells: " + (_cells(self.dropped) if self.dropped else "none"),
        ]
        for check in self.criteria:
            mark = check.mark
            lines.append(f"  {mark} {check.name}" + (f": {check.reason}" if check.reason else ""))
        lines += [f"  warning: {w}" for w in self.warnings]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


# scenario keys -> the `whsumo import` option that sets them
IMPORT_FLAGS = {
    "layout.cell_m": "--cell-m",
    "layout.lanes_per_cell": "--lanes-per-cell",
    "layout.robot_stations": "--robot-stations",
    "layout.symbols": "--symbols",
    "layout.floor": "--floor",
    "tasks.model": "--task-model",
    "fleet.robots": "--robots",
}
FIELD_MODELS = ("errands", "kiva")  # the field's task models: their maps are two-way floors
KIVA_STEPS = 1000  # RHCR's runs of its kiva model are 1000 steps long
LORR_STEPS = 5000  # a League of Robot Runners evaluation run's length


def import_map(
    map_path: str | Path,
    robots: int | None = None,
    symbols: dict[str, str] | None = None,
    *,
    scenario_path: str | Path | None = None,
    lanes_per_cell: int = 1,
    robot_stations: str | None = None,
    cell_m: float = 1.0,
    name: str | None = None,
    floor: str | None = None,
    task_model: str = "paper",
) -> ImportReport:
    """Read `map_path` and write a scenario for it (see the module docstring).

    `symbols` adds to or overrides the default symbol table; `scenario_path` is where the
    scenario will be written (the map path in it is relative to that file's folder);
    `robot_stations` None means "symbols" when the map has robot homes, else "free";
    `floor` "one-way" or "two-way" (None: two-way for the field's task models, else one-way);
    `task_model` "paper", "errands" or "kiva" (`[tasks] model`).
    """
    if floor is None:
        floor = "two-way" if task_model in FIELD_MODELS else "one-way"
    if floor == "two-way":
        return _import_two_way(
            Path(map_path), robots, symbols, scenario_path, cell_m, name, task_model
        )
    started = time.perf_counter()
    map_path = Path(map_path)
    options = {"cell_m": cell_m, "lanes_per_cell": lanes_per_cell, "symbols": symbols or {}}
    _draft(
        {
            "layout": {"generator": "map", "map": str(map_path), **options},
            "tasks": {"model": task_model},
        },
        robots,
    )
    table: dict[str, str] = dict(DEFAULT_SYMBOLS)
    table.update(symbols or {})
    grid = read_map(map_path, comments="#" not in table)
    notes = []
    has_homes = any(table.get(ch) == "robot" for ch in grid.symbols())
    if robot_stations is None:
        robot_stations = "symbols" if has_homes else "free"
        if not has_homes:
            notes.append(
                "the map has no robot homes: idle robots park in the free cells "
                'beside the lanes (robot_stations = "free")'
            )
    name = name or safe_name(map_path.stem)
    layout_raw = {
        "generator": "map",
        "map": str(map_path.resolve()),
        "cell_m": cell_m,
        "lanes_per_cell": lanes_per_cell,
        "robot_stations": robot_stations,
        "symbols": dict(symbols or {}),
    }
    # Every option is checked against its declaration before the floor is built.
    draft = _draft({"name": name, "layout": layout_raw}, robots)
    if not isinstance(draft.layout, MapLayoutConfig):  # the draft names generator "map"
        raise TypeError(f"an import drafted a {type(draft.layout).__name__}, not a map layout")
    layout = build_map_layout(draft.layout, source=shown_path(map_path), name=name)
    homes = len(layout.stations_of_kind("robot"))
    if robots is None:
        robots = _default_robots(grid.header.get("agents"), homes, layout, robot_stations)
        if grid.header.get("agents") and robots != grid.header["agents"]:
            notes.append(
                f"the map header asks for {grid.header['agents']} agents, the floor "
                f"has {homes} robot stations: fleet.robots = {robots}"
            )
    scenario_dir = Path(scenario_path).resolve().parent if scenario_path else None
    written_map = (
        os.path.relpath(map_path.resolve(), scenario_dir) if scenario_dir else str(map_path)
    )
    if not _is_utf8(written_map):
        raise InputError(
            shown_path(map_path),
            "",
            f"the scenario would name the map as {shown_path(written_map)}, which is not "
            "UTF-8 text and so cannot stand in a TOML file; rename the folder or write the "
            "scenario beside the map",
        )
    used = {ch: table[ch] for ch in sorted(grid.symbols()) if ch in table}
    counts = {k: len(layout.stations_of_kind(k)) for k in ("robot", "task", "working")}
    data = _scenario_data(
        name, layout_raw, robots, cell_m / lanes_per_cell, map_path.name, task_model
    )
    data["layout"].update(map=written_map, symbols=used)
    text = scenario_toml(
        data,
        header=[
            f"whsumo scenario for a {grid.format} map of {grid.height} x {grid.width} cells, "
            "written by `whsumo import`.",
            "Every key below is a knob; removing one gives its default (docs/scenario-keys.md).",
            f"Found: {counts['robot']} robot, {counts['task']} task, {counts['working']} "
            "working stations.",
        ],
        notes=_notes(used, overrides=dict(symbols or {})),
    )
    scenario = _parse_text(text, scenario_path, map_path)
    checks = tuple(check_all(layout, robots))
    return ImportReport(
        map_path=map_path,
        map_format=grid.format,
        map_size=(grid.height, grid.width),
        scenario_toml=text,
        scenario=scenario,
        layout=layout,
        seconds=time.perf_counter() - started,
        criteria=checks,
        notes=tuple(notes),
    )


def symbols_option(text: str, source: str = "--symbols") -> dict[str, str]:
    """`r=working,x=blocked` (what `whsumo import --symbols` takes) as a symbol table; each
    meaning is checked when the scenario is parsed."""
    out: dict[str, str] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        symbol, sep, meaning = item.partition("=")
        if not sep or len(symbol) != 1 or not meaning:
            raise InputError(
                source,
                item,
                "expected SYMBOL=MEANING, e.g. r=working (one "
                "character, then travel, blocked, robot, task, working, east, west, "
                "north or south)",
            )
        out[symbol] = meaning.strip()
    return out


def _is_utf8(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # file-name bytes that are not UTF-8, held as surrogates
        return False
    return True


def _default_robots(agents: int | None, homes: int, layout: MapLayout, source: str) -> int:
    if agents:
        return max(1, min(agents, homes))
    if source == "free":
        lane_cells = sum(len(link.cells) for link in layout.links)
        return max(1, min(homes, lane_cells // LANE_CELLS_PER_ROBOT))
    return max(1, homes)


def _parse_text(text: str, scenario_path, map_path: Path, extra: dict | None = None) -> Scenario:
    """The written scenario as `load_scenario` will read it once saved at `scenario_path`."""
    raw = tomllib.loads(text)
    raw["layout"]["map"] = str(map_path.resolve())  # what the relative path there resolves to
    for section, values in (extra or {}).items():  # the other files named, resolved likewise
        for key in ("start_file", "file"):
            if values.get(key):
                raw[section][key] = str(Path(values[key]).resolve())
    return parse_scenario(raw, source=str(scenario_path) if scenario_path else "<import>")


def _draft(raw: dict, robots: int | None) -> Scenario:
    """The scenario the options ask for, before the floor is read: a bad option is named."""
    if robots is not None:
        raw = {**raw, "fleet": {"robots": robots}}
    try:
        return parse_scenario(raw, source="whsumo import")
    except InputError as exc:  # name the option that set the key
        raise InputError(IMPORT_FLAGS.get(exc.key, "--symbols"), exc.key, exc.reason) from None


def _scenario_data(
    name: str, layout: dict, robots: int, cell: float, map_name: str, task_model: str = "paper"
) -> dict:
    """The imported scenario as data: the map's own values, every other key its default."""
    tasks = min(MAX_TASKS, max(100, 3 * robots))
    steps = min(MAX_STEPS, max(SimConfig().max_steps, 20 * tasks))
    task_table: dict = {"model": task_model, "count": tasks}
    if task_model == "paper":
        task_table["frequency"] = round(max(0.05, robots * PAPER_RATE), 2)
    elif task_model == "kiva":  # a goal stream without end: as long as RHCR's runs
        steps = KIVA_STEPS
    raw = {
        "name": name,
        "description": f"imported from {map_name}",
        "layout": layout,
        "fleet": {"robots": robots},
        "tasks": task_table,
        # sized to a floor cell: one cell per control step
        "robot": {
            "length_m": _num(0.8 * cell),
            "width_m": _num(0.6 * cell),
            "max_speed": _num(cell),
            "accel": _num(cell),
            "decel": _num(1.5 * cell),
        },
        "sim": {"max_steps": steps},
    }
    return to_dict(_draft(raw, robots))


def _notes(used: dict[str, str], overrides: dict[str, str]) -> dict[str, str]:
    """Comments of the written scenario beyond the knobs' own: what each map symbol is."""
    notes = {
        "layout.map": "the grid map file, relative to this file's folder",
        "layout.symbols": "what a map symbol means: travel, blocked, robot, task, working, or "
        "a lane direction east/west/north/south",
        "robot": "the robot's body and drive, sized to a floor cell: one cell per control step",
    }
    for ch, meaning in used.items():
        note = _SYMBOL_NOTES.get((ch, meaning), "")
        notes[f"layout.symbols.{ch}"] = note if ch in overrides else f"(default) {note}".strip()
    return notes


_SYMBOL_NOTES = {
    (".", "travel"): "free floor",
    ("G", "travel"): "MovingAI passable",
    ("@", "blocked"): "obstacle, pod or wall",
    ("O", "blocked"): "MovingAI out of bounds",
    ("T", "blocked"): "MovingAI tree",
    ("W", "blocked"): "MovingAI water",
    ("e", "task"): "Kiva endpoint: a pick face beside a pod",
    ("r", "robot"): "robot home",
    ("S", "task"): "service point (a pick face); swamp in game maps: travel",
    ("E", "working"): "emitter: where goods leave",
    ("t", "task"): "whsumo task station",
    ("w", "working"): "whsumo working station",
    (">", "east"): "lane east",
    ("<", "west"): "lane west",
    ("^", "north"): "lane north",
    ("v", "south"): "lane south",
}


def _num(value: float) -> float:
    """A robot dimension to 6 significant digits (0.8 * 0.3 is 0.24, not 0.24000000000000002)."""
    return float(f"{value:.6g}")


def _cells(cells, limit: int = 10) -> str:
    shown = ", ".join(f"{r}:{c}" for r, c in cells[:limit])
    return f"{len(cells)} ({shown}{' ...' if len(cells) > limit else ''})"


def _import_two_way(
    map_path: Path,
    robots: int | None,
    symbols: dict[str, str] | None,
    scenario_path: str | Path | None,
    cell_m: float,
    name: str | None,
    task_model: str,
    extra: dict | None = None,
    notes: list[str] | None = None,
    header: list[str] | None = None,
) -> ImportReport:
    """`import_map` onto a two-way grid floor (`whsumo.layout.twoway`); `extra` holds the
    scenario tables a problem file adds (fleet start file, tasks, delays)."""
    started = time.perf_counter()
    notes = list(notes or [])
    layout_raw = {
        "generator": "map",
        "map": str(map_path.resolve()),
        "floor": "two-way",
        "cell_m": cell_m,
        "symbols": dict(symbols or {}),
    }
    name = name or safe_name(map_path.stem)
    draft = _draft({"name": name, "layout": layout_raw, "tasks": {"model": task_model}}, robots)
    if not isinstance(draft.layout, MapLayoutConfig):
        raise TypeError(f"an import drafted a {type(draft.layout).__name__}, not a map layout")
    grid = read_map(map_path, comments="#" not in draft.layout.symbols)
    layout = build_two_way_layout(draft.layout, source=shown_path(map_path), name=name)
    counts = {k: len(layout.stations_of_kind(k)) for k in ("robot", "task", "working")}
    task_file = bool(extra and extra.get("tasks", {}).get("file"))
    _check_task_model(layout, task_model, map_path, task_file)
    if robots is None:
        agents = grid.header.get("agents")
        robots = max(1, min(agents, counts["robot"]) if agents else counts["robot"])
        if agents and robots != agents:
            notes.append(
                f"the map header asks for {agents} agents, the floor has {counts['robot']} "
                f"robot homes: fleet.robots = {robots}"
            )
    scenario_dir = Path(scenario_path).resolve().parent if scenario_path else None

    def written(path: Path) -> str:
        text = os.path.relpath(path.resolve(), scenario_dir) if scenario_dir else str(path)
        if not _is_utf8(text):
            raise InputError(
                shown_path(path),
                "",
                f"the scenario would name this file as {shown_path(text)}, which is not UTF-8 "
                "text and so cannot stand in a TOML file; write the scenario beside it",
            )
        return text

    table: dict[str, str] = {**DEFAULT_SYMBOLS, **(symbols or {})}
    used = {ch: table[ch] for ch in sorted(grid.symbols()) if ch in table}
    data = _scenario_data(name, layout_raw, robots, cell_m, map_path.name, task_model)
    data["layout"].update(map=written(map_path), symbols=used)
    for section, values in (extra or {}).items():
        values = dict(values)
        for key in ("start_file", "file"):
            if values.get(key):
                values[key] = written(Path(values[key]))
        data.setdefault(section, {}).update(values)
    if task_model != "paper":
        data["tasks"].pop("frequency", None)
    if data["tasks"].get("file"):
        data["tasks"].pop("count", None)  # the file's count line is the count
    if data["fleet"].get("start_file"):
        data["fleet"].pop("start", None)
    text = scenario_toml(
        data,
        header=header
        or [
            f"whsumo scenario for a {grid.format} map of {grid.height} x {grid.width} cells on "
            "a two-way floor, written by `whsumo import`.",
            "Every key below is a knob; removing one gives its default (docs/scenario-keys.md).",
            f"Found: {counts['robot']} robot homes, {len(layout.goal_cells)} goal cells "
            f"({counts['task']} task, {counts['working']} working symbols).",
        ],
        notes=_notes(used, overrides=dict(symbols or {})),
    )
    scenario = _parse_text(text, scenario_path, map_path, extra)
    checks = tuple(check_all(layout, robots, scenario.fleet.start_file))
    return ImportReport(
        map_path=map_path,
        map_format=grid.format,
        map_size=(grid.height, grid.width),
        scenario_toml=text,
        scenario=scenario,
        layout=layout,
        seconds=time.perf_counter() - started,
        criteria=checks,
        notes=tuple(notes),
    )


def _check_task_model(
    layout: TwoWayLayout, task_model: str, map_path: Path, task_file: bool = False
) -> None:
    """Refuse a task model the floor has no places for (a task file names its own cells)."""
    task, working = (len(layout.stations_of_kind(k)) for k in ("task", "working"))
    if task_model == "paper" and not (task and working):
        raise InputError(
            shown_path(map_path),
            "tasks.model",
            f"the paper's task model needs task and working stations; the map has {task} and "
            f"{working} (try --task-model kiva or errands)",
        )
    if task_model != "paper" and not task_file and not layout.goal_cells:
        raise InputError(shown_path(map_path), "tasks.model", "the map has no goal cells")


def import_problem(
    problem_path: str | Path,
    *,
    scenario_path: str | Path | None = None,
    robots: int | None = None,
    name: str | None = None,
) -> tuple[ImportReport, list[str]]:
    """A scenario for a League of Robot Runners problem file (`whsumo.layout.lorr`): its map
    as a two-way floor, its starts (`fleet.start_file`), its tasks as errands
    (`tasks.file`, `reveal`), its delays as `[uncertainty]`; and the lines that say what was
    read and what whsumo does not model (`problem_summary`)."""
    problem = read_problem(problem_path)
    folder = Path(problem_path).resolve().parent
    mapping = uncertainty_table(problem.delays, problem.team_size, problem.source)
    extra = {
        "fleet": {"robots": problem.team_size, "start_file": str(folder / problem.agent_file)},
        "tasks": {
            "model": "errands",
            "file": str(folder / problem.task_file),
            "reveal": float(problem.reveal),
            "dwell_s": 0.0,
        },
        "uncertainty": dict(mapping.table),
        "sim": {"max_steps": LORR_STEPS},
    }
    if robots is not None:
        extra["fleet"]["robots"] = robots
    source = Path(problem_path)
    report = _import_two_way(
        folder / problem.map_file,
        robots if robots is not None else problem.team_size,
        None,
        scenario_path,
        1.0,
        name or safe_name(source.stem),
        "errands",
        extra=extra,
        header=[
            f"whsumo scenario for the League of Robot Runners problem {source.name}, written "
            "by `whsumo import`.",
            "Every key below is a knob; removing one gives its default (docs/scenario-keys.md).",
            f"Its map, agent and task files are named relative to this file; sim.max_steps is "
            f"{LORR_STEPS} (LoRR takes the run's length from its command line).",
        ],
    )
    return report, problem_summary(problem)


def load_problem(problem_path: str | Path) -> Scenario:
    """The scenario of a League of Robot Runners problem file, in memory (`whsumo run
    problem.json`): as `import_problem` would write it beside the problem file."""
    path = Path(problem_path)
    report, _ = import_problem(path, scenario_path=path.with_suffix(".toml"))
    return dataclasses.replace(report.scenario, source=str(path))


def read_scenario(value: str | Path) -> Scenario:
    """A scenario file, a shipped scenario's name, or a League of Robot Runners problem file
    (`.json`, read as `load_problem` does): what `run`, `validate`, `export` and `sweep` take."""
    if str(value).lower().endswith(".json"):
        return load_problem(value)
    return load_scenario(resolve_scenario(value) if isinstance(value, str) else value)
