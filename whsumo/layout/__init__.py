"""Layer 1, the floor: cells, lanes, stations, sectors, generators and the criteria checks.

`build_layout(scenario)` turns a validated scenario into a `Layout`; `validate_layout` runs every
criterion and raises a `CriterionError` naming the first that fails. Pure Python, no SUMO.
"""

from __future__ import annotations

from whsumo.config import MapLayoutConfig, Scenario
from whsumo.errors import CriterionError, InputError
from whsumo.layout.criteria import CRITERIA, Check, check_all
from whsumo.layout.floor import Layout
from whsumo.layout.grid import build_grid
from whsumo.layout.limits import check_cells
from whsumo.layout.mapfloor import MapLayout, build_map_layout
from whsumo.layout.model import CellKind, Junction, Link, Sector, Station
from whsumo.layout.twoway import TwoWayLayout, build_two_way_layout

__all__ = [
    "CRITERIA",
    "CellKind",
    "Check",
    "Junction",
    "Layout",
    "Link",
    "MapLayout",
    "Sector",
    "Station",
    "TwoWayLayout",
    "build_layout",
    "start_stations",
    "validate_layout",
]


def check_floor_size(scenario: Scenario) -> None:
    """Refuse, before building anything, a generated floor too large for this machine."""
    config = scenario.layout
    if isinstance(config, MapLayoutConfig):
        return  # a map's size is checked when its file is read (whsumo.layout.mapfloor)
    width = config.floor_m[0] / config.cell_m
    height = config.floor_m[1] / config.cell_m
    check_cells(
        width * height,
        scenario.source,
        "layout.floor_m",
        f"a floor of {width:.3g} x {height:.3g} cells of {config.cell_m:g} m",
        "use a larger layout.cell_m or a smaller floor",
    )


def build_layout(scenario: Scenario) -> Layout:
    """The floor of `scenario`, with station names checked against the fleet and task list:
    `generator = "grid"` draws one, `generator = "map"` reads a grid map (a `MapLayout`, or a
    `TwoWayLayout` with `floor = "two-way"`)."""
    check_floor_size(scenario)
    config = scenario.layout
    layout: Layout
    if isinstance(config, MapLayoutConfig) and config.floor == "two-way":
        layout = build_two_way_layout(config, source=scenario.source, name=scenario.name)
    elif isinstance(config, MapLayoutConfig):
        layout = build_map_layout(config, source=scenario.source, name=scenario.name)
    else:
        layout = build_grid(config, source=scenario.source, name=scenario.name)
    _check_names(layout, scenario)
    return layout


def validate_layout(layout: Layout, scenario: Scenario) -> list[Check]:
    """All criteria; raises `CriterionError` for the first one that fails."""
    checks = check_all(layout, scenario.fleet.robots, scenario.fleet.start_file)
    for check in checks:
        if not check.ok:
            raise CriterionError(scenario.source, check.name, check.reason)
    return checks


def _check_names(layout: Layout, scenario: Scenario) -> None:
    if not isinstance(scenario.fleet.start, str):
        for name in scenario.fleet.start:
            station = layout.station_by_name.get(name)
            if station is None or station.kind != "robot":
                raise InputError(
                    scenario.source, "fleet.start", f"{name!r} is not a robot station of this floor"
                )
    areas = {s.area for s in layout.stations_of_kind("working")}
    for i, task in enumerate(scenario.tasks.fixed):
        pickup = layout.station_by_name.get(task.pickup)
        if pickup is None or pickup.kind != "task":
            raise InputError(
                scenario.source,
                f"tasks.fixed[{i}].pickup",
                f"{task.pickup!r} is not a task station of this floor",
            )
        working = layout.station_by_name.get(task.working)
        if task.working not in areas and (working is None or working.kind != "working"):
            raise InputError(
                scenario.source,
                f"tasks.fixed[{i}].working",
                f"{task.working!r} is neither a working station nor a working area",
            )


def start_stations(layout: Layout, scenario: Scenario) -> list[Station]:
    """The robot station each robot starts at, robot 0 first.

    "spread": robot i parks at robot station floor(i * n_robot_stations / robots), so the fleet
    is spread evenly over all robot stations; a list of names: those stations in order.
    """
    robots = scenario.fleet.robots
    start = scenario.fleet.start
    if not isinstance(start, str):
        try:
            return [layout.station_by_name[name] for name in start]
        except KeyError as exc:
            raise InputError(
                scenario.source, "fleet.start", f"{exc.args[0]!r} is not a station of this floor"
            ) from None
    pool = sorted(layout.stations_of_kind("robot"), key=lambda s: s.index)
    if robots > len(pool):
        raise InputError(
            scenario.source,
            "fleet.robots",
            f"{robots} robots but only {len(pool)} robot stations (criterion C1)",
        )
    return [pool[(i * len(pool)) // robots] for i in range(robots)]
