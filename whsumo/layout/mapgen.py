"""Grid maps drawn by code: the Kiva-style fulfilment floor and the open sortation floor of the
benchmarks, and any whsumo floor written out as a map (to read it back, or to edit by hand).

Each function returns the text of a map file: `kiva_map` and `sortation_map` in the formats
the field uses (Kiva-style with its `rows,cols` header, MovingAI), `floor_map` as a bare grid
in whsumo's own symbols (arrows for cells with one way on, `.` for junction cells with more,
stations r/t/w).
"""

from __future__ import annotations

from whsumo.layout.model import CellKind

ARROWS = {(1, 0): ">", (-1, 0): "<", (0, 1): "^", (0, -1): "v"}  # floor (dx, dy), y up
STATION_SYMBOL = {"robot": "r", "task": "t", "working": "w"}


def kiva_map(pod_rows: int = 8, left: int = 11, right: int = 12, home_blocks: int = 3) -> str:
    """A Kiva-style fulfilment floor: rows of pods (one deep, a pick face `e` above and below
    each), one-cell aisles between them, blocks of robot homes `r` (two wide) on both sides
    and working stations `w` on the side walls. The defaults give 33 x 46 cells."""
    homes = "rr." * home_blocks
    width = 1 + 1 + len(homes) + left + 1 + right + 1 + len(homes) + 1
    aisle = "@" + "." * (width - 2) + "@"
    rows = [aisle]
    for _ in range(pod_rows):
        for k in range(3):
            mid = "@" if k == 1 else "e"
            rows.append(f"w.{homes}{mid * left}.{mid * right}.{homes}w")
        rows.append(aisle)
    endpoints = sum(row.count("e") for row in rows)
    agents = sum(row.count("r") for row in rows)
    return "\n".join([f"{len(rows)},{width}", str(endpoints), str(agents), "5000", *rows]) + "\n"


def sortation_map(
    height: int = 140,
    width: int = 500,
    emitter_every: int = 4,
    chute_every: int = 8,
    chute_emitters: bool = False,
) -> str:
    """An open sortation-style floor (MovingAI format): walls around an open floor, emitters
    `E` (working stations) set into the left and right walls every `emitter_every` rows, and
    2 x 2 chutes `@` every `chute_every` cells with a service point `S` (a task station) on
    their upper side and, with `chute_emitters`, an emitter on their lower side too."""
    grid = [["." for _ in range(width)] for _ in range(height)]
    for c in range(width):
        grid[0][c] = grid[height - 1][c] = "@"
    for r in range(height):
        grid[r][0] = grid[r][width - 1] = "@"
    for r in range(2, height - 2, emitter_every):
        grid[r][0] = grid[r][width - 1] = "E"
    for r in range(4, height - 5, chute_every):
        for c in range(5, width - 5, chute_every):
            grid[r][c] = grid[r][c + 1] = "S"
            for dr in (1, 2):
                grid[r + dr][c] = grid[r + dr][c + 1] = "@"
            if chute_emitters:
                grid[r + 3][c] = grid[r + 3][c + 1] = "E"
    lines = ["".join(row) for row in grid]
    return "\n".join(["type octile", f"height {height}", f"width {width}", "map", *lines]) + "\n"


def floor_map(layout) -> str:
    """`layout` as a bare whsumo map, one map cell per floor cell: a cell with one way on an
    arrow in that direction, a cell with more (inside junctions) `.`, stations r/t/w,
    everything else `@`. Read back with lanes_per_cell = 1 it gives the same cells, moves,
    junctions and station counts (station names become map positions)."""
    bays = layout.kind == CellKind.BAY
    kind_of = {s.cell: s.kind for s in layout.stations}
    grid = [["@"] * layout.width_cells for _ in range(layout.height_cells)]
    for cell in range(layout.n_cells):
        x, y = int(layout.x[cell]), int(layout.y[cell])
        row = layout.height_cells - 1 - y
        if bays[cell]:
            grid[row][x] = STATION_SYMBOL[kind_of[cell]]
        else:
            nxt = [v for v in layout.graph.successors(cell) if not bays[v]]
            if len(nxt) == 1:
                step = (int(layout.x[nxt[0]]) - x, int(layout.y[nxt[0]]) - y)
                grid[row][x] = ARROWS[step]
            else:
                grid[row][x] = "."
    return "\n".join("".join(row) for row in grid) + "\n"


def aisle_map(height: int, width: int, block: int = 4, aisle: int = 2) -> str:
    """A warehouse of square pods between aisles two cells wide (MovingAI format): `block` x
    `block` pods (`@`) with pick faces on their upper and lower sides, aisles of `aisle`
    cells between them (where two cross, a junction of several cells). The pick faces of the
    leftmost pods are working stations `w`, of the rightmost robot homes `r`, of all others
    task stations `e`. A pod that would not fit whole before the walls is left out."""
    period = block + aisle
    pods_h, pods_w = (height - 2 - aisle) // period, (width - 2 - aisle) // period
    grid = [["@"] * width for _ in range(height)]
    for r in range(1, height - 1):
        for c in range(1, width - 1):
            (pod_r, i), (pod_c, j) = divmod(r - 1 - aisle, period), divmod(c - 1 - aisle, period)
            if not (0 <= pod_r < pods_h and 0 <= pod_c < pods_w and i < block and j < block):
                grid[r][c] = "."
            elif i in (0, block - 1) and 0 < j < block - 1:
                grid[r][c] = "w" if pod_c == 0 else "r" if pod_c == pods_w - 1 else "e"
    lines = ["".join(row) for row in grid]
    return "\n".join(["type octile", f"height {height}", f"width {width}", "map", *lines]) + "\n"
