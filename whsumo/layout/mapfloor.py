"""A whsumo floor (`Layout`) from a grid map: lanes, junctions, links, stations and sectors.

The street network (`whsumo.layout.streets`) says which map cells robots drive on; this module
gives it whsumo cells. With `lanes_per_cell = 1` each map cell is one cell of a one-way lane
(`whsumo.layout.orient` picks the directions): a cell with two street neighbours is a lane
cell (straight or bent), one with more is a junction cell, and neighbouring junction cells are
one junction (if its entries cannot reach all its exits its inner moves are made two-way, which
lets robots turn round in a pair of crossings). With `lanes_per_cell = 2` each map cell is 2 x 2
cells: a street cell carries a lane each way (right-hand traffic, bends included), a crossing,
a T or a dead end is a 2 x 2 roundabout driven anticlockwise, as in the grid generator.

Stations (cells named `row:col`, their map position, in the area of their map symbol):
- a station cell off the lanes is a bay entered from and left to one neighbouring lane cell
  (the one with the fewest bays so far): a dead end, so C2 holds and a parked robot blocks nobody;
- a station cell on a way through stays a lane cell; its bay lies beside it, in a blocked
  neighbour (the pod whose pick face it is), one bay per blocked cell (a bipartite matching);
- with `robot_stations = "free"` every free cell beside a lane (open floor between lanes) is
  a robot station bay too.
A link that would start and end at one junction, or a second link between the same two
junctions (in the same direction), is split by a junction in its middle cell, so every sector
(one per junction) meets each neighbour at one entryway per direction. A one-way link of a
single cell between two crossings (two lanes a cell apart, crossed by a third) is taken out when
the floor stays strongly connected without it (its cell becomes free floor), else its cell
joins the two crossings into one junction: a junction cell must never be a sector's entryway.
Map positions of every cell are kept (`MapLayout.map_position`) so criteria and pictures can
say where things are.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Collection, Hashable, Mapping
from typing import TypeVar, cast

import networkx as nx

from whsumo.config import MapLayoutConfig
from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.layout.gridmap import GridMap, read_map, symbol_list
from whsumo.layout.limits import check_cells
from whsumo.layout.model import CellKind, Junction, Link, Station
from whsumo.layout.orient import Chain, OrientationError, chains, line_directions, orient
from whsumo.layout.streets import Pos, Streets, plan_streets

FREE_AREA = "free"
Slot = TypeVar("Slot", bound=Hashable)  # a place a station's bay may take (see `_match`)

# lanes_per_cell = 2: the four cells of a map cell, as (dx, dy) in floor cells (y up).
SW, SE, NW, NE = (0, 0), (1, 0), (0, 1), (1, 1)
RING = ((SW, SE), (SE, NE), (NE, NW), (NW, SW))  # anticlockwise
# (map step to the neighbour) -> the two cells of a map cell on that side, and the inner
# corner cell of a bend towards two sides
SIDE = {(0, 1): (SE, NE), (0, -1): (SW, NW), (-1, 0): (NW, NE), (1, 0): (SW, SE)}
FACING = {
    (0, 1): {SE: SW, NE: NW},
    (0, -1): {SW: SE, NW: NE},
    (-1, 0): {NW: SW, NE: SE},
    (1, 0): {SW: NW, SE: NE},
}


class MapLayout(Layout):
    """A `Layout` read from a grid map; knows each cell's map position and what was dropped."""

    def __init__(
        self,
        *,
        grid: GridMap,
        lanes_per_cell: int,
        map_pos: list[Pos],
        streets: Streets,
        spare: Collection[Pos] = frozenset(),
        **parts,
    ) -> None:
        self.grid = grid
        self.lanes_per_cell = lanes_per_cell
        self.map_pos = map_pos
        self.dropped = streets.dropped
        self.unused = tuple(sorted(streets.unused | set(spare)))
        self.warnings = streets.warnings
        self.streets = streets
        super().__init__(**parts)

    def map_position(self, cell: int) -> Pos:
        """The map row and column of a floor cell."""
        return self.map_pos[cell]

    def describe_cell(self, cell: int) -> str:
        r, c = self.map_pos[cell]
        return f"{r}:{c}"

    def map_cells_xy(self, cells) -> list[tuple[int, int]]:
        """Floor cell positions (x, y, lower left) covering the given map positions."""
        n = self.lanes_per_cell
        out: list[tuple[int, int]] = []
        for r, c in cells:
            y0 = (self.grid.height - 1 - r) * n
            out.extend((c * n + dx, y0 + dy) for dx in range(n) for dy in range(n))
        return out


