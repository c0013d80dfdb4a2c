"""The floor as the controller's parts read it: move lists, cell kinds, sectors and crossings.

`FloorIndex` is built once from a `Layout` and never changes: successors and predecessors of
every cell as plain tuples, which cells are bays and junctions, each cell's sector, the crossing
(exit-way, entryway) between two neighbouring sectors, each sector's road cells, the stations,
and per-goal distance tables inside a sector (reverse breadth-first search, cached). Every part
of the controller (allocation, routing, entryway reservation, motion coordination, K-step
redundancy) reads the same index instead of building its own, and so do the policies: the
index is frozen (tuples, read-only mappings and arrays, no attribute may be set), so nothing a
policy is given can change what another part reads.

On the paper's floors two neighbouring sectors meet at one crossing each way (`crossing`). The
tile sectors of a two-way grid floor meet at several; `crossings` keeps all of them and
`crossing_towards` picks one per route step: the one a robot reaches soonest on its way on.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import networkx as nx
import numpy as np

from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.plan.views import read_only_array


class FloorIndex:
    """Read-only lookups over one floor (see module doc)."""

    _frozen = False

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        n_cells = layout.n_cells
        graph = layout.graph
        self.succ = tuple(tuple(sorted(graph.successors(c))) for c in range(n_cells))
        self.pred = tuple(tuple(sorted(graph.predecessors(c))) for c in range(n_cells))
        self.is_bay: tuple[bool, ...] = tuple((layout.kind == CellKind.BAY).tolist())
        # The cells of intersections: robots never wait in one. A branch cell of a two-way
        # grid floor (kind JUNCTION, no `Junction`) is a road cell like any other.
        self.junction_cells = frozenset(
            c for j in layout.junctions for c in j.cells if layout.kind[c] == CellKind.JUNCTION
        )
        junction_of_cell = {c: j.id for j in layout.junctions for c in j.cells}
        self.junction_of_cell: Mapping[int, int] = MappingProxyType(junction_of_cell)
        # How many robots a junction may hold: a junction with a cycle inside (a roundabout)
        # keeps one cell free, so it can always turn; robots never wait inside one without
        # (a one-cell crossing of one-way lanes), so it may fill.
        self.junction_room = tuple(
            len(j.cells) - (0 if nx.is_directed_acyclic_graph(graph.subgraph(j.cells)) else 1)
            for j in layout.junctions
        )
        self.approach_of_cell: Mapping[int, int] = MappingProxyType(
            {
                p: junction_of_cell[c]
                for c in junction_of_cell
                for p in self.pred[c]
                if p not in junction_of_cell
            }
        )
        self.sector_of: tuple[int, ...] = tuple(layout.sector_of.tolist())
        self.sector_of_np = layout.sector_of.astype(np.int64)
        self.sector_graph = sectors = nx.freeze(layout.sector_graph())
        crossing = {(a, b): (d["exitway"], d["entryway"]) for a, b, d in sectors.edges(data=True)}
        self.crossing: Mapping[tuple[int, int], tuple[int, int]] = MappingProxyType(crossing)
        crossings: dict[tuple[int, int], list[tuple[int, int]]] = {}
        sector_of_cell = layout.sector_of
        for u, v in graph.edges:
            a, b = int(sector_of_cell[u]), int(sector_of_cell[v])
            if a != b and a >= 0 and b >= 0:
                crossings.setdefault((a, b), []).append((u, v))
        self.crossings: Mapping[tuple[int, int], tuple[tuple[int, int], ...]] = MappingProxyType(
            {pair: tuple(sorted(c)) for pair, c in crossings.items()}
        )
        self.entry_of_exit: Mapping[tuple[int, int], int] = MappingProxyType(
            {(x, b): e for (_, b), pairs in self.crossings.items() for x, e in reversed(pairs)}
        )
        self.exitways = tuple(frozenset(s.exitways) for s in layout.sectors)
        self.road_cells = tuple(
            frozenset(c for c in s.cells if not self.is_bay[c]) for s in layout.sectors
        )
        exit_of_entry = {e: x for x, e in crossing.values()}
        for pairs in self.crossings.values():
            for x, e in pairs:
                exit_of_entry.setdefault(e, x)
        self.exit_of_entry: Mapping[int, int] = MappingProxyType(exit_of_entry)
        exits_of_entry: dict[int, set[int]] = {}
        for pairs in self.crossings.values():
            for x, e in pairs:
                exits_of_entry.setdefault(e, set()).add(x)
        self.exits_of_entry: Mapping[int, frozenset[int]] = MappingProxyType(
            {e: frozenset(xs) for e, xs in exits_of_entry.items()}
        )
        self.cell_xy = tuple(zip(layout.x.tolist(), layout.y.tolist(), strict=True))
        n_sectors = len(layout.sectors)
        self.neighbours = tuple(tuple(sorted(sectors.successors(s))) for s in range(n_sectors))
        self.predecessors = tuple(tuple(sorted(sectors.predecessors(s))) for s in range(n_sectors))
        self.capacity = np.array([s.capacity for s in layout.sectors], dtype=float)
        self.station_cells = tuple(s.cell for s in layout.stations)
        self.robot_station_cells = frozenset(s.cell for s in layout.stations_of_kind("robot"))
        self.robot_station_array = np.array(sorted(self.robot_station_cells), dtype=np.int64)
        self._dist_cache: dict[int, Mapping[int, int]] = {}
        self._freeze()

    def _freeze(self) -> None:
        """No attribute may be set from now on, nor an array written (module doc)."""
        for name in ("sector_of_np", "capacity", "robot_station_array"):
            object.__setattr__(self, name, read_only_array(getattr(self, name)))
        object.__setattr__(self, "_frozen", True)

    def __setattr__(self, name: str, value: object) -> None:
        if self._frozen:
            raise AttributeError(f"FloorIndex is read-only: {name!r} cannot be set")
        object.__setattr__(self, name, value)

    @property
    def n_sectors(self) -> int:
        return len(self.exitways)

    def crossing_towards(
        self,
        sector: int,
        next_sector: int,
        cell: int,
        aim: tuple[float, float] | None = None,
        avoid: Callable[[int, int], bool] | None = None,
    ) -> tuple[int, int]:
        """The crossing (exit-way, entryway) from `sector` into `next_sector` for a robot that
        plans from `cell`: the one with the fewest moves to its exit-way plus the grid distance
        from its entryway to `aim` (x, y in cells: where the robot heads after), one that
        `avoid(exit_cell, entry)` says is in the way (a robot standing there) only when all
        are. The only crossing, when the two sectors meet at one."""
        pairs = self.crossings[(sector, next_sector)]
        if len(pairs) == 1:
            return pairs[0]
        best, best_key = pairs[0], None
        ax, ay = aim if aim is not None else (0.0, 0.0)
        xy = self.cell_xy
        for exit_cell, entry in pairs:
            moves = self.dist(exit_cell).get(cell)
            if moves is None:
                continue
            ahead = abs(xy[entry][0] - ax) + abs(xy[entry][1] - ay) if aim is not None else 0
            key = (avoid is not None and avoid(exit_cell, entry), moves + ahead, moves)
            if best_key is None or key < best_key:
                best, best_key = (exit_cell, entry), key
        return best

    def dist(self, goal: int) -> Mapping[int, int]:
        """Moves to `goal` from every road cell of its sector (reverse BFS, cached; read-only:
        every part and policy reads the same table)."""
        table = self._dist_cache.get(goal)
        if table is None:
            table = MappingProxyType(self.distances(goal, self.pred, self.sector_of, self.is_bay))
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
