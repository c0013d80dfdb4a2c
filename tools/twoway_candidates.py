"""Candidate SUMO networks of a two-way floor that measured worse than the export's (see
docs/benchmarks.md, "Two-way networks"): kept for tools/bench_twoway_net.py only.

(a) a junction per branch cell (3 or 4 neighbours) and two opposite one-lane edges per corridor
(the chain of cells between branch cells), lanes on the cell centres; (b) the same with every
cell a junction; (c) as (a) with netconvert placing the lanes (side by side, off the centres).
"""

from __future__ import annotations

import csv
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from twoway_turns import corners

from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.net.twoway import shape_text
from whsumo.net.xmlio import num, write_xml

EDGE_TYPE = "aisle"
TWO_WAY_CELLMAP_FILE = "cellmap.csv"
_COLUMNS = (
    "cell",
    "x",
    "y",
    "kind",
    "lane",
    "start",
    "end",
    "junction",
    "parking_area",
    "back_lane",
    "back_start",
    "back_end",
)


@dataclass(frozen=True)
class Corridor:
    """A chain of lane cells between two ends; `start`/`end` are branch cells, or -1 for a
    dead end (the chain's last cell is then the end of the floor)."""

    id: int
    start: int
    end: int
    cells: tuple[int, ...]

    @property
    def forward_edge(self) -> str:
        return f"c{self.id}f"

    @property
    def back_edge(self) -> str:
        return f"c{self.id}b"


@dataclass(frozen=True)
class TwoWayNet:
    """The decomposition of a two-way floor: its branch cells (the junctions) and corridors."""

    branch_cells: tuple[int, ...]
    corridors: tuple[Corridor, ...]


def junction_id(cell: int) -> str:
    """The SUMO junction id of branch cell `cell`."""
    return f"j{cell}"


def dead_end_id(corridor: int, which: str) -> str:
    """The SUMO node id at the dead end `which` ("s"/"e") of corridor `corridor`."""
    return f"d{corridor}{which}"


def _neighbours(layout: Layout) -> list[list[int]]:
    """Every cell's 4-adjacent cells it is joined with (either way), sorted."""
    graph = layout.graph
    return [
        sorted(set(graph.successors(c)) | set(graph.predecessors(c)) - {c})
        for c in range(layout.n_cells)
    ]


def corridors(layout: Layout, every_cell_a_junction: bool = False) -> TwoWayNet:
    """Branch cells and corridors of `layout` (see module doc). With `every_cell_a_junction`
    (a candidate measured against, not the export's), every cell is a branch cell."""
    near = _neighbours(layout)
    isolated = [c for c in range(layout.n_cells) if not near[c]]
    if isolated:
        x, y = int(layout.x[isolated[0]]), int(layout.y[isolated[0]])
        raise InputError(
            layout.name,
            "layout",
            f"{len(isolated)} cells (first {isolated[0]} at x={x}, y={y}) have no neighbour: "
            "a robot there could never move",
        )
    if every_cell_a_junction:
        branch = set(range(layout.n_cells))
    else:
        branch = {c for c in range(layout.n_cells) if len(near[c]) >= 3}
    found: list[Corridor] = []
    seen: set[int] = set()  # lane cells already in a corridor
    done_pairs: set[tuple[int, int]] = set()  # (branch, first step) walked already

    def walk(origin: int, first: int) -> tuple[list[int], int]:
        cells: list[int] = []
        previous, here = origin, first
        while here not in branch:
            cells.append(here)
            ahead = [n for n in near[here] if n != previous]
            if not ahead:
                return cells, -1  # a dead end
            previous, here = here, ahead[0]
        return cells, here

    for origin in sorted(branch):
        for first in near[origin]:
            if (origin, first) in done_pairs:
                continue
            cells, end = walk(origin, first)
            done_pairs.add((origin, first))
            if end >= 0:
                back_first = cells[-1] if cells else origin
                done_pairs.add((end, back_first))
            seen.update(cells)
            found.append(Corridor(len(found), origin, end, tuple(cells)))
    # rings without any branch cell: the first cell of each becomes one
    for cell in range(layout.n_cells):
        if cell in branch or cell in seen:
            continue
        branch.add(cell)
        ring, end = walk(cell, near[cell][0])
        seen.update(ring)
        found.append(Corridor(len(found), cell, end, tuple(ring)))
    return TwoWayNet(tuple(sorted(branch)), tuple(found))