def build_map_layout(
    config: MapLayoutConfig, source: str = "<memory>", name: str = "floor"
) -> MapLayout:
    """The floor of the map `config.map` (see the module docstring)."""
    grid = read_map(config.map, comments="#" not in config.symbols)
    n = config.lanes_per_cell
    check_cells(
        grid.height * grid.width * n * n,
        source,
        "layout.map",
        f"{grid.source}: a {grid.height} x {grid.width} map at {n} x {n} cells per map cell",
        "use lanes_per_cell = 1 or a smaller map",
    )
    if n == 2 and any(
        m in ("east", "west", "north", "south")
        for m in (config.symbols.get(ch) for ch in grid.symbols())
    ):
        raise InputError(
            source,
            "layout.lanes_per_cell",
            "the map fixes lane directions "
            "(arrows), which lanes_per_cell = 2 (a lane each way) cannot keep; "
            "use lanes_per_cell = 1",
        )
    streets = plan_streets(grid, config.symbols, n, config.open_pitch)
    if n == 1:
        parts, map_pos, spare = _one_lane(streets, config, source)
    else:
        (parts, map_pos), spare = _two_lanes(streets, config, source), set()
    return MapLayout(
        grid=grid,
        lanes_per_cell=n,
        map_pos=map_pos,
        streets=streets,
        spare=spare,
        name=name,
        **parts,
    )


# -- the junctions and chains of the street network --------------------------------------------


def _groups(junction_cells: set[Pos], edges) -> dict[Pos, int]:
    graph = nx.Graph()
    graph.add_nodes_from(junction_cells)
    graph.add_edges_from((a, b) for a, b in edges if a in junction_cells and b in junction_cells)
    comps = sorted((sorted(c) for c in nx.connected_components(graph)), key=lambda c: c[0])
    return {p: i for i, comp in enumerate(comps) for p in comp}


def _split_links(
    found: list[Chain], junctions: set[Pos], streets: Streets, directed: bool, source: str
) -> set[Pos]:
    """Junction cells after splitting links that start and end at one junction or repeat
    another link between the same two junctions (see the module docstring)."""
    junctions = set(junctions)
    for _ in range(len(found) + 1):
        group = _groups(junctions, streets.edges)
        split: list[Pos] = []
        between: dict = defaultdict(list)
        for chain in found:
            inner = [p for p in chain.cells if p not in junctions]
            if not inner:
                continue
            if chain.cells[0] not in junctions:  # a closed loop with no junction at all
                split.append(chain.cells[0])
                continue
            for piece in _pieces(chain, junctions):
                if directed and len(piece) == 3 and not _beside_station(piece[1], streets):
                    # A one-cell lane between two junctions would make a junction cell the
                    # entryway of the next sector: the cell joins the two into one junction.
                    split.append(piece[1])
                    continue
                a, b = group[piece[0]], group[piece[-1]]
                between[(a, b) if directed else frozenset((a, b))].append(piece)
        for key, pieces in between.items():
            loop = len(key) == 1 if not directed else key[0] == key[1]
            # Keep the shortest of repeated links (none of a loop); split the others.
            pieces.sort(key=lambda piece: (len(piece), piece))
            for piece in pieces if loop else pieces[1:]:
                cell = _middle(piece, streets, directed)
                if cell is None:
                    where = ", ".join(f"{r}:{c}" for r, c in piece[1:-1][:6])
                    raise InputError(
                        streets.grid.source,
                        "layout.map",
                        f"a lane of "
                        f"{len(piece) - 2} cells ({where}) "
                        + (
                            "loops back to its own junction"
                            if loop
                            else "repeats another between the same two junctions"
                        )
                        + " and is too short to split into two",
                    )
                split.append(cell)
        if not split:
            return junctions
        junctions.update(split)
    return junctions


