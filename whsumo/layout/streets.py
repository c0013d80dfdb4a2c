"""From a grid map to a street network: which map cells robots drive on, and between which
neighbours, before any lane gets a direction (`whsumo.layout.orient`) or cells of its own
(`whsumo.layout.mapfloor`).

The rules, in map cells (row:col, rows grow downwards):
- Station cells are bays: parked robots stand off the lanes. A straight run of station cells
  that is a way through (travel at both ends of the run, blocked cells on both sides all along,
  as pick faces between two pods) stays drivable: a lane whose stations get their bays beside it,
  in the pod. A station with no travel beside it is joined to the nearest one through stations.
- Travel cells in a 2 x 2 block of travel cells are open floor. An open area gets lanes every
  `pitch` rows and columns (and on its outer rows and columns), plus every row or column where
  an aisle from elsewhere meets it; the cells between those lanes stay free (robot parking with
  `robot_stations = "free"`). Other travel cells are aisles: each joins its travel neighbours.
- A cell with an arrow (`>`, `<`, `^`, `v`) is left only in the arrow's direction and entered
  from any other side (from behind, or merging in from beside).
- With one lane per map cell (one-way lanes) a dead end or a one-cell-wide passage that is the
  only way between two parts (a bridge) cannot be served: those cells are dropped. With two
  lanes per map cell (a lane each way) every joined cell is kept.
- What remains must be one piece; parts no way joins to the main floor are dropped, or are an
  error when stations lie in them, and so is a station no lane cell serves.
Pure code over `(row, col)` tuples; errors are `InputError`s naming map line and column.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Set
from dataclasses import dataclass, field

import networkx as nx

from whsumo.config import STATION_KINDS
from whsumo.errors import InputError
from whsumo.layout.gridmap import GridMap, symbol_list

Pos = tuple[int, int]
STEPS: dict[str, Pos] = {"north": (-1, 0), "south": (1, 0), "west": (0, -1), "east": (0, 1)}


@dataclass(frozen=True)
class Streets:
    """The street network of a map (see the module docstring)."""

    grid: GridMap
    meaning: dict[Pos, str]  # every map cell that is not blocked: travel or a station kind
    arrows: dict[Pos, Pos]  # travel cells with a fixed direction (row step, col step)
    stations: dict[Pos, str]  # station cells and their kind
    through: frozenset[Pos]  # station cells that stay drivable (ways through)
    road: frozenset[Pos]  # cells of the street network
    edges: tuple[tuple[Pos, Pos], ...]  # neighbours robots move between (each pair once)
    fixed: dict[frozenset, tuple[Pos, Pos]]  # edges whose direction the map fixes
    open_cells: frozenset[Pos]
    unused: frozenset[Pos]  # drivable cells off the network (between open-floor lanes)
    dropped: tuple[Pos, ...]  # drivable cells no lane can serve
    warnings: tuple[str, ...]

    def degree(self) -> dict[Pos, int]:
        out: dict[Pos, int] = {}
        for a, b in self.edges:
            out[a] = out.get(a, 0) + 1
            out[b] = out.get(b, 0) + 1
        return out


def plan_streets(
    grid: GridMap, symbols: Mapping[str, str], lanes_per_cell: int = 1, pitch: int = 3
) -> Streets:
    """The street network of `grid` read with `symbols` (see the module docstring)."""
    meaning, arrows = _meanings(grid, symbols)
    stations = {p: m for p, m in meaning.items() if m in STATION_KINDS}
    for kind in ("task", "working"):
        if kind not in stations.values():
            declared = symbol_list(s for s, m in symbols.items() if m == kind) or "none"
            raise InputError(
                grid.source,
                "layout.symbols",
                f"the map has no {kind} station "
                f"(no cell is one of the symbols declared {kind}: {declared})",
            )
    travel = {p for p, m in meaning.items() if m == "travel"}
    through = _ways_through(grid, stations, travel)
    drivable = travel | through
    warnings: list[str] = []
    dropped = _main_part(grid, drivable, stations, warnings)
    drivable -= set(dropped)
    open_cells = _open_cells(drivable, arrows)
    regions = _regions(open_cells)
    one_way = lanes_per_cell == 1
    passages = _passages(drivable - open_cells, open_cells, stations, one_way)
    region_of = {p: i for i, region in enumerate(regions) for p in region}
    wants = _station_wants(stations, through, drivable, open_cells, region_of, passages)
    lines = {
        i: _initial_lines(region, passages, wants.get(i, _StationWants()), pitch)
        for i, region in enumerate(regions)
    }
    edges, fixed = _edges(grid, drivable, arrows, open_cells, region_of, lines)
    road, pruned = _prune(edges, one_way, fixed)
    road_cells = frozenset(c for e in road for c in e)
    lost = sorted(p for p in pruned if p not in open_cells)
    unused = frozenset(p for p in drivable - road_cells if p not in lost and p not in through)
    if lost:
        warnings.append(
            f"{len(lost)} cells no one-way lane can serve are dropped (dead ends or "
            f"one-cell-wide passages): {_list(lost)}"
        )
    streets = Streets(
        grid=grid,
        meaning=meaning,
        arrows=arrows,
        stations=stations,
        through=frozenset(through),
        road=road_cells,
        edges=tuple(sorted(road)),
        fixed={k: v for k, v in fixed.items() if tuple(sorted(k)) in road},
        open_cells=frozenset(open_cells),
        unused=unused,
        dropped=tuple(sorted(set(dropped) | set(lost))),
        warnings=tuple(warnings),
    )
    _check_served(streets, one_way)
    return streets


def _meanings(grid: GridMap, symbols: Mapping[str, str]) -> tuple[dict[Pos, str], dict[Pos, Pos]]:
    meaning: dict[Pos, str] = {}
    arrows: dict[Pos, Pos] = {}
    for r, row in enumerate(grid.rows):
        for c, ch in enumerate(row):
            m = symbols.get(ch)
            if m is None:
                count = sum(line.count(ch) for line in grid.rows)
                raise grid.error(
                    r,
                    c,
                    f"unknown symbol {ch!r} ({count} cells); declare it in "
                    "[layout.symbols] (whsumo import: --symbols) as travel, blocked or a "
                    "station kind",
                )
            if m == "blocked":
                continue
            if m in STEPS:
                arrows[(r, c)] = STEPS[m]
                m = "travel"
            meaning[(r, c)] = m
    return meaning, arrows


def _around(p: Pos) -> list[Pos]:
    r, c = p
    return [(r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)]


def _ways_through(grid: GridMap, stations: dict[Pos, str], travel: set[Pos]) -> set[Pos]:
    """Station cells robots must drive over (see the module docstring), to a fixpoint."""
    drivable = set(travel)
    through: set[Pos] = set()
    changed = True
    while changed:
        changed = False
        for run, (before, after), sides in _station_runs(stations, through):
            if (
                before in drivable
                and after in drivable
                and all(s not in stations and s not in travel for s in sides)
            ):
                through.update(run)
                drivable.update(run)
                changed = True
    # A station with no drivable neighbour: the shortest way through stations to one.
    for p in sorted(stations):
        if p in drivable or any(n in drivable for n in _around(p)):
            continue
        path = _path_to(p, stations, drivable)
        if path is None:
            raise grid.error(
                *p,
                "this station has no travel cell beside it and no way through other "
                "stations to one",
            )
        through.update(path)
        drivable.update(path)
    return through


def _station_runs(stations: dict[Pos, str], taken: set[Pos]):
    """Straight runs of station cells not yet drivable: (cells, (before, after), side cells)."""
    cells = set(stations) - taken
    for axis in ((0, 1), (1, 0)):
        dr, dc = axis
        for p in sorted(cells):
            if (p[0] - dr, p[1] - dc) in cells:
                continue  # not the start of a run
            run = [p]
            while (run[-1][0] + dr, run[-1][1] + dc) in cells:
                run.append((run[-1][0] + dr, run[-1][1] + dc))
            before = (p[0] - dr, p[1] - dc)
            after = (run[-1][0] + dr, run[-1][1] + dc)
            sides = [(q[0] + dc * s, q[1] + dr * s) for q in run for s in (-1, 1)]
            yield run, (before, after), sides


def _path_to(start: Pos, stations: dict[Pos, str], drivable: set[Pos]) -> list[Pos] | None:
    """Station cells from a neighbour of `start` to a cell beside `drivable` (BFS)."""
    parent: dict[Pos, Pos] = {start: start}  # the BFS tree; the start is its own root
    queue = deque([start])
    while queue:
        here = queue.popleft()
        if here != start and any(n in drivable for n in _around(here)):
            path = []
            while here != start:
                path.append(here)
                here = parent[here]
            return path
        for n in _around(here):
            if n in stations and n not in parent:
                parent[n] = here
                queue.append(n)
    return None


def _main_part(
    grid: GridMap, drivable: set[Pos], stations: dict[Pos, str], warnings: list[str]
) -> list[Pos]:
    """Drivable cells outside the main connected part (dropped); an error when a station can
    only be reached from such a part."""
    graph = nx.Graph()
    graph.add_nodes_from(drivable)
    for p in drivable:
        for q in ((p[0] + 1, p[1]), (p[0], p[1] + 1)):
            if q in drivable:
                graph.add_edge(p, q)
    parts = sorted((set(c) for c in nx.connected_components(graph)), key=min)
    if len(parts) <= 1:
        return []
    part_of = {p: i for i, part in enumerate(parts) for p in part}
    served = [{part_of[n] for n in _around(s) if n in part_of} for s in sorted(stations)]
    weight = [sum(1 for s in served if i in s) for i in range(len(parts))]
    main = max(range(len(parts)), key=lambda i: (weight[i], len(parts[i])))
    for s, parts_of_s in zip(sorted(stations), served, strict=True):
        if main not in parts_of_s:
            other = parts[min(parts_of_s)] if parts_of_s else {s}
            raise grid.error(
                *s,
                f"the floor falls apart into {len(parts)} unconnected parts: "
                f"this station lies in a part of {len(other)} cells "
                f"around {grid.at(*min(other))} that no way joins to the main floor",
            )
    lost = sorted(p for i, part in enumerate(parts) if i != main for p in part)
    warnings.append(
        f"{len(parts) - 1} parts of the map no way joins to the main floor are "
        f"dropped ({len(lost)} cells): {_list(lost)}"
    )
    return lost


def _open_cells(drivable: set[Pos], arrows: dict[Pos, Pos]) -> set[Pos]:
    free = drivable - set(arrows)
    out: set[Pos] = set()
    for r, c in free:
        if (r + 1, c) in free and (r, c + 1) in free and (r + 1, c + 1) in free:
            out.update(((r, c), (r + 1, c), (r, c + 1), (r + 1, c + 1)))
    return out


def _regions(open_cells: set[Pos]) -> list[set[Pos]]:
    graph = nx.Graph()
    graph.add_nodes_from(open_cells)
    for p in open_cells:
        for q in ((p[0] + 1, p[1]), (p[0], p[1] + 1)):
            if q in open_cells:
                graph.add_edge(p, q)
    return sorted((set(c) for c in nx.connected_components(graph)), key=min)


def _initial_lines(
    region: set[Pos], passages: set[Pos], wants: _StationWants, pitch: int
) -> tuple[list[int], list[int]]:
    """Lane rows and columns of an open region: where aisles meet it, where its stations want
    a lane beside them, on its outer rows and columns, and every `pitch` in between (avoiding
    the lines stations want clear: a lane cell beside a station must not be a crossing)."""
    rows_req, cols_req = set(), set()
    for r, c in region:
        if (r, c - 1) in passages or (r, c + 1) in passages:
            rows_req.add(r)
        if (r - 1, c) in passages or (r + 1, c) in passages:
            cols_req.add(c)
    rows = [r for r, _ in region]
    cols = [c for _, c in region]
    road_rows = choose_lines(
        min(rows),
        max(rows),
        rows_req,
        pitch,
        wants.rows,
        wants.not_rows,
    )
    road_cols = choose_lines(
        min(cols),
        max(cols),
        cols_req,
        pitch,
        wants.cols,
        wants.not_cols,
    )
    # A lane beside a station must reach a crossing both ways, or it is a dead end: where the
    # lanes across it stop short of the region's edge, the edge gets one.
    for n, along_row in wants.cells:
        axis = 1 if along_row else 0
        across = road_cols if along_row else road_rows
        lo, hi = _run(region, n, axis)
        if not any(lo <= x < n[axis] for x in across):
            across.append(lo)
        if not any(n[axis] < x <= hi for x in across):
            across.append(hi)
    return sorted(set(road_rows)), sorted(set(road_cols))


def _run(region: set[Pos], p: Pos, axis: int) -> tuple[int, int]:
    """The first and last index of the straight run of region cells through p (axis 1: along
    its row, axis 0: along its column)."""
    step = (0, 1) if axis == 1 else (1, 0)
    lo = hi = p
    while (lo[0] - step[0], lo[1] - step[1]) in region:
        lo = (lo[0] - step[0], lo[1] - step[1])
    while (hi[0] + step[0], hi[1] + step[1]) in region:
        hi = (hi[0] + step[0], hi[1] + step[1])
    return lo[axis], hi[axis]


@dataclass
class _StationWants:
    """The lane lines a region's stations want beside them, and the ones they want clear."""

    rows: set[int] = field(default_factory=set)
    cols: set[int] = field(default_factory=set)
    not_rows: set[int] = field(default_factory=set)
    not_cols: set[int] = field(default_factory=set)
    cells: list[tuple[Pos, bool]] = field(default_factory=list)  # (station, lane along its row)


