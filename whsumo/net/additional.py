"""The additional file: stations as off-road parkingAreas and sectors as outline polygons.

A station is a parkingArea on the lane of its access cell, covering that cell's interval, with
room for one robot (`roadsideCapacity` 1) drawn off the road on the lane's right, which is where
the bay is: a parked robot leaves the lane free (criterion C2). Its id says kind and index
(`robot_0007`), its name is the station's human name. sumo-gui draws every parkingArea in one
fixed blue, so each bay also gets a filled square `<poly>` (`robot_0007_bay`) coloured by the
station's kind, above the parkingArea and below the robots. A sector is a `<poly>` tracing the
outline of its cells, not filled, drawn above the roads with a line wide enough to stay visible
when the whole floor is in view.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.layout.floor import Layout
from whsumo.net.cellmap import CellMap
from whsumo.net.ids import sector_poly_id
from whsumo.net.xmlio import num, write_xml

SECTOR_COLOR = "0,120,255"
# sumo-gui draws a poly at its layer as depth: roads lie at 0-10, parkingAreas near 106 and
# vehicles above 300, so these layers put outlines over the roads and bays over the
# parkingAreas' blue, with the robots still on top.
SECTOR_LAYER = "110"
STATION_LAYER = "120"
STATION_COLORS = {"robot": "60,120,210", "task": "235,170,40", "working": "60,170,70"}
STATION_INSET = 0.06  # of a cell on each side, so neighbouring bays stay apart
SECTOR_LINE_CELLS = 0.08  # outline width in cells, when zoomed in
SECTOR_LINE_PX = 1.5  # ...and at least this many pixels with the floor across ~1000 pixels


def write_additional(
    layout: Layout, cells: CellMap | None, path: Path, *, parking_areas: bool = True
) -> None:
    """The stations (parkingAreas) and sector outlines (polys) of `layout`; without
    `parking_areas` (a two-way floor: its stations are drivable cells) the stations' squares
    alone."""
    root = ET.Element("additional")
    width = num(layout.cell_m)
    for station in sorted(layout.stations, key=lambda s: (s.kind, s.index)):
        if not parking_areas or cells is None:
            break
        place = cells[station.access]
        ET.SubElement(
            root,
            "parkingArea",
            {
                "id": station.sumo_id,
                "name": station.name,
                "lane": place.lane,
                "startPos": num(place.start),
                "endPos": num(place.end),
                "roadsideCapacity": "1",
                "onRoad": "false",
                "width": width,
                "length": num(place.end - place.start),
                "friendlyPos": "false",
            },
        )
    inset = STATION_INSET * layout.cell_m
    for station in sorted(layout.stations, key=lambda s: (s.kind, s.index)):
        x0 = float(layout.x[station.cell]) * layout.cell_m + inset
        y0 = float(layout.y[station.cell]) * layout.cell_m + inset
        x1, y1 = x0 + layout.cell_m - 2 * inset, y0 + layout.cell_m - 2 * inset
        square = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        ET.SubElement(
            root,
            "poly",
            {
                "id": station_poly_id(station.sumo_id),
                "type": f"station_{station.kind}",
                "color": STATION_COLORS[station.kind],
                "fill": "true",
                "layer": STATION_LAYER,
                "shape": " ".join(f"{num(x)},{num(y)}" for x, y in square),
            },
        )
    line_width = num(sector_line_m(layout))
    for sector in layout.sectors:
        outline = cell_outline([(int(layout.x[c]), int(layout.y[c])) for c in sector.cells])
        shape = " ".join(f"{num(x * layout.cell_m)},{num(y * layout.cell_m)}" for x, y in outline)
        ET.SubElement(
            root,
            "poly",
            {
                "id": sector_poly_id(sector.id),
                "type": "sector",
                "color": SECTOR_COLOR,
                "fill": "false",
                "lineWidth": line_width,
                "layer": SECTOR_LAYER,
                "shape": shape,
            },
        )
    write_xml(
        root,
        path,
        f"whsumo {layout.name}: {len(layout.stations)} stations, {len(layout.sectors)} sectors",
    )


def station_poly_id(parking_area: str) -> str:
    """The id of the coloured square drawn on a station's bay."""
    return f"{parking_area}_bay"


def sector_line_m(layout: Layout) -> float:
    """Sector outline width (m): a fraction of a cell, but wide enough to show as at least
    SECTOR_LINE_PX pixels when the whole floor fits a window ~1000 pixels across."""
    return max(SECTOR_LINE_CELLS * layout.cell_m, SECTOR_LINE_PX * max(layout.floor_m) / 1000)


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
    simple = [
        p
        for i, p in enumerate(outer)
        if not _collinear(outer[i - 1], p, outer[(i + 1) % len(outer)])
    ]
    return [*simple, simple[0]]


def _area(ring: list[tuple[int, int]]) -> float:
    pairs = zip(ring, ring[1:] + ring[:1], strict=True)
    return 0.5 * sum(ax * by - bx * ay for (ax, ay), (bx, by) in pairs)


def _collinear(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int]) -> bool:
    return (b[0] - a[0]) * (c[1] - b[1]) == (b[1] - a[1]) * (c[0] - b[0])
