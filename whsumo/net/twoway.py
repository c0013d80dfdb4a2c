"""The SUMO network of a two-way grid floor: straight passages through the cells' centres.

A two-way floor (the field's grid maps) joins every two 4-adjacent free cells both ways, and a
robot may stand still in any cell. A SUMO vehicle can stop only on a lane, never inside a
junction, so the cells cannot be junctions: here every cell is lanes and the junctions are
points on the sides between cells. Each cell has a passage per direction of travel (east,
west, north, south) through its centre, one cell long, from the side behind to the side ahead
(a side without a neighbour is a wall: the passage starts or ends there), so a robot drives
straight lines only and turns on the spot, standing on its cell's centre, by moving onto
another passage of that cell (as the field's robots rotate in place). Both lanes of an
opposite pair lie on the cell centres (an explicit `<lane shape>`: netconvert's spreadType
"center" still offsets opposite edges by half a lane each), each junction is a point (a shape
of a millimetre, since netconvert cuts lanes at junction shapes), without internal lanes or
right of way (the controller's job), and a passage connects only to the passage of the
neighbour ahead in the same direction. A robot stopped on a passage with its front half a body
past the centre stands exactly on its cell: SUMO's position and angle give its centre to the
millimetre. Measured against the other encodings in docs/benchmarks.md ("Two-way networks").

Pure Python: no SUMO here (netconvert runs from `whsumo.net.twoway_export`).
"""

from __future__ import annotations

import csv
import re
import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.net.xmlio import num, write_xml

EDGE_TYPE = "aisle"
DEAD_END = -1  # the closed side of a dead end, in place of a neighbour
# point junctions between cells, no internal lanes, no right of way: the planner's job
PASSAGE_OPTIONS: list[tuple[str, str]] = [
    ("offset.disable-normalization", "true"),
    ("no-internal-links", "true"),
    ("no-turnarounds", "true"),
    ("default.junctions.radius", "0"),
    ("default.junctions.type", "unregulated"),
    ("precision", "3"),
]
_COLUMNS = ("cell", "x", "y", "kind", "lane", "start", "end", "junction", "parking_area")
_PASSAGE = re.compile(r"^p(\d+)_(\d+|x)_(\d+|x)$")


DIRECTIONS = {"e": (1, 0), "n": (0, 1), "w": (-1, 0), "s": (0, -1)}


def neighbours(layout: Layout) -> list[list[int]]:
    """Every cell's cells it is joined with (either way), sorted."""
    graph = layout.graph
    return [
        sorted((set(graph.successors(c)) | set(graph.predecessors(c))) - {c})
        for c in range(layout.n_cells)
    ]


def side_node_id(a: int, b: int) -> str:
    """The junction on the side cells `a` and `b` share."""
    return f"s{min(a, b)}_{max(a, b)}"


def wall_node_id(cell: int, direction: str) -> str:
    """The junction on `cell`'s side towards `direction` where it has no neighbour."""
    return f"o{cell}{direction}"


def passage_edge_id(cell: int, entry: int, exit_: int) -> str:
    """The edge crossing `cell` from its side towards `entry` to its side towards `exit_`
    (DEAD_END: a wall)."""
    return f"p{cell}_{'x' if entry < 0 else entry}_{'x' if exit_ < 0 else exit_}"


def parse_passage(edge: str) -> tuple[int, int, int] | None:
    """(cell, entry, exit) of a passage edge id, None for any other id."""
    found = _PASSAGE.match(edge)
    if found is None:
        return None
    cell, entry, exit_ = found.groups()
    return (
        int(cell),
        DEAD_END if entry == "x" else int(entry),
        DEAD_END if exit_ == "x" else int(exit_),
    )


def neighbour_towards(layout: Layout, cell: int, direction: str) -> int:
    """The cell joined to `cell` on its side towards `direction`, or DEAD_END."""
    dx, dy = DIRECTIONS[direction]
    other = layout.cell_at.get((int(layout.x[cell]) + dx, int(layout.y[cell]) + dy))
    if other is None or not (
        layout.graph.has_edge(cell, other) or layout.graph.has_edge(other, cell)
    ):
        return DEAD_END
    return other


def direction_of(layout: Layout, cell: int, other: int) -> str:
    """The direction from `cell` to its 4-neighbour `other`."""
    step = (int(layout.x[other] - layout.x[cell]), int(layout.y[other] - layout.y[cell]))
    return next(d for d, v in DIRECTIONS.items() if v == step)


def cell_passages(layout: Layout, cell: int) -> dict[str, tuple[int, int]]:
    """direction -> (entry, exit) of `cell`'s passages: one per direction in which the cell
    has a neighbour behind or ahead."""
    found = {}
    for direction, opposite in (("e", "w"), ("n", "s"), ("w", "e"), ("s", "n")):
        ahead = neighbour_towards(layout, cell, direction)
        behind = neighbour_towards(layout, cell, opposite)
        if ahead >= 0 or behind >= 0:
            found[direction] = (behind, ahead)
    return found