def _point(layout: Layout, cell: int) -> tuple[float, float]:
    return layout.centre_m(cell)


def corridor_points(layout: Layout, corridor: Corridor) -> list[tuple[float, float]]:
    """The corridor's centre line from its start node to its end node, corners only."""
    centres = [_point(layout, c) for c in corridor.cells]
    if corridor.start >= 0:
        centres.insert(0, _point(layout, corridor.start))
    else:
        centres.insert(0, _dead_end_point(layout, corridor.cells[0], corridor.cells[1:2], True))
    if corridor.end >= 0:
        centres.append(_point(layout, corridor.end))
    else:
        before = [corridor.cells[-2]] if len(corridor.cells) > 1 else []
        if not before and corridor.start >= 0:
            before = [corridor.start]
        centres.append(_dead_end_point(layout, corridor.cells[-1], before, False))
    return corners(centres)


def _dead_end_point(
    layout: Layout, cell: int, towards: list[int] | tuple[int, ...], first: bool
) -> tuple[float, float]:
    """The outer side's midpoint of dead-end `cell` (away from `towards`, its one neighbour)."""
    cx, cy = _point(layout, cell)
    half = 0.5 * layout.cell_m
    if not towards:  # a corridor of one cell with two dead ends cannot happen (isolated)
        return (cx - half, cy) if first else (cx + half, cy)
    nx_, ny_ = _point(layout, towards[0])
    dx, dy = cx - nx_, cy - ny_
    norm = max(abs(dx), abs(dy)) or 1.0
    return (cx + half * dx / norm, cy + half * dy / norm)


def _node_ids(corridor: Corridor) -> tuple[str, str]:
    start = junction_id(corridor.start) if corridor.start >= 0 else dead_end_id(corridor.id, "s")
    end = junction_id(corridor.end) if corridor.end >= 0 else dead_end_id(corridor.id, "e")
    return start, end


def write_two_way_plain(
    layout: Layout,
    net: TwoWayNet,
    nodes_path: Path,
    edges_path: Path,
    *,
    speed: float,
    centre_line: bool = True,
) -> None:
    """netconvert's nodes and edges of `net`: a node per branch cell (its square as the
    junction shape) and per dead end, two opposite one-lane edges per corridor. With
    `centre_line` False (a measured candidate) netconvert places the lanes itself."""
    half = 0.5 * layout.cell_m
    nodes = ET.Element("nodes")
    for cell in net.branch_cells:
        x, y = _point(layout, cell)
        attrs = {"id": junction_id(cell), "x": num(x), "y": num(y)}
        if centre_line:
            square = [(x - half, y - half), (x + half, y - half), (x + half, y + half)]
            attrs["shape"] = shape_text([*square, (x - half, y + half)])
        ET.SubElement(nodes, "node", attrs)
    edges = ET.Element("edges")
    width, speed_text = num(layout.cell_m), num(speed)
    for corridor in net.corridors:
        points = corridor_points(layout, corridor)
        start, end = _node_ids(corridor)
        for which, node in (("s", start), ("e", end)):
            if node.startswith("d"):
                x, y = points[0] if which == "s" else points[-1]
                ET.SubElement(nodes, "node", id=node, x=num(x), y=num(y))
        for edge_id, a, b, shape in (
            (corridor.forward_edge, start, end, points),
            (corridor.back_edge, end, start, points[::-1]),
        ):
            edge = ET.SubElement(
                edges,
                "edge",
                id=edge_id,
                attrib={
                    "from": a,
                    "to": b,
                    "type": EDGE_TYPE,
                    "numLanes": "1",
                    "width": width,
                    "speed": speed_text,
                    "spreadType": "center" if centre_line else "right",
                    "shape": shape_text(shape),
                },
            )
            if centre_line:
                ET.SubElement(edge, "lane", index="0", shape=shape_text(shape))
    write_xml(nodes, nodes_path, f"whsumo {layout.name}: two-way floor, junctions")
    write_xml(edges, edges_path, f"whsumo {layout.name}: two-way floor, corridor lanes")