def _beside_station(p: Pos, streets: Streets) -> bool:
    return p in streets.through or any(n in streets.stations for n in _around(p))


def _pieces(chain: Chain, junctions: set[Pos]) -> list[list[Pos]]:
    """The chain cut at its junction cells: lists from a junction cell to the next."""
    out, current = [], [chain.cells[0]]
    for p in chain.cells[1:]:
        current.append(p)
        if p in junctions:
            if len(current) > 2:
                out.append(current)
            current = [p]
    return out


def _middle(piece: list[Pos], streets: Streets, directed: bool) -> Pos | None:
    """The inner cell where a junction-to-junction piece is split: near its middle, leaving
    two lane cells either side with one-way lanes (a one-cell lane would join the new
    junction to its neighbour) and one with two, and not a cell that carries or serves a
    station if that can be helped. None when the piece is too short."""
    inner = piece[1:-1]
    margin = 2 if directed else 1
    options = range(margin, len(inner) - margin)
    if not options:
        return None
    mid = (len(inner) - 1) / 2

    def key(i: int):
        p = inner[i]
        near = any(q in streets.stations for q in _around(p))
        return (p in streets.through, near, abs(i - mid), i)

    return inner[min(options, key=key)]


# -- one lane per map cell ---------------------------------------------------------------------


def _one_lane(streets: Streets, config: MapLayoutConfig, source: str):
    grid = streets.grid
    h_rows = sorted({a[0] for a, b in streets.edges if a[0] == b[0]})
    v_cols = sorted({a[1] for a, b in streets.edges if a[1] == b[1]})
    row_dir, col_dir = line_directions(h_rows, -1), line_directions(v_cols, +1)

    def prefer(a: Pos, b: Pos) -> int:
        if a[0] == b[0]:
            return row_dir.get(a[0], 0) * (1 if b[1] > a[1] else -1)
        return col_dir.get(a[1], 0) * (1 if b[0] > a[0] else -1)

    try:
        oriented = orient(streets.edges, prefer, streets.fixed)
    except OrientationError as exc:
        # orient names cells of the edges it was given, and those are map positions
        named = cast(tuple[Pos, ...], exc.cells)
        r, c = named[0]
        raise grid.error(r, c, f"{exc.reason}: {grid.cells_text(named)}") from None
    oriented, spare = _drop_short_links(oriented, streets)
    degree: dict[Pos, int] = defaultdict(int)
    for chain in oriented:
        for a, b in zip(chain.cells, chain.cells[1:], strict=False):
            degree[a] += 1
            degree[b] += 1
    junctions = {p for p, d in degree.items() if d >= 3}
    junctions = _split_links(oriented, junctions, streets, True, source)
    moves = {(a, b) for ch in oriented for a, b in zip(ch.cells, ch.cells[1:], strict=False)}
    moves |= _open_junctions(junctions, moves)
    cells = sorted(streets.road - spare)
    index = {p: i for i, p in enumerate(cells)}
    xy = [(c, grid.height - 1 - r) for r, c in cells]
    kinds = [CellKind.JUNCTION if p in junctions else CellKind.LANE for p in cells]
    map_pos = list(cells)
    builder = _Floor(config, grid, xy, kinds, [(index[a], index[b]) for a, b in moves], map_pos)
    lanes = {p for p in cells if p not in junctions}
    _one_lane_stations(builder, streets, config, index, lanes, spare)
    parts = builder.parts(source, (grid.width, grid.height), config.cell_m)
    return parts, builder.map_pos, spare