def passages(layout: Layout) -> list[tuple[int, int, int]]:
    """Every (cell, entry, exit) passage of `layout`; an isolated cell is an error (a robot
    there could never move)."""
    found = []
    for cell in range(layout.n_cells):
        ways = cell_passages(layout, cell)
        if not ways:
            x, y = int(layout.x[cell]), int(layout.y[cell])
            raise InputError(
                layout.name,
                "layout",
                f"cell {cell} at x={x}, y={y} has no neighbour: a robot there could never move",
            )
        found += [(cell, entry, exit_) for entry, exit_ in ways.values()]
    return found


def stand_passage(layout: Layout, cell: int, towards: int | None = None) -> tuple[int, int]:
    """The (entry, exit) passage a robot standing in `cell` faces `towards` (a neighbour) on;
    without `towards`, the cell's first passage (east, north, west, south)."""
    ways = cell_passages(layout, cell)
    if towards is not None:
        return ways[direction_of(layout, cell, towards)]
    return next(iter(ways.values()))


def straight_on(layout: Layout, cell: int, entry: int) -> tuple[int, int]:
    """The (entry, exit) passage of `cell` for a robot coming in from `entry`."""
    return cell_passages(layout, cell)[direction_of(layout, entry, cell)]


def stand_pos(cell_m: float, length_m: float) -> float:
    """Where on any passage a robot's front is when its centre is on the cell's centre."""
    return 0.5 * cell_m + 0.5 * length_m


def _side_point(layout: Layout, cell: int, direction: str) -> tuple[float, float]:
    (cx, cy), (dx, dy) = layout.centre_m(cell), DIRECTIONS[direction]
    half = 0.5 * layout.cell_m
    return (cx + half * dx, cy + half * dy)


def shape_text(points: list[tuple[float, float]]) -> str:
    """A SUMO shape attribute of `points` (metres)."""
    return " ".join(f"{num(x)},{num(y)}" for x, y in points)


def point_shape(x: float, y: float) -> str:
    """A junction shape that is (nearly) a point: netconvert cuts lanes at junction shapes."""
    d = 1e-3
    return shape_text([(x - d, y - d), (x + d, y - d), (x + d, y + d), (x - d, y + d)])


def write_passage_plain(
    layout: Layout,
    nodes_path: Path,
    edges_path: Path,
    connections_path: Path,
    *,
    speed: float,
) -> int:
    """netconvert's nodes, edges and connections of `layout` (see module doc); returns the
    number of edges."""
    found = passages(layout)
    nodes = ET.Element("nodes")
    made: set[str] = set()
    edges = ET.Element("edges")
    connections = ET.Element("connections")
    width, speed_text, length = num(layout.cell_m), num(speed), num(layout.cell_m)
    for cell in range(layout.n_cells):
        for direction, (entry, exit_) in cell_passages(layout, cell).items():
            ends = []
            for other, towards in ((entry, _OPPOSITE[direction]), (exit_, direction)):
                node = side_node_id(cell, other) if other >= 0 else wall_node_id(cell, towards)
                if node not in made:
                    made.add(node)
                    x, y = _side_point(layout, cell, towards)
                    ET.SubElement(
                        nodes, "node", id=node, x=num(x), y=num(y), shape=point_shape(x, y)
                    )
                ends.append((node, _side_point(layout, cell, towards)))
            (start, a), (end, b) = ends
            edge_id = passage_edge_id(cell, entry, exit_)
            edge = ET.SubElement(
                edges,
                "edge",
                id=edge_id,
                attrib={
                    "from": start,
                    "to": end,
                    "type": EDGE_TYPE,
                    "numLanes": "1",
                    "width": width,
                    "speed": speed_text,
                    "length": length,
                    "spreadType": "center",
                    "shape": shape_text([a, b]),
                },
            )
            ET.SubElement(edge, "lane", index="0", shape=shape_text([a, b]))
            if exit_ >= 0:
                _, further = cell_passages(layout, exit_)[direction]
                ET.SubElement(
                    connections,
                    "connection",
                    attrib={"from": edge_id, "to": passage_edge_id(exit_, cell, further)},
                )
    write_xml(nodes, nodes_path, f"whsumo {layout.name}: two-way floor, cell sides")
    write_xml(edges, edges_path, f"whsumo {layout.name}: two-way floor, {len(found)} passages")
    write_xml(connections, connections_path, f"whsumo {layout.name}: straight on")
    return len(found)


_OPPOSITE = {"e": "w", "w": "e", "n": "s", "s": "n"}


def write_two_way_cell_map(layout: Layout, path: Path) -> None:
    """cellmap.csv of a two-way floor: today's columns, each cell's kind, no lane (a cell is
    every passage through it: `passage_edge_id`)."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(_COLUMNS)
        for cell in range(layout.n_cells):
            kind = "junction" if layout.kind[cell] == CellKind.JUNCTION else "lane"
            writer.writerow([cell, int(layout.x[cell]), int(layout.y[cell]), kind] + [""] * 5)
