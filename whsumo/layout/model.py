"""The floor model: cells, the directed move graph, stations, junctions, links and sectors.

A floor is a grid of square cells of `cell_m` metres. Three kinds of cell matter: LANE cells (one
way each: a lane is a chain of cells), JUNCTION cells (the cells of an intersection) and BAY cells
(a station: a dead-end cell beside a lane, entered from and left to its `access` lane cell, so a
parked robot never blocks traffic). `graph` holds every allowed one-cell move. A `Link` is a
directed street segment between two junctions (what becomes one SUMO edge); a `Sector` owns one
junction and the cells around it. The model is pure Python and numpy: no SUMO here.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import networkx as nx
import numpy as np


class CellKind(IntEnum):
    LANE = 0
    JUNCTION = 1
    BAY = 2


@dataclass(frozen=True)
class Station:
    """A place a robot parks: `kind` is robot/task/working, `index` counts within the kind."""

    name: str
    kind: str
    index: int
    area: str
    cell: int
    access: int

    @property
    def sumo_id(self) -> str:
        """The SUMO id: kind and index, e.g. robot_0007 (the human name goes in `name`)."""
        return f"{self.kind}_{self.index:04d}"


@dataclass(frozen=True)
class Junction:
    """An intersection: its cells and its centre in metres."""

    id: int
    cells: tuple[int, ...]
    centre: tuple[float, float]


@dataclass(frozen=True)
class Link:
    """A directed street segment: lane `cells` in travel order, from one junction to the next.

    `exit_cell` is the junction cell the lane is entered from, `entry_cell` the junction cell the
    lane's last cell moves into.
    """

    id: int
    from_junction: int
    to_junction: int
    cells: tuple[int, ...]
    exit_cell: int
    entry_cell: int


@dataclass(frozen=True)
class Sector:
    """One junction and the cells around it; entryways/exit-ways are its boundary cells."""

    id: int
    junction: int
    cells: tuple[int, ...]
    centre: tuple[float, float]
    entryways: tuple[int, ...]
    exitways: tuple[int, ...]

    @property
    def capacity(self) -> int:
        """Maximum robots the sector can hold: one per cell, so proportional to its area."""
        return len(self.cells)


class Layout:
    """A floor: cell arrays, move graph, stations, junctions, links and the sector partition.

    Build one with a generator (`whsumo.layout.grid.build_grid`) or by hand for tests; sectors
    are partitioned from the junctions and links unless `sector_of` is given.
    """

    def __init__(
        self,
        *,
        cell_m: float,
        size_cells: tuple[int, int],
        xy: list[tuple[int, int]],
        kinds: list[CellKind],
        moves: list[tuple[int, int]],
        stations: list[Station],
        junctions: list[Junction],
        links: list[Link],
        sector_of: list[int] | None = None,
        name: str = "floor",
    ) -> None:
        self.name = name
        self.cell_m = float(cell_m)
        self.width_cells, self.height_cells = size_cells
        self.x = np.array([p[0] for p in xy], dtype=np.int32)
        self.y = np.array([p[1] for p in xy], dtype=np.int32)
        self.kind = np.array([int(k) for k in kinds], dtype=np.int8)
        self.cell_at = {p: i for i, p in enumerate(xy)}
        self.graph = nx.DiGraph()
        self.graph.add_nodes_from(range(len(xy)))
        self.graph.add_edges_from(moves)
        self.stations = tuple(stations)
        self.station_by_name = {s.name: s for s in self.stations}
        self.station_at_cell = {s.cell: s for s in self.stations}
        self.junctions = tuple(junctions)
        self.links = tuple(links)
        self.link_of = np.full(len(xy), -1, dtype=np.int32)
        self.offset_in_link = np.full(len(xy), -1, dtype=np.int32)
        for link in self.links:
            for k, cell in enumerate(link.cells):
                self.link_of[cell] = link.id
                self.offset_in_link[cell] = k
        from whsumo.layout.sectors import partition_sectors  # local: sectors builds on model

        self.sectors, self.sector_of = partition_sectors(self, sector_of)

    @property
    def n_cells(self) -> int:
        return len(self.x)

    @property
    def floor_m(self) -> tuple[float, float]:
        return (round(self.width_cells * self.cell_m, 6), round(self.height_cells * self.cell_m, 6))

    def centre_m(self, cell: int) -> tuple[float, float]:
        """Centre of a cell in metres (x right, y up)."""
        return ((self.x[cell] + 0.5) * self.cell_m, (self.y[cell] + 0.5) * self.cell_m)

    def stations_of_kind(self, kind: str) -> list[Station]:
        return [s for s in self.stations if s.kind == kind]

    def area_stations(self, area: str) -> list[Station]:
        """Stations of a named area (a block), e.g. the lab's working area "w4"."""
        return [s for s in self.stations if s.area == area]

    def road_graph(self) -> nx.DiGraph:
        """The move graph without bays: where robots drive."""
        return self.graph.subgraph(np.flatnonzero(self.kind != CellKind.BAY).tolist())

    def sector_graph(self) -> nx.DiGraph:
        """Sectors as nodes; an edge a->b per boundary crossing, `distance` = centre to centre (m).

        Edge attributes: `distance`, `exitway` (cell in a), `entryway` (cell in b).
        """
        graph = nx.DiGraph()
        for sector in self.sectors:
            graph.add_node(sector.id, centre=sector.centre, capacity=sector.capacity)
        for u, v in self.graph.edges:
            a, b = int(self.sector_of[u]), int(self.sector_of[v])
            if a != b:
                ca, cb = self.sectors[a].centre, self.sectors[b].centre
                distance = float(np.hypot(ca[0] - cb[0], ca[1] - cb[1]))
                graph.add_edge(a, b, distance=distance, exitway=u, entryway=v)
        return graph
