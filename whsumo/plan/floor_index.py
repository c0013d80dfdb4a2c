"""The floor as the controller's parts read it: move lists, cell kinds, sectors and crossings.

`FloorIndex` is built once from a `Layout` and never changes: successors and predecessors of
every cell as plain lists, which cells are bays and junctions, each cell's sector, the crossing
(exit-way, entryway) between two neighbouring sectors, each sector's road cells, the stations,
and per-goal distance tables inside a sector (reverse breadth-first search, cached). Every part
of the controller (allocation, routing, entryway reservation, motion coordination, K-step
redundancy) reads the same index instead of building its own.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind


class FloorIndex:
    """Read-only lookups over one floor (see module doc)."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        n_cells = layout.n_cells
        self.succ = [sorted(layout.graph.successors(c)) for c in range(n_cells)]
        self.pred = [sorted(layout.graph.predecessors(c)) for c in range(n_cells)]
        self.is_bay = (layout.kind == CellKind.BAY).tolist()
        self.junction_cells = frozenset(np.flatnonzero(layout.kind == CellKind.JUNCTION).tolist())
        self.junction_of_cell = {c: j.id for j in layout.junctions for c in j.cells}
        # How many robots a junction may hold: a junction with a cycle inside (a roundabout)
        # keeps one cell free, so it can always turn; robots never wait inside one without
        # (a one-cell crossing of one-way lanes), so it may fill.
        self.junction_room = [
            len(j.cells)
            - (0 if nx.is_directed_acyclic_graph(layout.graph.subgraph(j.cells)) else 1)
            for j in layout.junctions
        ]
        self.approach_of_cell = {
            p: self.junction_of_cell[c]
            for c in self.junction_of_cell
            for p in self.pred[c]
            if p not in self.junction_of_cell
        }
        self.sector_of = layout.sector_of.tolist()
        self.sector_of_np = layout.sector_of.astype(np.int64)
        self.sector_graph = graph = layout.sector_graph()
        self.crossing = {
            (a, b): (d["exitway"], d["entryway"]) for a, b, d in graph.edges(data=True)
        }
        self.exitways = [frozenset(s.exitways) for s in layout.sectors]
        self.road_cells = [
            frozenset(c for c in s.cells if not self.is_bay[c]) for s in layout.sectors
        ]
        self.exit_of_entry = {e: x for x, e in self.crossing.values()}
        self.neighbours = [sorted(graph.successors(s)) for s in range(len(layout.sectors))]
        self.predecessors = [sorted(graph.predecessors(s)) for s in range(len(layout.sectors))]
        self.capacity = np.array([s.capacity for s in layout.sectors], dtype=float)
        self.station_cells = [s.cell for s in layout.stations]
        self.robot_station_cells = frozenset(s.cell for s in layout.stations_of_kind("robot"))
        self.robot_station_array = np.array(sorted(self.robot_station_cells), dtype=np.int64)
        self._dist_cache: dict[int, dict[int, int]] = {}

    @property
    def n_sectors(self) -> int:
        return len(self.exitways)

    def dist(self, goal: int) -> dict[int, int]:
        """Moves to `goal` from every road cell of its sector (reverse BFS, cached)."""
        table = self._dist_cache.get(goal)
        if table is None:
            table = self.distances(goal, self.pred, self.sector_of, self.is_bay)
            self._dist_cache[goal] = table
        return table

    @staticmethod
    def distances(goal: int, pred, sector_of, is_bay) -> dict[int, int]:
        """Moves to `goal` from every road cell of its sector: a reverse breadth-first search
        over `pred` that stays in the goal's sector and never passes a bay."""
        sector = sector_of[goal]
        table = {goal: 0}
        frontier = [goal]
        d = 0
        while frontier:
            d += 1
            nxt = []
            for cell in frontier:
                for p in pred[cell]:
                    if p not in table and sector_of[p] == sector and not is_bay[p]:
                        table[p] = d
                        nxt.append(p)
            frontier = nxt
        return table
