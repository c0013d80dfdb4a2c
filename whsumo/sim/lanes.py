"""The normal lanes of an exported .net.xml: each lane's length and shape (no libsumo).

Read straight from the net's XML in one pass, as `whsumo.sim.junctions` reads the junctions:
the engine measures on these shapes how near robots may follow each other round a corner
inside a lane (`whsumo.plan.lane_corners`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.sim.junctions import _points


def lane_shapes(net_file: str | Path) -> dict[str, tuple[float, tuple[tuple[float, float], ...]]]:
    """Normal lane id -> (its length, SUMO's position unit, and its shape points)."""
    shapes: dict[str, tuple[float, tuple[tuple[float, float], ...]]] = {}
    for _, element in ET.iterparse(str(net_file), events=("end",)):
        if element.tag == "lane":
            lane = element.get("id", "")
            if not lane.startswith(":"):
                shapes[lane] = (
                    float(element.get("length", 0.0)),
                    _points(element.get("shape", "")),
                )
        elif element.tag in ("edge", "junction"):
            element.clear()
    return shapes
