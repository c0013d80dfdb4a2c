"""Candidate (d) of the two-way networks (tools/bench_twoway_net.py): every cell is passages
through its centre, straight ones and right-angle turns (d*(d-1) per cell of d neighbours), a
point junction on every side between cells. It measured well, but a robot standing or driving
on a turn passage is bent round the cell's centre, and its centre as SUMO's position and angle
give it (front less half a body along the heading) is up to 0.3 m off the path: the export's
network (whsumo.net.twoway) has straight passages only and robots turn on the spot.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.net.twoway import (
    DEAD_END,
    neighbours,
    passage_edge_id,
    point_shape,
    shape_text,
    side_node_id,
)
from whsumo.net.xmlio import num, write_xml

EDGE_TYPE = "aisle"
# point junctions between cells, no internal lanes, no right of way: the planner's job
PASSAGE_OPTIONS: list[tuple[str, str]] = [
    ("offset.disable-normalization", "true"),
    ("no-internal-links", "true"),
    ("no-turnarounds", "true"),
    ("default.junctions.radius", "0"),
    ("default.junctions.type", "unregulated"),
    ("precision", "3"),
    # every turn passage bends by a right angle at the cell centre: robots turn on the spot
    ("geometry.max-angle", "180"),
    ("geometry.min-radius", "0"),
]


def outer_node_id(cell: int) -> str:
    """The junction at the closed side of dead-end `cell`."""
    return f"o{cell}"


def passages(layout: Layout) -> list[tuple[int, int, int]]:
    """Every (cell, entry, exit) passage of `layout`; an isolated cell is an error (a robot
    there could never move, and SUMO could not hold it)."""
    near = neighbours(layout)
    isolated = [c for c in range(layout.n_cells) if not near[c]]
    if isolated:
        x, y = int(layout.x[isolated[0]]), int(layout.y[isolated[0]])
        raise InputError(
            layout.name,
            "layout",
            f"{len(isolated)} cells (first {isolated[0]} at x={x}, y={y}) have no neighbour: "
            "a robot there could never move",
        )
    found = []
    for cell in range(layout.n_cells):
        sides = near[cell]
        if len(sides) == 1:
            found += [(cell, sides[0], DEAD_END), (cell, DEAD_END, sides[0])]
        else:
            found += [(cell, p, q) for p in sides for q in sides if p != q]
    return found


def stand_passage(layout: Layout, cell: int, towards: int | None = None) -> tuple[int, int]:
    """The (entry, exit) passage a robot standing in `cell` faces `towards` (a neighbour) on:
    the straight one when there is one (its body lies straight), else a turn, else the dead
    end's way out or in."""
    near = sorted(set(layout.graph.successors(cell)) | set(layout.graph.predecessors(cell)))
    near = [n for n in near if n != cell]
    if len(near) == 1:
        return (DEAD_END, near[0]) if towards == near[0] else (near[0], DEAD_END)
    exits = [towards] if towards in near else near
    for exit_ in exits:
        for entry in near:
            if entry != exit_ and _straight(layout, entry, exit_):
                return entry, exit_
    exit_ = exits[0]
    return next(n for n in near if n != exit_), exit_


def _straight(layout: Layout, a: int, b: int) -> bool:
    return bool(layout.x[a] == layout.x[b] or layout.y[a] == layout.y[b])


def _side_point(layout: Layout, cell: int, other: int) -> tuple[float, float]:
    (ax, ay), (bx, by) = layout.centre_m(cell), layout.centre_m(other)
    return (0.5 * (ax + bx), 0.5 * (ay + by))


def passage_points(layout: Layout, cell: int, entry: int, exit_: int) -> list[tuple[float, float]]:
    """side -> centre -> side (collinear points left out); a dead end's closed side is the
    point opposite its open one."""
    centre = layout.centre_m(cell)
    if entry < 0 or exit_ < 0:
        open_side = _side_point(layout, cell, exit_ if entry < 0 else entry)
        closed = (2 * centre[0] - open_side[0], 2 * centre[1] - open_side[1])
        return [closed, open_side] if entry < 0 else [open_side, closed]
    return corners([_side_point(layout, cell, entry), centre, _side_point(layout, cell, exit_)])


def corners(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    kept = [points[0]]
    for p, q, r in zip(points, points[1:], points[2:], strict=False):
        if abs((q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])) > 1e-9:
            kept.append(q)
    kept.append(points[-1])
    return kept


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
    near = neighbours(layout)
    nodes = ET.Element("nodes")
    for a in range(layout.n_cells):
        for b in near[a]:
            if a < b:
                x, y = _side_point(layout, a, b)
                ET.SubElement(
                    nodes,
                    "node",
                    id=side_node_id(a, b),
                    x=num(x),
                    y=num(y),
                    shape=point_shape(x, y),
                )
        if len(near[a]) == 1:
            x, y = passage_points(layout, a, DEAD_END, near[a][0])[0]
            ET.SubElement(
                nodes, "node", id=outer_node_id(a), x=num(x), y=num(y), shape=point_shape(x, y)
            )
    edges = ET.Element("edges")
    width, speed_text, length = num(layout.cell_m), num(speed), num(layout.cell_m)
    starting: dict[tuple[int, int], list[str]] = {}  # (cell, entry) -> its passages from there
    ending: dict[tuple[int, int], list[str]] = {}  # (cell, exit) -> its passages to there
    for cell, entry, exit_ in found:
        points = passage_points(layout, cell, entry, exit_)
        edge_id = passage_edge_id(cell, entry, exit_)
        start = outer_node_id(cell) if entry < 0 else side_node_id(cell, entry)
        end = outer_node_id(cell) if exit_ < 0 else side_node_id(cell, exit_)
        # every passage is one cell long (side to centre to side); netconvert would measure
        # the node-to-node line otherwise, and lane positions would not be metres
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
                "shape": shape_text(points),
            },
        )
        ET.SubElement(edge, "lane", index="0", shape=shape_text(points))
        if entry >= 0:
            starting.setdefault((cell, entry), []).append(edge_id)
        if exit_ >= 0:
            ending.setdefault((cell, exit_), []).append(edge_id)
    connections = ET.Element("connections")
    for (cell, exit_), arriving in sorted(ending.items()):
        for a in arriving:
            for b in starting.get((exit_, cell), []):
                ET.SubElement(connections, "connection", attrib={"from": a, "to": b})
    write_xml(nodes, nodes_path, f"whsumo {layout.name}: two-way floor, cell sides")
    write_xml(edges, edges_path, f"whsumo {layout.name}: two-way floor, {len(found)} passages")
    write_xml(connections, connections_path, f"whsumo {layout.name}: passage to passage")
    return len(found)