def _station_wants(
    stations: dict[Pos, str],
    through: set[Pos],
    drivable: set[Pos],
    open_cells: set[Pos],
    region_of: dict[Pos, int],
    passages: set[Pos],
) -> dict[int, _StationWants]:
    """Per open region, the lane rows and columns its stations want, and the ones they want
    clear. A station served from open floor wants a lane through one neighbour, along its
    side (a row for a neighbour above or below it, a column for one beside it), and no lane
    across that neighbour. Stations beside an aisle are served by the aisle. Stations with one
    way to be served choose first; the others take an option that leaves those intact."""
    options: dict[Pos, list[tuple[Pos, bool]]] = {}
    for s in sorted(stations):
        if s in through or any(n in drivable and n not in open_cells for n in _around(s)):
            continue
        found = [(n, n[1] == s[1]) for n in _around(s) if n in open_cells]
        if found:
            # a neighbour above or below first: a row past a station is the natural lane
            options[s] = sorted(found, key=lambda o: (not o[1], o[0]))
    want: dict[tuple[int, bool], set[int]] = {}  # (region, lines are rows) -> lines wanted
    clear: dict[tuple[int, bool], set[int]] = {}
    out: dict[int, _StationWants] = {}
    for s in sorted(options, key=lambda s: (len(options[s]), s)):

        def conflicts(option: tuple[Pos, bool]) -> int:
            n, along_row = option
            region = region_of[n]
            line, cross = (n[0], n[1]) if along_row else (n[1], n[0])
            return (line in clear.get((region, along_row), ())) + (
                cross in want.get((region, not along_row), ())
            )

        n, along_row = min(options[s], key=conflicts)
        region = region_of[n]
        line, cross = (n[0], n[1]) if along_row else (n[1], n[0])
        want.setdefault((region, along_row), set()).add(line)
        clear.setdefault((region, not along_row), set()).add(cross)
        wants = out.setdefault(region, _StationWants())
        (wants.rows if along_row else wants.cols).add(line)
        (wants.not_cols if along_row else wants.not_rows).add(cross)
        wants.cells.append((n, along_row))
    return out


