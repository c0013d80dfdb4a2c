"""Planner cells <-> SUMO places: for every cell its lane and [start, end] interval along it.

The planner moves robots between cells of `cell_m`; SUMO has nodes only at junctions. A LANE cell
maps to the one lane of its link's edge and the interval of lane positions its square covers; a
JUNCTION cell to its SUMO junction id; a BAY cell (a station) to its parkingArea and, through its
access cell, to the lane and interval the robot stops on. Intervals come from the built net
(each cell centre projected onto its lane), not from assumptions about how netconvert cuts lanes;
a centre farther than a quarter cell from its lane, or a cell its lane covers less than 0.9 of,
is an error. `cell_map` builds the map from
a sumolib net, `write_cell_map`/`read_cell_map` store it as `cellmap.csv` in an export.
"""

from __future__ import annotations

import bisect
import csv
from dataclasses import dataclass, field
from pathlib import Path

from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.net.ids import lane_id, node_id

CELLMAP_FILE = "cellmap.csv"
_COLUMNS = ("cell", "x", "y", "kind", "lane", "start", "end", "junction", "parking_area")


@dataclass(frozen=True)
class CellPlace:
    """Where one cell is in SUMO; empty strings mean "not applicable" for this kind of cell."""

    cell: int
    kind: str
    lane: str = ""
    start: float = 0.0
    end: float = 0.0
    junction: str = ""
    parking_area: str = ""
    x: int = 0  # the cell's grid column and row on the floor
    y: int = 0

    @property
    def centre(self) -> float:
        """The lane position of the cell's centre."""
        return 0.5 * (self.start + self.end)


@dataclass(frozen=True)
class CellMap:
    """Every cell's SUMO place (`places[cell]`), plus lane position -> cell lookups."""

    places: tuple[CellPlace, ...]
    _by_lane: dict[str, tuple[list[float], list[int]]] = field(
        default_factory=dict, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        by_lane: dict[str, list[tuple[float, int]]] = {}
        for place in self.places:
            if place.kind == "lane":
                by_lane.setdefault(place.lane, []).append((place.start, place.cell))
        for lane, items in by_lane.items():
            items.sort()
            self._by_lane[lane] = ([s for s, _ in items], [c for _, c in items])

    def __getitem__(self, cell: int) -> CellPlace:
        return self.places[cell]

    def __len__(self) -> int:
        return len(self.places)

    def lane_cells(self, lane: str) -> list[int]:
        """The LANE cells of `lane` in travel order."""
        return list(self._by_lane.get(lane, ((), ()))[1])

    def cell_at(self, lane: str, pos: float) -> int:
        """The LANE cell that covers position `pos` on `lane`, or -1 (e.g. an internal lane)."""
        entry = self._by_lane.get(lane)
        if entry is None:
            return -1
        starts, cells = entry
        k = bisect.bisect_right(starts, pos) - 1
        return cells[max(k, 0)]

    def front_cell(self, lane: str, front: float, eps: float) -> int:
        """Like `cell_at` for a robot's front, except that a front within `eps` past a cell
        boundary still belongs to the cell behind (a robot stopped at the end of cell c, its
        authority, stands in c); -1 off the lane cells."""
        entry = self._by_lane.get(lane)
        if entry is None:
            return -1
        starts, cells = entry
        k = bisect.bisect_left(starts, front - eps) - 1
        return cells[max(k, 0)]


def cell_map(layout: Layout, net) -> CellMap:
    """The cell map of `layout` on `net`, a `sumolib.net.Net` read from its exported .net.xml."""
    from sumolib.geomhelper import polygonOffsetAndDistanceToPoint

    half = 0.5 * layout.cell_m
    places: list[CellPlace | None] = [None] * layout.n_cells
    for link in layout.links:
        lane = net.getLane(lane_id(link.id))
        shape, length = lane.getShape(), lane.getLength()
        for cell in link.cells:
            centre = layout.centre_m(cell)
            pos, distance = polygonOffsetAndDistanceToPoint(centre, shape)
            if distance > 0.5 * half or pos < 0:
                raise InputError(
                    layout.name,
                    "layout",
                    f"cell {cell} at {centre} lies "
                    f"{distance:.3f} m off its lane {lane.getID()}: the net's "
                    "geometry does not match the floor",
                )
            start, end = max(pos - half, 0.0), min(pos + half, length)
            if end - start < 0.9 * layout.cell_m:
                # a robot there would be seen in the next cell: the junction's SUMO shape cuts
                # into the cell (junctions of cells in a row), so refuse rather than misplace
                raise InputError(
                    layout.name,
                    "layout",
                    f"cell {cell} at {centre} covers only "
                    f"{end - start:.3f} m of its lane {lane.getID()}: the net's "
                    "junction shape does not match the floor",
                )
            places[cell] = _place(
                layout, cell, "lane", lane.getID(), round(start, 4), round(end, 4)
            )
    for junction in layout.junctions:
        for cell in junction.cells:
            places[cell] = _place(layout, cell, "junction", junction=node_id(junction.id))
    for station in layout.stations:
        access = places[station.access]
        assert access is not None, "a station's access cell is a lane cell"
        places[station.cell] = _place(
            layout,
            station.cell,
            "bay",
            access.lane,
            access.start,
            access.end,
            parking_area=station.sumo_id,
        )
    found = [p for p in places if p is not None]
    if len(found) < len(places):
        missing = [i for i, p in enumerate(places) if p is None]
        raise InputError(
            layout.name,
            "layout",
            f"{len(missing)} cells (first {missing[0]}) are on no link, junction or station",
        )
    return CellMap(tuple(found))


def write_cell_map(cells: CellMap, path: Path) -> None:
    """cellmap.csv: one row per cell with its grid x, y, kind and SUMO place."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(_COLUMNS)
        for place in cells.places:
            writer.writerow(
                [
                    place.cell,
                    place.x,
                    place.y,
                    place.kind,
                    place.lane,
                    _fmt(place.start),
                    _fmt(place.end),
                    place.junction,
                    place.parking_area,
                ]
            )


def read_cell_map(path: str | Path) -> CellMap:
    """The cell map stored in an export's cellmap.csv."""
    places = []
    with Path(path).open(newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            places.append(
                CellPlace(
                    int(row["cell"]),
                    row["kind"],
                    row["lane"],
                    float(row["start"] or 0),
                    float(row["end"] or 0),
                    row["junction"],
                    row["parking_area"],
                    int(row["x"]),
                    int(row["y"]),
                )
            )
    places.sort(key=lambda p: p.cell)
    return CellMap(tuple(places))


def _place(
    layout: Layout,
    cell: int,
    kind: str,
    lane: str = "",
    start: float = 0.0,
    end: float = 0.0,
    junction: str = "",
    parking_area: str = "",
) -> CellPlace:
    """The place of `cell`, with its grid column and row on the floor."""
    x, y = int(layout.x[cell]), int(layout.y[cell])
    return CellPlace(cell, kind, lane, start, end, junction, parking_area, x, y)


def _fmt(value: float) -> str:
    return f"{value:.4f}".rstrip("0").rstrip(".") or "0"
