"""The grid floor generator: two-way streets on a grid, station blocks on the street faces.

Geometry (cells; x right, y up; right-hand traffic):
- Vertical streets every `face_cells + 2` cells, horizontal streets every 4 cells; every street
  has two one-way lanes (a lane per direction), so two neighbouring sectors meet at exactly one
  entryway each way.
- Between two horizontal streets lies a pod row two cells deep: its lower row of bays faces the
  westbound lane below it, its upper row faces the eastbound lane above it. Each pod therefore has
  two faces of `face_cells` bays, each served by a one-way lane; bays are dead ends, so a parked
  robot never blocks a lane and a path between two stations never passes a third (C2).
- A junction is 2x2 cells driven anticlockwise (SW -> SE -> NE -> NW), a mini-roundabout: every
  approach reaches every exit, U-turn included, without two robots ever meeting head-on.
Placement: working blocks take the faces nearest the left and right walls (centre rows first),
robot blocks are spread evenly over the remaining faces, task blocks fill faces in row order.
The floor size and the block counts are parameters, so the same kind of warehouse can be made
at any scale; blocks that do not fit raise an `InputError` on `layout.*`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from whsumo.config import STATION_KINDS, LayoutConfig
from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind, Junction, Link, Station

POD_PITCH = 4  # horizontal street (2 lanes) + pod row (2 bay rows)
STREET_WIDTH = 2


@dataclass(frozen=True)
class Face:
    """A row of bay positions along one lane: bay (x, y) is entered from (x, access_y)."""

    column: int
    row: int
    upper: bool
    x0: int
    y: int
    access_y: int


def grid_dimensions(config: LayoutConfig) -> tuple[int, int, int, int]:
    """(width_cells, height_cells, pod columns, pod rows) of the floor."""
    width = int(math.floor(config.floor_m[0] / config.cell_m + 1e-6))
    height = int(math.floor(config.floor_m[1] / config.cell_m + 1e-6))
    pitch_x = config.face_cells + STREET_WIDTH
    return width, height, (width - STREET_WIDTH) // pitch_x, (height - STREET_WIDTH) // POD_PITCH


def build_grid(config: LayoutConfig, source: str = "<memory>", name: str = "floor") -> Layout:
    """Generate the floor described by `config` (see the module docstring for the geometry)."""
    width, height, columns, rows = grid_dimensions(config)
    if columns < 1 or rows < 1:
        raise InputError(
            source,
            "layout.floor_m",
            f"floor {config.floor_m[0]:g} x {config.floor_m[1]:g} m holds no street "
            f"grid at cell_m={config.cell_m:g} and face_cells={config.face_cells} "
            f"(needs at least {config.face_cells + 4} x 6 cells)",
        )
    pitch_x = config.face_cells + STREET_WIDTH
    used_w = columns * pitch_x + STREET_WIDTH
    used_h = rows * POD_PITCH + STREET_WIDTH
    ox, oy = (width - used_w) // 2, (height - used_h) // 2
    builder = _Builder()

    jx = [ox + i * pitch_x for i in range(columns + 1)]
    jy = [oy + j * POD_PITCH for j in range(rows + 1)]
    junction_id: dict[tuple[int, int], int] = {}
    for j, y in enumerate(jy):
        for i, x in enumerate(jx):
            sw = builder.cell(x, y, CellKind.JUNCTION)
            se = builder.cell(x + 1, y, CellKind.JUNCTION)
            ne = builder.cell(x + 1, y + 1, CellKind.JUNCTION)
            nw = builder.cell(x, y + 1, CellKind.JUNCTION)
            for a, b in ((sw, se), (se, ne), (ne, nw), (nw, sw)):
                builder.moves.append((a, b))
            junction_id[(i, j)] = len(builder.junctions)
            centre = ((x + 1) * config.cell_m, (y + 1) * config.cell_m)
            builder.junctions.append(Junction(len(builder.junctions), (sw, se, ne, nw), centre))

    def street(from_ij, to_ij, cells_xy, exit_xy, entry_xy):
        cells = [builder.cell(x, y, CellKind.LANE) for x, y in cells_xy]
        exit_cell, entry_cell = builder.cell_at[exit_xy], builder.cell_at[entry_xy]
        chain = [exit_cell, *cells, entry_cell]
        builder.moves.extend(zip(chain, chain[1:], strict=False))
        builder.links.append(
            Link(
                len(builder.links),
                junction_id[from_ij],
                junction_id[to_ij],
                tuple(cells),
                exit_cell,
                entry_cell,
            )
        )

    for j, y in enumerate(jy):
        for i in range(columns):
            xa, xb = jx[i], jx[i + 1]
            street(
                (i, j), (i + 1, j), [(x, y) for x in range(xa + 2, xb)], (xa + 1, y), (xb, y)
            )  # eastbound, lower lane
            street(
                (i + 1, j),
                (i, j),
                [(x, y + 1) for x in range(xb - 1, xa + 1, -1)],
                (xb, y + 1),
                (xa + 1, y + 1),
            )  # westbound, upper lane
    for i, x in enumerate(jx):
        for j in range(rows):
            ya, yb = jy[j], jy[j + 1]
            street(
                (i, j),
                (i, j + 1),
                [(x + 1, y) for y in range(ya + 2, yb)],
                (x + 1, ya + 1),
                (x + 1, yb),
            )  # northbound, right lane
            street(
                (i, j + 1),
                (i, j),
                [(x, y) for y in range(yb - 1, ya + 1, -1)],
                (x, yb),
                (x, ya + 1),
            )  # southbound, left lane

    faces = [
        Face(c, r, upper, jx[c] + 2, jy[r] + 2 + upper, jy[r] + 1 if not upper else jy[r + 1])
        for r in range(rows)
        for c in range(columns)
        for upper in (False, True)
    ]
    _place_stations(builder, config, faces, columns, rows, source)
    return Layout(
        cell_m=config.cell_m,
        size_cells=(width, height),
        xy=builder.xy,
        kinds=builder.kinds,
        moves=builder.moves,
        stations=builder.stations,
        junctions=builder.junctions,
        links=builder.links,
        name=name,
    )


class _Builder:
    def __init__(self) -> None:
        self.xy: list[tuple[int, int]] = []
        self.kinds: list[CellKind] = []
        self.cell_at: dict[tuple[int, int], int] = {}
        self.moves: list[tuple[int, int]] = []
        self.junctions: list[Junction] = []
        self.links: list[Link] = []
        self.stations: list[Station] = []

    def cell(self, x: int, y: int, kind: CellKind) -> int:
        if (x, y) in self.cell_at:
            return self.cell_at[(x, y)]
        self.cell_at[(x, y)] = len(self.xy)
        self.xy.append((x, y))
        self.kinds.append(kind)
        return len(self.xy) - 1


def _face_order(faces: list[Face], columns: int, rows: int) -> dict[str, list[Face]]:
    """Which faces each station kind gets, before counting: see the module docstring."""
    centre_row = (rows - 1) / 2
    by_wall = sorted(
        faces,
        key=lambda f: (
            min(f.column, columns - 1 - f.column),
            abs(f.row - centre_row),
            f.row,
            f.column,
            f.upper,
        ),
    )
    return {"working": by_wall, "row": faces}


def _place_stations(
    builder: _Builder, config: LayoutConfig, faces: list[Face], columns: int, rows: int, source: str
) -> None:
    face_len = config.face_cells
    need = {}
    for kind in STATION_KINDS:
        spec = getattr(config, kind)
        if config.split_blocks:
            need[kind] = math.ceil(spec.blocks * spec.block_size / face_len)
        else:
            need[kind] = spec.blocks
    total = sum(need.values())
    if total > len(faces):
        raise InputError(
            source,
            "layout",
            f"station blocks do not fit the floor: they need "
            f"{total} street faces of {face_len} cells, a "
            f"{config.floor_m[0]:g} x {config.floor_m[1]:g} m floor has "
            f"{len(faces)} ({columns} x {rows} pods)",
        )
    order = _face_order(faces, columns, rows)
    working = order["working"][: need["working"]]
    taken = set(working)
    rest = [f for f in order["row"] if f not in taken]
    n_robot = need["robot"]
    robot = [rest[(i * len(rest)) // n_robot + len(rest) // (2 * n_robot)] for i in range(n_robot)]
    taken.update(robot)
    task = [f for f in rest if f not in taken][: need["task"]]
    chosen = {"robot": robot, "task": task, "working": working}
    names: set[str] = set()
    for kind in STATION_KINDS:
        spec = getattr(config, kind)
        kind_faces = sorted(chosen[kind], key=lambda f: (f.row, f.column, f.upper))
        slots = []
        for face in kind_faces:
            if config.split_blocks:
                slots.append([(face, k) for k in range(face_len)])
            else:
                start = (face_len - spec.block_size) // 2
                slots.append([(face, start + k) for k in range(spec.block_size)])
        if config.split_blocks:
            flat = [s for face_slots in slots for s in face_slots]
            slots = [
                flat[b * spec.block_size : (b + 1) * spec.block_size] for b in range(spec.blocks)
            ]
        index = 0
        for block in range(spec.blocks):
            area = spec.areas[block] if spec.areas else f"{kind[0].upper()}{block + 1}"
            sep = "" if area[-1].isalpha() else "."
            for k, (face, offset) in enumerate(slots[block]):
                x = face.x0 + offset
                bay = builder.cell(x, face.y, CellKind.BAY)
                access = builder.cell_at[(x, face.access_y)]
                builder.moves.extend([(access, bay), (bay, access)])
                name = f"{area}{sep}{k + 1}"
                # A chosen area name can equal a default one (R1, T2, W3): names must stay unique.
                if name in names:
                    raise InputError(
                        source,
                        f"layout.{kind}.areas",
                        f"station name {name!r} "
                        "is already used by another block; choose other area names",
                    )
                names.add(name)
                builder.stations.append(Station(name, kind, index, area, bay, access))
                index += 1