def _passages(
    aisles: set[Pos], open_cells: set[Pos], stations: dict[Pos, str], one_way: bool
) -> set[Pos]:
    """Aisle cells of aisle pieces that lead somewhere: touching open floor at two places or
    more (with two lanes per cell, also a dead end that serves a station)."""
    graph = nx.Graph()
    graph.add_nodes_from(aisles)
    for p in aisles:
        for q in ((p[0] + 1, p[1]), (p[0], p[1] + 1)):
            if q in aisles:
                graph.add_edge(p, q)
    out: set[Pos] = set()
    for piece in nx.connected_components(graph):
        contacts = sum(1 for p in piece for n in _around(p) if n in open_cells)
        serves = any(n in stations for p in piece for n in _around(p))
        if contacts >= 2 or (contacts == 1 and serves and not one_way):
            out.update(piece)
    return out


def choose_lines(
    lo: int,
    hi: int,
    required: set[int],
    pitch: int,
    wanted: Set[int] = frozenset(),
    clear: Set[int] = frozenset(),
) -> list[int]:
    """Lane rows (or columns) from `lo` to `hi`: the required and wanted ones, the outer ones
    unless a chosen line is near them, and more wherever the gap is wider than `pitch`. Added
    lines keep three cells from the others (two lane cells between crossings: a one-cell link
    would make a junction cell an entryway) and avoid `clear` where they can."""
    chosen = set(required) | set(wanted)
    if hi - lo == 1:
        chosen |= {lo, hi}
    else:
        for end, inward in ((lo, 1), (hi, -1)):
            if not any(abs(x - end) <= 2 for x in chosen):
                chosen.add(end if end not in clear or end + inward in clear else end + inward)
    ordered = sorted(chosen)
    out = [ordered[0]]
    for b in ordered[1:]:
        pos = out[-1]
        while b - pos > pitch:
            top = min(pos + pitch, b - 3)
            options = [*range(top, pos + 2, -1), *range(top + 1, b - 2)]
            pick = next((x for x in options if x not in clear), None)
            if pick is None:
                break  # a gap wider than the pitch rather than a lane a station wants clear
            pos = pick
            if pos <= out[-1]:
                break
            out.append(pos)
        out.append(b)
    return out


