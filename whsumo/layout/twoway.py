"""The field's grid floor (`[layout] floor = "two-way"`): every free map cell a cell, joined both
ways to its 4-adjacent free neighbours, stations drivable.

This is the floor model of the lifelong multi-agent path finding benchmarks (RHCR's Kiva maps,
the League of Robot Runners' warehouses): one robot per cell, a robot may wait anywhere, two
robots may not swap. Cells are numbered in map order (row 0 first, then by column), so cell ids
and the League's locations (`row * width + col`) sort alike; `cell_of_location` and
`location_of_cell` map between them. Floor positions are `x = col`, `y = height - 1 - row`.

Stations exist for the paper's task model: a robot station on every "robot" symbol (`r`), a task
station on every "task" symbol (`e`, `S`, `t`) and a working station on every "working" symbol
(`E`, `w`), each with `cell == access` (a road cell, not a bay: a robot served there stands in
the road and others drive round it). A cell is a JUNCTION when it has three or more neighbours
(a branch cell), else a LANE; there are no `Junction` objects and no links.

Sectors (`tile_sectors`): square tiles of `SECTOR_TILE` x `SECTOR_TILE` map cells, each tile's
free cells split into their connected pieces, one sector per piece (`merge_thin` joins pieces
one cell wide to a neighbour: measured, not better, so off). Two neighbouring sectors meet at
every free cell pair across their border, so they share several crossings: the planner keeps
all of them and a robot takes the one on its way (`whsumo.plan.floor_index`). On a connected
map the sector graph is strongly connected (every move has its reverse). docs/floors.md gives
the measurements behind the tile size.

The free cells outside the map's largest connected part cannot be reached; they are dropped with
a warning (a station among them refuses the map).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy import ndimage

from whsumo.config import MapLayoutConfig
from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.layout.gridmap import GridMap, read_map, symbol_list
from whsumo.layout.limits import check_cells
from whsumo.layout.model import CellKind, Station

SECTOR_TILE = 4  # map cells per side of a sector tile (chosen by measurement: docs/floors.md)
STATION_KINDS = ("robot", "task", "working")
DIRECTIONS = ("east", "west", "north", "south")
FOUR = ((0, 1), (0, -1), (1, 0), (-1, 0))  # (drow, dcol)

Pos = tuple[int, int]


class TwoWayLayout(Layout):
    """A `Layout` of a two-way grid floor, with the map positions and LoRR locations of its
    cells, its goal cells (task and working symbols) and home cells (robot symbols)."""

    def __init__(
        self,
        *,
        grid: GridMap,
        map_pos: list[Pos],
        goal_cells: tuple[int, ...],
        home_cells: tuple[int, ...],
        dropped: tuple[Pos, ...] = (),
        warnings: tuple[str, ...] = (),
        **parts,
    ) -> None:
        self.grid = grid
        self.map_height, self.map_width = grid.height, grid.width
        self.map_pos = map_pos
        self.lanes_per_cell = 1
        self.location_of_cell = np.array([r * grid.width + c for r, c in map_pos], dtype=np.int64)
        self.cell_of_location = {int(loc): i for i, loc in enumerate(self.location_of_cell)}
        self.goal_cells = goal_cells
        self.home_cells = home_cells
        self.dropped = dropped
        self.unused: tuple[Pos, ...] = ()
        self.warnings = warnings
        super().__init__(**parts)

    def map_position(self, cell: int) -> Pos:
        """The map row and column of a floor cell."""
        return self.map_pos[cell]

    def describe_cell(self, cell: int) -> str:
        r, c = self.map_pos[cell]
        return f"{r}:{c}"

    def map_cells_xy(self, cells) -> list[tuple[int, int]]:
        """Floor cell positions (x, y) of the given map positions (one floor cell each)."""
        return [(c, self.grid.height - 1 - r) for r, c in cells]


def build_two_way_layout(
    config: MapLayoutConfig,
    source: str = "<memory>",
    name: str = "floor",
    tile: int = SECTOR_TILE,
    merge_thin: bool = False,
) -> TwoWayLayout:
    """The two-way floor of the map `config.map` (see the module docstring); `tile` is the side
    of a sector tile in map cells, `merge_thin` joins one-cell-wide pieces to a neighbour."""
    grid = read_map(config.map, comments="#" not in config.symbols)
    check_cells(
        grid.height * grid.width,
        source,
        "layout.map",
        f"{grid.source}: a {grid.height} x {grid.width} map",
        "use a smaller map",
    )
    return two_way_layout(grid, config.symbols, config.cell_m, name, tile, source, merge_thin)


def two_way_layout(
    grid: GridMap,
    symbols: Mapping[str, str],
    cell_m: float = 1.0,
    name: str = "floor",
    tile: int = SECTOR_TILE,
    source: str = "<memory>",
    merge_thin: bool = False,
) -> TwoWayLayout:
    """The two-way floor of an already read `grid` with the symbol table `symbols`."""
    meaning = _meanings(grid, symbols, source)
    free = meaning != "blocked"
    free, dropped = _largest_part(free)
    stations_dropped = [p for p in dropped if meaning[p] in STATION_KINDS]
    if stations_dropped:
        r, c = stations_dropped[0]
        raise grid.error(
            r, c, "this station cannot be reached from the rest of the floor (walled off)"
        )
    if not free.any():
        raise InputError(grid.source, "", "the map has no free cell")
    rows, cols = np.nonzero(free)  # row-major: cells in map order
    n_cells = len(rows)
    index = np.full(free.shape, -1, dtype=np.int64)
    index[rows, cols] = np.arange(n_cells)
    moves, degree = _moves(index)
    height = grid.height
    xy = [(int(c), height - 1 - int(r)) for r, c in zip(rows, cols, strict=True)]
    kinds = [CellKind.JUNCTION if d >= 3 else CellKind.LANE for d in degree.tolist()]
    map_pos = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]
    stations, goal_cells, home_cells = _stations(grid, meaning, index, map_pos)
    sector_of = tile_sectors(index, tile, merge_thin)
    warnings: tuple[str, ...] = ()
    if dropped:
        warnings = (
            f"{grid.source}: {len(dropped)} free cells cannot be reached from the largest "
            f"connected part of the floor and are left out (first at {grid.at(*dropped[0])})",
        )
    return TwoWayLayout(
        grid=grid,
        map_pos=map_pos,
        goal_cells=goal_cells,
        home_cells=home_cells,
        dropped=tuple(dropped),
        warnings=warnings,
        cell_m=cell_m,
        size_cells=(grid.width, grid.height),
        xy=xy,
        kinds=kinds,
        moves=moves,
        stations=stations,
        junctions=[],
        links=[],
        sector_of=sector_of,
        name=name,
    )


def tile_sectors(index: np.ndarray, tile: int, merge_thin: bool = False) -> list[int]:
    """Each cell's sector: the connected pieces of the free cells of `tile` x `tile` map tiles,
    numbered in map order of their first cell. With `merge_thin`, a piece without a 2 x 2
    block of free cells (a one-cell-wide strip: two robots in it cannot pass each other) joins
    the neighbouring piece it shares the longest border with. `index` is the map's cell id per
    position (-1 for blocked)."""
    free = index >= 0
    height, width = free.shape
    labels = np.zeros(free.shape, dtype=np.int64)
    count = 0
    for r0 in range(0, height, tile):
        for c0 in range(0, width, tile):
            block = free[r0 : r0 + tile, c0 : c0 + tile]
            if not block.any():
                continue
            piece, n = ndimage.label(block)
            labels[r0 : r0 + tile, c0 : c0 + tile] = np.where(piece > 0, piece + count, 0)
            count += n
    if merge_thin:
        labels = _merge_thin(labels, count)
    # Renumber in map order of each piece's first cell (np.unique gives first occurrences).
    flat = labels[free]
    pieces, first = np.unique(flat, return_index=True)
    renumber = np.empty(len(pieces), dtype=np.int64)
    renumber[np.argsort(first)] = np.arange(len(pieces))
    return renumber[np.searchsorted(pieces, flat)].tolist()


def _merge_thin(labels: np.ndarray, count: int) -> np.ndarray:
    """`labels` (pieces 1..count, 0 blocked) with every thin piece joined to its neighbour of
    longest shared border (a thick one where it has one; ties to the lower label)."""
    same = labels[:-1, :-1]
    square = (
        (same > 0)
        & (labels[1:, :-1] == same)
        & (labels[:-1, 1:] == same)
        & (labels[1:, 1:] == same)
    )
    thick = np.zeros(count + 1, dtype=bool)
    thick[same[square]] = True
    border: dict[int, dict[int, int]] = {}
    for a, b in ((labels[:, :-1], labels[:, 1:]), (labels[:-1, :], labels[1:, :])):
        meet = (a > 0) & (b > 0) & (a != b)
        for u, v in zip(a[meet].tolist(), b[meet].tolist(), strict=True):
            border.setdefault(u, {}).setdefault(v, 0)
            border[u][v] += 1
            border.setdefault(v, {}).setdefault(u, 0)
            border[v][u] += 1
    parent = np.arange(count + 1)

    def find(x: int) -> int:
        while parent[x] != x:
            x = int(parent[x])
        return x

    for piece in range(1, count + 1):
        if thick[piece] or piece not in border:
            continue
        into = min(border[piece].items(), key=lambda kv: (not thick[kv[0]], -kv[1], kv[0]))[0]
        root, target = find(piece), find(into)
        if root != target:
            parent[root] = target
    roots = np.array([find(x) for x in range(count + 1)])
    return roots[labels]


def _meanings(grid: GridMap, symbols: Mapping[str, str], source: str) -> np.ndarray:
    """The meaning of every map position (an array of strings); arrows and unknown symbols are
    refused: a two-way floor has no lane directions."""
    present = grid.symbols()
    unknown = sorted(ch for ch in present if ch not in symbols)
    if unknown:
        ch = unknown[0]
        r, c = next((r, row.index(ch)) for r, row in enumerate(grid.rows) if ch in row)
        raise grid.error(
            r,
            c,
            f"unknown map symbol {ch!r} (declare it in [layout.symbols]: travel, "
            "blocked, robot, task or working)",
        )
    arrows = sorted(ch for ch in present if symbols[ch] in DIRECTIONS)
    if arrows:
        ch = arrows[0]
        r, c = next((r, row.index(ch)) for r, row in enumerate(grid.rows) if ch in row)
        raise InputError(
            source,
            "layout.floor",
            f'a floor = "two-way" has no lane directions, but {grid.source} draws '
            f"{symbol_list(arrows)} (first at {grid.at(r, c)}); declare them travel or use "
            'floor = "one-way"',
        )
    table = np.array([list(row) for row in grid.rows], dtype="<U1")
    out = np.empty(table.shape, dtype="<U8")
    for ch in present:
        out[table == ch] = symbols[ch]
    return out


def _largest_part(free: np.ndarray) -> tuple[np.ndarray, list[Pos]]:
    """The free cells of the largest 4-connected part, and the free positions outside it."""
    labels, count = ndimage.label(free)
    if count <= 1:
        return free, []
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    keep = labels == int(np.argmax(sizes))
    rows, cols = np.nonzero(free & ~keep)
    return keep, [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]


def _moves(index: np.ndarray) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Both moves between every two 4-adjacent free cells, and each cell's neighbour count."""
    tails: list[np.ndarray] = []
    heads: list[np.ndarray] = []
    right = (index[:, :-1] >= 0) & (index[:, 1:] >= 0)
    down = (index[:-1, :] >= 0) & (index[1:, :] >= 0)
    for a, b in ((index[:, :-1][right], index[:, 1:][right]), (index[:-1][down], index[1:][down])):
        tails += [a, b]
        heads += [b, a]
    tail = np.concatenate(tails)
    head = np.concatenate(heads)
    degree = np.bincount(tail, minlength=int(index.max()) + 1)
    order = np.lexsort((head, tail))
    moves = list(zip(tail[order].tolist(), head[order].tolist(), strict=True))
    return moves, degree


def _stations(
    grid: GridMap, meaning: np.ndarray, index: np.ndarray, map_pos: list[Pos]
) -> tuple[list[Station], tuple[int, ...], tuple[int, ...]]:
    """A station on every station symbol (named `row:col`, in the area of its symbol, counted
    per kind in map order), the goal cells (task and working) and the home cells (robot)."""
    stations: list[Station] = []
    by_kind: dict[str, list[int]] = {kind: [] for kind in STATION_KINDS}
    for kind in STATION_KINDS:
        rows, cols = np.nonzero((meaning == kind) & (index >= 0))
        for k, (r, c) in enumerate(zip(rows.tolist(), cols.tolist(), strict=True)):
            cell = int(index[r, c])
            stations.append(Station(f"{r}:{c}", kind, k, grid.rows[r][c], cell, cell))
            by_kind[kind].append(cell)
    goal_cells = tuple(sorted(by_kind["task"] + by_kind["working"]))
    return stations, goal_cells, tuple(by_kind["robot"])