def _drop_short_links(oriented: list[Chain], streets: Streets) -> tuple[list[Chain], set[Pos]]:
    """Take out one-cell lanes between two crossings (two lanes a cell apart crossing a third)
    where the floor stays strongly connected without them and no station needs them: such a
    lane would join its two crossings into one junction of cells in a row, which SUMO cannot
    shape to the cells. Returns the chains, rebuilt, and the cells taken out."""
    spare = {
        ch.cells[1]
        for ch in oriented
        if len(ch.cells) == 3
        and ch.cells[0] != ch.cells[2]
        and not _beside_station(ch.cells[1], streets)
    }
    if not spare:
        return oriented, set()
    kept = [ch for ch in oriented if not (len(ch.cells) == 3 and ch.cells[1] in spare)]
    graph = nx.DiGraph()
    for chain in kept:
        nx.add_path(graph, chain.cells)
    if not nx.is_strongly_connected(graph):
        return oriented, set()
    direction = {(a, b) for ch in kept for a, b in zip(ch.cells, ch.cells[1:], strict=False)}
    rebuilt: list[Chain[Pos]] = []
    for chain in chains([tuple(sorted(e)) for e in direction]):
        forward = (chain.cells[0], chain.cells[1]) in direction
        rebuilt.append(chain if forward else chain.reversed())
    return rebuilt, spare


def _open_junctions(junctions: set[Pos], moves: set[tuple[Pos, Pos]]) -> set[tuple[Pos, Pos]]:
    """Reverse moves inside junctions whose entries do not all reach all their exits (a pair
    of crossings between two one-way lanes each way): robots turn round there.

    One pass over the moves sorts each into its junction's inner moves, entries and exits
    (in the moves' order, so the junction graphs and the result are built as by a scan per
    junction); each entry's reach is searched once, within its junction."""
    group = _groups(junctions, list(moves))
    members: dict[int, list[Pos]] = defaultdict(list)
    for p, g in group.items():
        members[g].append(p)
    inner: dict[int, list[tuple[Pos, Pos]]] = defaultdict(list)
    entries: dict[int, set[Pos]] = defaultdict(set)
    exits: dict[int, set[Pos]] = defaultdict(set)
    for a, b in moves:
        group_a, group_b = group.get(a), group.get(b)
        if group_a is not None and group_a == group_b:
            inner[group_a].append((a, b))
            continue
        if group_b is not None:
            entries[group_b].add(b)
        if group_a is not None:
            exits[group_a].add(a)
    extra = set()
    for g, cells in members.items():
        if len(cells) < 2:
            continue
        graph = nx.DiGraph()
        graph.add_nodes_from(cells)
        graph.add_edges_from(inner[g])
        if all(exits[g] <= nx.descendants(graph, e) | {e} for e in entries[g]):
            continue
        extra |= {(b, a) for a, b in graph.edges}
    return extra


def _match(slots: Mapping[Pos, list[Slot]], grid: GridMap) -> dict[Pos, Slot]:
    """One free slot per station (maximum bipartite matching); an error naming a station that
    gets none."""
    graph = nx.Graph()
    stations = [("s", p) for p in slots]
    graph.add_nodes_from(stations)
    for p, options in slots.items():
        for slot in options:
            graph.add_edge(("s", p), ("b", slot))
    matching = nx.bipartite.hopcroft_karp_matching(graph, top_nodes=stations) if slots else {}
    out = {}
    for p in slots:
        matched = matching.get(("s", p))
        if matched is None:
            raise grid.error(
                *p,
                "this station lies on a way through and no blocked "
                "cell beside it is free for its bay (a robot parks beside the lane, "
                "in the pod it serves)",
            )
        out[p] = matched[1]
    return out


def _around(p: Pos) -> list[Pos]:
    r, c = p
    return [(r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)]


# -- two lanes per map cell --------------------------------------------------------------------