def _edges(
    grid: GridMap,
    drivable: set[Pos],
    arrows: dict[Pos, Pos],
    open_cells: set[Pos],
    region_of: dict[Pos, int],
    lines: dict[int, tuple[list[int], list[int]]],
) -> tuple[list[tuple[Pos, Pos]], dict[frozenset, tuple[Pos, Pos]]]:
    road_rows = {i: set(rows) for i, (rows, _) in lines.items()}
    road_cols = {i: set(cols) for i, (_, cols) in lines.items()}
    edges: list[tuple[Pos, Pos]] = []
    fixed: dict[frozenset, tuple[Pos, Pos]] = {}
    for a in sorted(drivable):
        for step in ((0, 1), (1, 0)):
            b = (a[0] + step[0], a[1] + step[1])
            if b not in drivable:
                continue
            if a in arrows or b in arrows:
                direction = _arrow_edge(grid, a, b, arrows)
                if direction is not None:
                    edges.append((a, b))
                    fixed[frozenset((a, b))] = direction
                continue
            inside = [p for p in (a, b) if p in open_cells]
            if inside:
                region = region_of[inside[0]]
                lanes = road_rows[region] if step == (0, 1) else road_cols[region]
                if (a[0] if step == (0, 1) else a[1]) not in lanes:
                    continue
            edges.append((a, b))
    return edges, fixed


