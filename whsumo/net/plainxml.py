"""The floor as netconvert's plain XML: one node per junction, one one-lane edge per link.

A node sits at its junction's centre (for a 2x2 junction the corner its cells share). An edge
runs node to node; with spreadType "right" its lane lies to the right of that line, exactly on
the link's row or column of cells, so a street's two opposite links become the two lanes of a
two-way road (the generated floors: every link is such a lane). A link whose cells do not lie
there gets the geometry its cells need instead: a lane centred on the node-to-node line when
that line runs through its cells (a one-way aisle between one-cell crossings), else a lane
centred on a shape through its cell centres (bends, junctions of other shapes). netconvert
guesses every connection (straight, left, right and the U-turn) itself.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.config import Scenario
from whsumo.layout.floor import Layout
from whsumo.net.ids import edge_id, node_id
from whsumo.net.xmlio import num, write_xml

EDGE_TYPE = "aisle"


def write_nodes(layout: Layout, path: Path) -> None:
    """nodes.xml: a node per junction at the junction centre, in floor metres."""
    root = ET.Element("nodes")
    for junction in layout.junctions:
        x, y = junction.centre
        ET.SubElement(root, "node", id=node_id(junction.id), x=num(x), y=num(y))
    write_xml(root, path, f"whsumo {layout.name}: {len(layout.junctions)} junctions")


def write_edges(layout: Layout, scenario: Scenario, path: Path) -> None:
    """edges.xml: a one-lane edge per link, lane width = cell_m, speed = the robot's top speed."""
    root = ET.Element("edges")
    width = num(layout.cell_m)
    speed = num(scenario.robot.max_speed)
    for link in layout.links:
        attrs = {
            "id": edge_id(link.id),
            "from": node_id(link.from_junction),
            "to": node_id(link.to_junction),
            "type": EDGE_TYPE,
            "numLanes": "1",
            "width": width,
            "speed": speed,
            "spreadType": "right",
        }
        attrs.update(link_geometry(layout, link))
        ET.SubElement(root, "edge", attrs)
    write_xml(root, path, f"whsumo {layout.name}: {len(layout.links)} street links")


def link_geometry(layout: Layout, link) -> dict[str, str]:
    """Edge attributes that put `link`'s lane on its cells: none for a lane right of the
    node-to-node line (the default), else spreadType "center" and, unless that line runs
    through the cells, a shape from node to node through the cell centres (collinear points
    left out)."""
    a = layout.junctions[link.from_junction].centre
    b = layout.junctions[link.to_junction].centre
    centres = [layout.centre_m(c) for c in link.cells]
    half = 0.5 * layout.cell_m
    if all(_off(a, b, p, half) for p in centres):
        return {}
    if all(_off(a, b, p, 0.0) for p in centres):
        return {"spreadType": "center"}
    # netconvert cuts an edge where it enters its junctions, measured from the nodes: a shape
    # must start and end at them (a junction of several cells has its node at their centre).
    points = [a, *centres, b]
    shape = (
        [points[0]]
        + [
            q
            for p, q, r in zip(points, points[1:], points[2:], strict=False)
            if not _collinear(p, q, r)
        ]
        + [points[-1]]
    )
    return {"spreadType": "center", "shape": " ".join(f"{num(x)},{num(y)}" for x, y in shape)}


def _off(a, b, p, offset: float) -> bool:
    """Whether `p` lies on the segment a-b shifted `offset` to its right (between its ends)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    if length == 0:
        return False
    ux, uy = dx / length, dy / length
    px, py = p[0] - a[0], p[1] - a[1]
    along = px * ux + py * uy
    right = px * uy - py * ux  # distance to the right of a -> b
    eps = 1e-6 * max(1.0, length)
    return abs(right - offset) < eps and -eps < along < length + eps


def _collinear(p, q, r) -> bool:
    return abs((q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])) < 1e-9