def _two_lanes(streets: Streets, config: MapLayoutConfig, source: str):
    grid = streets.grid
    degree = streets.degree()
    junctions = {p for p in streets.road if degree.get(p, 0) != 2}
    junctions = _split_links(chains(streets.edges), junctions, streets, False, source)
    neighbours: dict[Pos, list[Pos]] = defaultdict(list)
    for a, b in streets.edges:
        neighbours[a].append((b[0] - a[0], b[1] - a[1]))
        neighbours[b].append((a[0] - b[0], a[1] - b[1]))
    blocks = sorted(streets.road)
    cell_of: dict[tuple[Pos, tuple[int, int]], int] = {}
    xy: list[tuple[int, int]] = []
    kinds: list[CellKind] = []
    map_pos: list[Pos] = []
    for p in blocks:
        for sub in (SW, SE, NW, NE):
            cell_of[(p, sub)] = len(xy)
            xy.append(_sub_xy(grid, p, sub))
            kinds.append(CellKind.JUNCTION if p in junctions else CellKind.LANE)
            map_pos.append(p)
    moves = []
    for p in blocks:
        for a, b in _inner_moves(p in junctions, neighbours[p]):
            moves.append((cell_of[(p, a)], cell_of[(p, b)]))
    for a, b in streets.edges:
        if a[0] == b[0]:  # b east of a
            moves += [(cell_of[(a, SE)], cell_of[(b, SW)]), (cell_of[(b, NW)], cell_of[(a, NE)])]
        else:  # b south of a (below it on the floor)
            moves += [(cell_of[(b, NE)], cell_of[(a, SE)]), (cell_of[(a, SW)], cell_of[(b, NW)])]
    builder = _Floor(config, grid, xy, kinds, moves, map_pos, sub=True)
    lanes = {p for p in blocks if p not in junctions}

    _two_lane_stations(builder, streets, config, cell_of, lanes)
    parts = builder.parts(source, (2 * grid.width, 2 * grid.height), config.cell_m / 2)
    return parts, builder.map_pos


def _one_lane_stations(
    builder, streets: Streets, config: MapLayoutConfig, index: dict, lanes: set, spare: set
) -> None:
    """The stations of a one-lane floor: bays off a lane, bays of ways through in a blocked
    cell beside them, and (robot_stations = "free") robot bays in free cells beside lanes."""
    grid = streets.grid
    blocked = _blocked(streets)
    for p in sorted(streets.stations):
        kind = streets.stations[p]
        if p in streets.through:
            continue
        options = [index[n] for n in _around(p) if n in lanes]
        builder.bay(p, kind, grid.rows[p[0]][p[1]], (p[1], grid.height - 1 - p[0]), options, p)
    # Ways through: bays in the blocked cells beside them, one each.
    slots = {
        p: [(b, (b[1], grid.height - 1 - b[0])) for b in _around(p) if b in blocked]
        for p in sorted(streets.through)
    }
    for p, (b, bxy) in _match(slots, grid).items():
        builder.bay(p, streets.stations[p], grid.rows[p[0]][p[1]], bxy, [index[p]], b)
    if config.robot_stations == "free":
        taken = {p for p in builder.used_positions}
        for p in sorted(streets.unused | spare):
            if p in taken:
                continue
            options = [index[n] for n in _around(p) if n in lanes]
            if options:
                builder.bay(p, "robot", FREE_AREA, (p[1], grid.height - 1 - p[0]), options, p)


def _two_lane_stations(
    builder, streets: Streets, config: MapLayoutConfig, cell_of: dict, lanes: set
) -> None:
    """The stations of a two-lane floor (as `_one_lane_stations`, on the 2 x 2 cells)."""
    grid = streets.grid
    blocked = _blocked(streets)

    def facing(p: Pos, n: Pos) -> list[tuple[int, tuple[int, int]]]:
        """(access cell in block n, bay position in map cell p) pairs on their common side."""
        step = (p[0] - n[0], p[1] - n[1])
        return [(cell_of[(n, sub)], _sub_xy(grid, p, FACING[step][sub])) for sub in SIDE[step]]

    for p in sorted(streets.stations):
        if p in streets.through:
            continue
        options = [pair for n in _around(p) if n in lanes for pair in facing(p, n)]
        builder.bay_pairs(p, streets.stations[p], grid.rows[p[0]][p[1]], options, p)
    slots, pairs = _through_slots(streets, cell_of, blocked)
    for p, (b, bsub) in _match(slots, grid).items():
        builder.bay_pairs(p, streets.stations[p], grid.rows[p[0]][p[1]], [pairs[(p, b, bsub)]], b)
    if config.robot_stations == "free":
        taken = set(builder.used_positions)
        for p in sorted(streets.unused):
            if p in taken:
                continue
            options = [pair for n in _around(p) if n in lanes for pair in facing(p, n)]
            if options:
                builder.bay_pairs(p, "robot", FREE_AREA, options[:1], p)


