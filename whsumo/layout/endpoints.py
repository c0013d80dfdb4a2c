"""Where the field's task models put goals and robots on a floor: endpoint cells, map
locations and start cells.

The field's task models (errands of the League of Robot Runners, RHCR's kiva goals) name
cells, not stations. On a two-way floor the endpoint cells are the floor's `goal_cells` (map
symbols meaning "task" or "working") and a LoRR location `row*width+col` is a cell by the
floor's `cell_of_location`. On a one-way floor the endpoints are the task and working
stations (a robot reaches a goal there as it reaches a station), and on one read from a map a
location is the station at that map position, or else the drivable cell there.
`start_cells` says where each robot starts: at the locations of `fleet.start_file`, or at the
robot stations (`start_stations`). A two-way floor may carry more robots than home cells (RHCR
runs kiva.map's 192 homes with 200 robots): every home cell gets a robot, and the others start
on the endpoint cells, spread evenly over them in map order, then on the remaining cells alike.
"""

from __future__ import annotations

from whsumo.config import Scenario
from whsumo.errors import InputError
from whsumo.layout import start_stations
from whsumo.layout.floor import Layout
from whsumo.layout.lorr import read_agent_file
from whsumo.layout.model import CellKind


def goal_cells(layout: Layout) -> tuple[int, ...]:
    """The floor's endpoint cells, sorted: where random errands and kiva goals are drawn."""
    cells = getattr(layout, "goal_cells", None)
    if cells is None:
        cells = [s.cell for s in layout.stations if s.kind in ("task", "working")]
    return tuple(sorted(set(int(c) for c in cells)))


def location_cells(layout: Layout) -> dict[int, int] | None:
    """LoRR location -> cell of the floor, or None on a floor not read from a map."""
    found = getattr(layout, "cell_of_location", None)
    if found is not None:
        return dict(found)
    grid = getattr(layout, "grid", None)
    map_pos = getattr(layout, "map_pos", None)
    if grid is None or map_pos is None:
        return None
    out: dict[int, int] = {}
    for cell, (row, col) in enumerate(map_pos):
        if layout.kind[cell] != CellKind.BAY:
            out.setdefault(row * grid.width + col, cell)
    for station in layout.stations:  # a station's map position means the station
        row, col = map_pos[station.cell]
        out[row * grid.width + col] = station.cell
    return out


def cell_label(layout: Layout, cell: int) -> str:
    """A cell as a person finds it: the station there, else its map position row:col, else
    its floor position x,y."""
    station = layout.station_at_cell.get(cell)
    if station is not None:
        return station.name
    size = map_size(layout)
    locations = getattr(layout, "location_of_cell", None)
    if locations is not None and size is not None:
        row, col = divmod(int(locations[cell]), size[1])
        return f"{row}:{col}"
    map_pos = getattr(layout, "map_pos", None)
    if map_pos is not None:
        row, col = map_pos[cell]
        return f"{row}:{col}"
    return f"{int(layout.x[cell])},{int(layout.y[cell])}"


def map_size(layout: Layout) -> tuple[int, int] | None:
    """(height, width) of the map a floor was read from, or None."""
    height, width = getattr(layout, "map_height", None), getattr(layout, "map_width", None)
    if height is not None and width is not None:
        return int(height), int(width)
    grid = getattr(layout, "grid", None)
    return None if grid is None else (grid.height, grid.width)


def cell_of(
    cells: dict[int, int], size: tuple[int, int], location: int, source: str, where: str
) -> int:
    """The cell of LoRR `location`; `InputError` (file `source`, line `where`) when it is off
    the map or not a drivable cell of the floor."""
    height, width = size
    if location >= height * width:
        raise InputError(
            source,
            where,
            f"location {location} is off the map ({height} x {width}: 0..{height * width - 1})",
        )
    cell = cells.get(location)
    if cell is None:
        row, col = divmod(location, width)
        raise InputError(
            source, where, f"location {location} (map {row}:{col}) is no free cell of the floor"
        )
    return cell


def start_cells(layout: Layout, scenario: Scenario) -> list[int]:
    """The cell each robot starts at, robot 0 first: the first `fleet.robots` locations of
    `fleet.start_file` (distinct free cells), or the robot stations of `start_stations`."""
    robots = scenario.fleet.robots
    path = scenario.fleet.start_file
    homes = getattr(layout, "home_cells", None)
    if (
        not path
        and homes is not None
        and robots > len(homes)
        and isinstance(scenario.fleet.start, str)
    ):
        return _beyond_homes(layout, list(homes), robots)
    if not path:
        return [s.cell for s in start_stations(layout, scenario)][:robots]
    cells, size = location_cells(layout), map_size(layout)
    if cells is None or size is None:
        raise InputError(
            scenario.source, "fleet.start_file", "needs a floor read from a map (its locations)"
        )
    locations = read_agent_file(path)
    if len(locations) < robots:
        raise InputError(
            path, "", f"has {len(locations)} start locations for {robots} robots (fleet.robots)"
        )
    out: list[int] = []
    taken: dict[int, int] = {}
    for robot, location in enumerate(locations[:robots]):
        line = f"line {robot + 2}"
        cell = cell_of(cells, size, location, path, line)
        if cell in taken:
            raise InputError(path, line, f"robot {robot} starts where robot {taken[cell]} does")
        taken[cell] = robot
        out.append(cell)
    return out


def _beyond_homes(layout: Layout, homes: list[int], robots: int) -> list[int]:
    """Every home cell, then the endpoint cells, then the other cells, each taken evenly
    spread in map order, until every robot has a cell (see the module doc)."""
    cells = sorted(homes)
    for pool in (goal_cells(layout), range(layout.n_cells)):
        taken = set(cells)
        free = [c for c in pool if c not in taken]
        extra = min(robots - len(cells), len(free))
        cells += [free[(i * len(free)) // extra] for i in range(extra)] if extra else []
    return cells
