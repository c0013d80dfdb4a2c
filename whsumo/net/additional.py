"""The additional file: stations as off-road parkingAreas and sectors as outline polygons.

A station is a parkingArea on the lane of its access cell, covering that cell's interval, with
room for one robot (`roadsideCapacity` 1) drawn off the road on the lane's right, which is where
the bay is: a parked robot leaves the lane free (criterion C2). Its id says kind and index
(`robot_0007`), its name is the station's human name. A sector is a `<poly>` tracing the outline
of its cells, drawn below the roads and not filled.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.layout.floor import Layout
from whsumo.net.cellmap import CellMap
from whsumo.net.ids import sector_poly_id
from whsumo.net.xmlio import num, write_xml

SECTOR_COLOR = "0,120,255"
SECTOR_LAYER = "-1"  # roads are drawn at layer 0


def write_additional(layout: Layout, cells: CellMap, path: Path) -> None:
    """The stations (parkingAreas) and sector outlines (polys) of `layout`."""
    root = ET.Element("additional")
    width = num(layout.cell_m)
    for station in sorted(layout.stations, key=lambda s: (s.kind, s.index)):
        place = cells[station.access]
        ET.SubElement(root, "parkingArea", {
            "id": station.sumo_id, "name": station.name, "lane": place.lane,
            "startPos": num(place.start), "endPos": num(place.end), "roadsideCapacity": "1",
            "onRoad": "false", "width": width, "length": num(place.end - place.start),
            "friendlyPos": "false",
        })
    line_width = num(0.08 * layout.cell_m)
    for sector in layout.sectors:
        outline = cell_outline([(int(layout.x[c]), int(layout.y[c])) for c in sector.cells])
        shape = " ".join(f"{num(x * layout.cell_m)},{num(y * layout.cell_m)}" for x, y in outline)
        ET.SubElement(root, "poly", {
            "id": sector_poly_id(sector.id), "type": "sector", "color": SECTOR_COLOR,
            "fill": "false", "lineWidth": line_width, "layer": SECTOR_LAYER, "shape": shape,
        })
    write_xml(root, path, f"whsumo {layout.name}: {len(layout.stations)} stations, "
              f"{len(layout.sectors)} sectors")


def cell_outline(cells: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The outer boundary of a union of unit squares at integer (x, y), as a closed ring of
    corner points (anticlockwise, first point repeated last, no collinear points)."""
    if not cells:
        return []
    present = set(cells)
    # Each square contributes its four sides anticlockwise; sides shared by two squares cancel.
    step: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for x, y in present:
        for (ax, ay), (bx, by), (nx, ny) in (
            ((x, y), (x + 1, y), (x, y - 1)),
            ((x + 1, y), (x + 1, y + 1), (x + 1, y)),
            ((x + 1, y + 1), (x, y + 1), (x, y + 1)),
            ((x, y + 1), (x, y), (x - 1, y)),
        ):
            if (nx, ny) not in present:
                step.setdefault((ax, ay), []).append((bx, by))
    rings = []
    while step:
        start = min(step)
        ring = [start]
        point = start
        while True:
            targets = step[point]
            nxt = targets.pop()
            if not targets:
                del step[point]
            if nxt == start:
                break
            ring.append(nxt)
            point = nxt
        rings.append(ring)
    outer = max(rings, key=_area)
    simple = [p for i, p in enumerate(outer)
              if not _collinear(outer[i - 1], p, outer[(i + 1) % len(outer)])]
    return [*simple, simple[0]]


def _area(ring: list[tuple[int, int]]) -> float:
    pairs = zip(ring, ring[1:] + ring[:1], strict=True)
    return 0.5 * sum(ax * by - bx * ay for (ax, ay), (bx, by) in pairs)


def _collinear(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int]) -> bool:
    return (b[0] - a[0]) * (c[1] - b[1]) == (b[1] - a[1]) * (c[0] - b[0])