def _through_slots(streets: Streets, cell_of: dict, blocked: set[Pos]) -> tuple[dict, dict]:
    """Ways through on a two-lane floor: a bay in a blocked neighbour's cell on the common
    side. A corner cell of a blocked map cell faces two neighbours, so the matching is over
    (map cell, cell) slots: (map cell -> slots, (map cell, slot) -> (access cell, bay))."""
    grid = streets.grid
    slots: dict[Pos, list[tuple[Pos, tuple[int, int]]]] = {}
    pairs: dict[tuple[Pos, Pos, tuple[int, int]], tuple[int, tuple[int, int]]] = {}
    for p in sorted(streets.through):
        slots[p] = []
        for b in _around(p):
            if b not in blocked:
                continue
            for sub, bsub in FACING[(b[0] - p[0], b[1] - p[1])].items():
                slots[p].append((b, bsub))
                pairs[(p, b, bsub)] = (cell_of[(p, sub)], _sub_xy(grid, b, bsub))
    return slots, pairs


def _blocked(streets: Streets) -> set[Pos]:
    """The map cells that are neither travel nor stations."""
    grid = streets.grid
    return {
        (r, c)
        for r in range(grid.height)
        for c in range(grid.width)
        if (r, c) not in streets.meaning
    }


def _sub_xy(grid: GridMap, p: Pos, sub: tuple[int, int]) -> tuple[int, int]:
    return (2 * p[1] + sub[0], 2 * (grid.height - 1 - p[0]) + sub[1])


def _inner_moves(junction: bool, steps: list[Pos]) -> list[tuple]:
    """The moves inside a map cell of two lanes: the whole ring for a junction, else the ring
    without the moves of the cells a straight street or a bend does not use."""
    if junction:
        return list(RING)
    sides = set(steps)
    if sides == {(0, 1), (0, -1)}:
        return [(SW, SE), (NE, NW)]
    if sides == {(1, 0), (-1, 0)}:
        return [(SE, NE), (NW, SW)]
    vertical = next(s for s in sides if s[1] == 0)
    horizontal = next(s for s in sides if s[0] == 0)
    inner = (1 if horizontal[1] > 0 else 0, 1 if vertical[0] < 0 else 0)
    return [m for m in RING if inner not in m]


# -- assembling the floor model ----------------------------------------------------------------