def _arrow_edge(grid: GridMap, a: Pos, b: Pos, arrows: dict[Pos, Pos]) -> tuple[Pos, Pos] | None:
    """The move between neighbours a and b when an arrow is involved, or None for no move: a
    cell with an arrow is left only in the arrow's direction and entered from any other side
    (from behind, or merging in from beside)."""

    def way(x: Pos, y: Pos) -> bool:
        step = (y[0] - x[0], y[1] - x[1])
        back = (-step[0], -step[1])
        return arrows.get(x) in (None, step) and arrows.get(y) != back

    if arrows.get(a) == (b[0] - a[0], b[1] - a[1]) and arrows.get(b) == (a[0] - b[0], a[1] - b[1]):
        raise grid.error(*a, f"the arrows here and at {grid.at(*b)} point at each other")
    if way(a, b):
        return (a, b)
    if way(b, a):
        return (b, a)
    return None


def _prune(
    edges: list[tuple[Pos, Pos]], one_way: bool, fixed: dict[frozenset, tuple[Pos, Pos]]
) -> tuple[set[tuple[Pos, Pos]], set[Pos]]:
    """The edges worth keeping and the cells lost: with one-way lanes only the largest
    2-edge-connected part survives (dead ends and bridges cannot be driven both ways)."""
    graph = nx.Graph()
    graph.add_edges_from(edges)
    cells = set(graph.nodes)
    if graph.number_of_nodes() == 0:
        return set(), set()
    if one_way:
        bridges = set(nx.bridges(graph))
        core = graph.copy()
        core.remove_edges_from(bridges)
        parts = sorted(nx.connected_components(core), key=lambda p: (-len(p), min(p)))
        keep = parts[0]
    else:
        keep = max(nx.connected_components(graph), key=len)
    kept = {tuple(sorted(e)) for e in graph.subgraph(keep).edges}
    return kept, cells - set(keep)


def _degree(edges: set[tuple[Pos, Pos]]) -> dict[Pos, int]:
    out: dict[Pos, int] = {}
    for a, b in edges:
        out[a] = out.get(a, 0) + 1
        out[b] = out.get(b, 0) + 1
    return out


def _check_served(streets: Streets, one_way: bool) -> None:
    """Every station beside a lane cell (two street neighbours): else an error saying why."""
    degree = streets.degree()
    grid = streets.grid
    for p in sorted(streets.stations):
        if p in streets.through:
            if degree.get(p) == 2:
                continue
            reason = "lies on a way through that is not a lane of the floor"
        elif any(degree.get(n) == 2 for n in _around(p)):
            continue
        else:
            near = [n for n in _around(p) if n in streets.dropped]
            if near:
                reason = f"can only be reached over {grid.cells_text(near)}, which " + (
                    "one-way lanes cannot serve (a dead end or the only way "
                    "through); try lanes_per_cell = 2"
                    if one_way
                    else "no way joins to the floor"
                )
            elif any(degree.get(n, 0) > 2 for n in _around(p)):
                reason = "is beside junctions only; a station needs a lane cell beside it"
            else:
                reason = "is beside no lane"
        kind = streets.stations[p]
        raise grid.error(*p, f"this {kind} station {reason}")


def _at(p: Pos) -> str:
    return f"{p[0]}:{p[1]}"


def _list(cells: list[Pos], limit: int = 8) -> str:
    shown = ", ".join(_at(p) for p in cells[:limit])
    return shown + (f" and {len(cells) - limit} more" if len(cells) > limit else "")
