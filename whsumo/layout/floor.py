"""`Layout`, the floor model: cell arrays, the directed move graph, stations, junctions, links
and the sector partition, with the queries the planner and the SUMO export ask of it.

The parts are the plain dataclasses of `whsumo.layout.model`; the sector partition comes from
`whsumo.layout.sectors`. Pure Python and numpy: no SUMO here.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from whsumo.layout.model import CellKind, Junction, Link, Station
from whsumo.layout.sectors import partition_sectors

__all__ = ["Layout"]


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
