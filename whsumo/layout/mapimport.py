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
    parse_scenario,
    to_dict,
)
from whsumo.errors import InputError
from whsumo.inputs import shown_path
from whsumo.layout.criteria import Check, check_all
from whsumo.layout.gridmap import read_map
from whsumo.layout.mapfloor import MapLayout, build_map_layout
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
    layout: MapLayout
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
        per = "one one-way lane" if lay.lanes_per_cell == 1 else "a lane each way"
        s = self.stations
        lines = [
            f"{shown_path(self.map_path)}: {self.map_format} map, {rows} x {cols} cells, read in "
            f"{self.seconds:.2f} s",
            f"  floor: {width:g} m x {height:g} m, {self.cells} cells of {lay.cell_m:g} m "
            f"({per} per map cell)",
            f"  stations: {s['robot']} robot, {s['task']} task, {s['working']} working; "
            f"robots: {self.scenario.fleet.robots}",
            f"  lanes: {self.lanes}, junctions: {self.junctions}, sectors: {self.sectors}",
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
    "fleet.robots": "--robots",
}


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
) -> ImportReport:
    """Read `map_path` and write a scenario for it (see the module docstring).

    `symbols` adds to or overrides the default symbol table; `scenario_path` is where the
    scenario will be written (the map path in it is relative to that file's folder);
    `robot_stations` None means "symbols" when the map has robot homes, else "free".
    """
    started = time.perf_counter()
    map_path = Path(map_path)
    options = {"cell_m": cell_m, "lanes_per_cell": lanes_per_cell, "symbols": symbols or {}}
    _draft({"layout": {"generator": "map", "map": str(map_path), **options}}, robots)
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
    data = _scenario_data(name, layout_raw, robots, cell_m / lanes_per_cell, map_path.name)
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


def _parse_text(text: str, scenario_path, map_path: Path) -> Scenario:
    """The written scenario as `load_scenario` will read it once saved at `scenario_path`."""
    raw = tomllib.loads(text)
    raw["layout"]["map"] = str(map_path.resolve())  # what the relative path there resolves to
    return parse_scenario(raw, source=str(scenario_path) if scenario_path else "<import>")


def _draft(raw: dict, robots: int | None) -> Scenario:
    """The scenario the options ask for, before the floor is read: a bad option is named."""
    if robots is not None:
        raw = {**raw, "fleet": {"robots": robots}}
    try:
        return parse_scenario(raw, source="whsumo import")
    except InputError as exc:  # name the option that set the key
        raise InputError(IMPORT_FLAGS.get(exc.key, "--symbols"), exc.key, exc.reason) from None


def _scenario_data(name: str, layout: dict, robots: int, cell: float, map_name: str) -> dict:
    """The imported scenario as data: the map's own values, every other key its default."""
    tasks = min(MAX_TASKS, max(100, 3 * robots))
    raw = {
        "name": name,
        "description": f"imported from {map_name}",
        "layout": layout,
        "fleet": {"robots": robots},
        "tasks": {"count": tasks, "frequency": round(max(0.05, robots * PAPER_RATE), 2)},
        # sized to a floor cell: one cell per control step
        "robot": {
            "length_m": _num(0.8 * cell),
            "width_m": _num(0.6 * cell),
            "max_speed": _num(cell),
            "accel": _num(cell),
            "decel": _num(1.5 * cell),
        },
        "sim": {"max_steps": min(MAX_STEPS, max(SimConfig().max_steps, 20 * tasks))},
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
