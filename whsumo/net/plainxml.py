"""The floor as netconvert's plain XML: one node per junction, one one-lane edge per link.

A node sits at its junction's centre (the corner the junction's 2x2 cells share). An edge runs
node to node; with spreadType "right" its lane lies to the right of that line, exactly on the
link's row or column of cells, so a street's two opposite links become the two lanes of a two-way
road. netconvert guesses every connection (straight, left, right and the U-turn) itself.
"""

from __future__ import annotations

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
        ET.SubElement(root, "edge", {
            "id": edge_id(link.id), "from": node_id(link.from_junction),
            "to": node_id(link.to_junction), "type": EDGE_TYPE, "numLanes": "1",
            "width": width, "speed": speed, "spreadType": "right",
        })
    write_xml(root, path, f"whsumo {layout.name}: {len(layout.links)} street links")