@dataclass(frozen=True)
class TwoWayPlace:
    """Where one cell is in SUMO: a lane cell on both lanes of its corridor (`lane` forward,
    `back_lane` backward, each with its [start, end] interval), a branch cell at its junction."""

    cell: int
    x: int
    y: int
    kind: str  # "lane" or "junction"
    lane: str = ""
    start: float = 0.0
    end: float = 0.0
    junction: str = ""
    back_lane: str = ""
    back_start: float = 0.0
    back_end: float = 0.0


def two_way_cell_map(layout: Layout, net: TwoWayNet, sumo_net) -> tuple[TwoWayPlace, ...]:
    """Every cell's place on `sumo_net` (a `sumolib.net.Net` of `net`'s export); a lane cell
    whose centre lies off its lanes, or that its lanes cover less than 0.9 of, is an error (the
    net does not match the floor)."""
    from sumolib.geomhelper import polygonOffsetAndDistanceToPoint

    half = 0.5 * layout.cell_m
    places: list[TwoWayPlace | None] = [None] * layout.n_cells

    def interval(lane, cell: int) -> tuple[float, float]:
        centre = layout.centre_m(cell)
        pos, distance = polygonOffsetAndDistanceToPoint(centre, lane.getShape())
        start, end = max(pos - half, 0.0), min(pos + half, lane.getLength())
        if distance > 0.25 * layout.cell_m or pos < 0 or end - start < 0.9 * layout.cell_m:
            raise InputError(
                layout.name,
                "layout",
                f"cell {cell} at {centre} lies {distance:.3f} m off its lane {lane.getID()} "
                f"or is covered by {end - start:.3f} m of it: the net's geometry does not "
                "match the floor",
            )
        return round(start, 4), round(end, 4)

    for corridor in net.corridors:
        forward = sumo_net.getEdge(corridor.forward_edge).getLane(0)
        back = sumo_net.getEdge(corridor.back_edge).getLane(0)
        for cell in corridor.cells:
            start, end = interval(forward, cell)
            back_start, back_end = interval(back, cell)
            places[cell] = TwoWayPlace(
                cell,
                int(layout.x[cell]),
                int(layout.y[cell]),
                "lane",
                forward.getID(),
                start,
                end,
                back_lane=back.getID(),
                back_start=back_start,
                back_end=back_end,
            )
    for cell in net.branch_cells:
        places[cell] = TwoWayPlace(
            cell, int(layout.x[cell]), int(layout.y[cell]), "junction", junction=junction_id(cell)
        )
    missing = [c for c, p in enumerate(places) if p is None]
    if missing:
        raise InputError(
            layout.name, "layout", f"{len(missing)} cells (first {missing[0]}) are on no corridor"
        )
    return tuple(p for p in places if p is not None)


def write_two_way_cell_map(places: tuple[TwoWayPlace, ...], path: Path) -> None:
    """cellmap.csv of a two-way floor: today's columns (the forward lane in `lane`) and the
    backward lane's `back_lane`, `back_start`, `back_end`."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(_COLUMNS)
        for p in places:
            writer.writerow(
                [
                    p.cell,
                    p.x,
                    p.y,
                    p.kind,
                    p.lane,
                    _fmt(p.start),
                    _fmt(p.end),
                    p.junction,
                    "",
                    p.back_lane,
                    _fmt(p.back_start),
                    _fmt(p.back_end),
                ]
            )


def read_two_way_cell_map(path: str | Path) -> tuple[TwoWayPlace, ...]:
    """The places stored by `write_two_way_cell_map`, by cell id."""
    places = []
    with Path(path).open(newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            places.append(
                TwoWayPlace(
                    int(row["cell"]),
                    int(row["x"]),
                    int(row["y"]),
                    row["kind"],
                    row["lane"],
                    float(row["start"] or 0),
                    float(row["end"] or 0),
                    row["junction"],
                    row.get("back_lane", ""),
                    float(row.get("back_start") or 0),
                    float(row.get("back_end") or 0),
                )
            )
    places.sort(key=lambda p: p.cell)
    return tuple(places)


def _fmt(value: float) -> str:
    return f"{value:.4f}".rstrip("0").rstrip(".") or "0"