class _Floor:
    """Road cells and moves, then bays, then the floor model's junctions, links and stations."""

    def __init__(
        self, config: MapLayoutConfig, grid: GridMap, xy, kinds, moves, map_pos, sub: bool = False
    ) -> None:
        self.config = config
        self.grid = grid
        self.xy = list(xy)
        self.kinds = list(kinds)
        self.moves = list(moves)
        self.map_pos = list(map_pos)
        self.sub = sub
        self.bays: list[tuple[Pos, str, str, int, int]] = []  # (station, kind, area, bay, access)
        self.used_positions: set[Pos] = set()
        self.bays_at: dict[int, int] = defaultdict(int)

    def bay(
        self, station: Pos, kind: str, area: str, bay_xy, options: list[int], bay_pos: Pos
    ) -> None:
        self.bay_pairs(station, kind, area, [(a, bay_xy) for a in options], bay_pos)

    def bay_pairs(self, station: Pos, kind: str, area: str, options, bay_pos: Pos) -> None:
        """A bay for `station` at the (access cell, bay position) option whose access cell has
        the fewest bays so far."""
        if not options:
            raise self.grid.error(*station, f"this {kind} station is beside no lane cell")
        access, bay_xy = min(options, key=lambda o: (self.bays_at[o[0]], options.index(o)))
        self.bays_at[access] += 1
        cell = len(self.xy)
        self.xy.append(bay_xy)
        self.kinds.append(CellKind.BAY)
        self.moves += [(access, cell), (cell, access)]
        self.map_pos.append(bay_pos)
        self.used_positions.add(station)
        self.bays.append((station, kind, area, cell, access))

    def parts(self, source: str, size: tuple[int, int], cell_m: float) -> dict:
        junction_cells = [i for i, k in enumerate(self.kinds) if k == CellKind.JUNCTION]
        road_moves = [
            (a, b)
            for a, b in self.moves
            if self.kinds[a] != CellKind.BAY and self.kinds[b] != CellKind.BAY
        ]
        succ: dict[int, list[int]] = defaultdict(list)
        for a, b in road_moves:
            succ[a].append(b)
        graph = nx.Graph()
        graph.add_nodes_from(junction_cells)
        graph.add_edges_from(
            (a, b)
            for a, b in road_moves
            if self.kinds[a] == CellKind.JUNCTION and self.kinds[b] == CellKind.JUNCTION
        )
        groups = sorted(
            (sorted(c) for c in nx.connected_components(graph)),
            key=lambda c: (self.map_pos[c[0]], c[0]),
        )
        junction_of = {c: j for j, cells in enumerate(groups) for c in cells}
        junctions = []
        for j, cells in enumerate(groups):
            cx = sum(self.xy[c][0] + 0.5 for c in cells) / len(cells) * cell_m
            cy = sum(self.xy[c][1] + 0.5 for c in cells) / len(cells) * cell_m
            junctions.append(Junction(j, tuple(cells), (round(cx, 6), round(cy, 6))))
        links, covered = [], set()
        for j in junction_cells:
            for first in sorted(succ[j]):
                if self.kinds[first] != CellKind.LANE:
                    continue
                lane = [first]
                while self.kinds[lane[-1]] == CellKind.LANE:
                    nxt = succ[lane[-1]]
                    if len(nxt) != 1:
                        raise AssertionError(
                            f"lane cell {self.map_pos[lane[-1]]} has {len(nxt)} ways on"
                        )
                    lane.append(nxt[0])
                entry = lane.pop()
                covered.update(lane)
                links.append((junction_of[j], self.map_pos[first], j, lane, entry))
        links.sort(key=lambda item: (item[0], item[1], item[2]))
        link_objs = [
            Link(i, junction_of[j], junction_of[entry], tuple(lane), j, entry)
            for i, (_, _, j, lane, entry) in enumerate(links)
        ]
        stray = [i for i, k in enumerate(self.kinds) if k == CellKind.LANE and i not in covered]
        if stray:
            raise AssertionError(f"lane cells on no link, first at {self.map_pos[stray[0]]}")
        stations = self._stations()
        if not any(s.kind == "robot" for s in stations):
            declared = symbol_list(s for s, m in self.config.symbols.items() if m == "robot")
            found = f"no cell is one of the symbols declared robot ({declared or 'none'})"
            if self.config.robot_stations == "free":
                advice = (
                    f'{found} and, with robot_stations = "free", no free cell lies beside a '
                    "lane; declare a symbol a robot station ([layout.symbols]; when "
                    "importing, --symbols X=robot)"
                )
            else:
                advice = (
                    f"{found}; park idle robots in the free cells beside the lanes with "
                    'robot_stations = "free" (when importing, --robot-stations free) or '
                    "declare a symbol a robot station"
                )
            raise InputError(
                source, "layout.robot_stations", f"the map has no robot station: {advice}"
            )
        return {
            "cell_m": cell_m,
            "size_cells": size,
            "xy": self.xy,
            "kinds": self.kinds,
            "moves": self.moves,
            "stations": stations,
            "junctions": junctions,
            "links": link_objs,
        }

    def _stations(self) -> list[Station]:
        out = []
        counters: dict[str, int] = defaultdict(int)
        order = sorted(self.bays, key=lambda b: (b[1], b[0]))
        for station, kind, area, cell, access in order:
            name = f"{station[0]}:{station[1]}"
            out.append(Station(name, kind, counters[kind], area, cell, access))
            counters[kind] += 1
        return out
