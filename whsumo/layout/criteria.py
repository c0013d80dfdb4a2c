"""Well-formedness checks: the paper's C1, C2 and its three sector criteria, on any layout.

Each check returns a `Check` (name, ok, reason) so `whsumo validate` can report all of them; the
first failed one becomes a `CriterionError`. The checks work on the move graph and the sector
assignment only, so they judge hand-made layouts as strictly as generated ones. A reason says
where: on a floor read from a map (a layout with `describe_cell`, see `whsumo.layout.mapfloor`)
as map positions row:col, elsewhere by cell and sector number.

One-way floors: two neighbouring sectors joined by a one-way link have an entryway one way
only. `sector_single_entryway` therefore reads "exactly one entryway in each direction in which
two sectors meet, and every sector can reach every other" (the planner keys crossings by
(from sector, to sector) and routes on the sector graph, so that is what it needs); on two-way
floors, such as the generated ones, it is the paper's "one entryway each way".

Two-way grid floors (`whsumo.layout.twoway`): stations are road cells and sectors are tiles, so
C2 and "one intersection per sector" are skipped with the reason, and "single entryway" becomes
"every sector reaches every other" (neighbouring tiles meet at many crossings; a robot takes
the one on its way, `whsumo.plan.floor_index`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import networkx as nx
import numpy as np

from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.layout.twoway import TwoWayLayout

CRITERIA = ("C1", "C2", "sector_one_intersection", "sector_single_entryway", "sector_entry_to_exit")


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    reason: str = ""
    skipped: bool = False  # does not apply to this floor kind (`reason` says why); ok is True

    @property
    def mark(self) -> str:
        """How a report marks it: "ok  ", "FAIL" or "skip"."""
        return "skip" if self.skipped else "ok  " if self.ok else "FAIL"


def skipped(name: str, reason: str) -> Check:
    """A criterion that does not apply to this floor kind, and why."""
    return Check(name, True, reason, skipped=True)


def where(layout: Layout, cell: int) -> str:
    """A cell for a message: its map position on a map floor, else its number."""
    describe = getattr(layout, "describe_cell", None)
    return f"cell {cell} at {describe(cell)}" if describe else f"cell {cell}"


def sector_name(layout: Layout, sector: int) -> str:
    """A sector for a message: with the map position of its junction on a map floor."""
    describe = getattr(layout, "describe_cell", None)
    junction = layout.sectors[sector].junction if 0 <= sector < len(layout.sectors) else -1
    if describe is None or junction < 0:
        return f"sector {sector}"
    return f"sector {sector} (junction at {describe(layout.junctions[junction].cells[0])})"


def check_c1(layout: Layout, robots: int) -> Check:
    """C1: no fewer robot stations than robots. On a two-way floor robots beyond its home
    cells start on other cells (`whsumo.layout.endpoints.start_cells`): no more robots than
    cells."""
    n = len(layout.stations_of_kind("robot"))
    if isinstance(layout, TwoWayLayout) and n < robots:
        if robots > layout.n_cells:
            return Check(
                "C1", False, f"{robots} robots (fleet.robots) but only {layout.n_cells} cells"
            )
        return Check(
            "C1",
            True,
            f"{n} home cell{'' if n == 1 else 's'} for {robots} robots: the other {robots - n} "
            "start on endpoint cells",
        )
    if n < robots:
        return Check("C1", False, f"{robots} robots (fleet.robots) but only {n} robot stations")
    return Check("C1", True)


def check_c2(layout: Layout) -> Check:
    """C2: between any two stations a path exists that passes through no other station."""
    if isinstance(layout, TwoWayLayout):
        return skipped(
            "C2",
            "stations are road cells on a two-way floor (others drive round a robot served there)",
        )
    stations = layout.stations
    if len(stations) < 2:
        return Check("C2", True)
    bays = {s.cell for s in stations}
    # a graph of its own, not a view: views are slow to walk on a floor of 100,000 cells
    road = layout.graph.subgraph([c for c in layout.graph.nodes if c not in bays]).copy()
    scc = list(nx.strongly_connected_components(road))
    component = {c: i for i, comp in enumerate(scc) for c in comp}
    condensed = nx.condensation(road, scc)
    leaves = {}
    for s in stations:
        outs = {component[v] for v in layout.graph.successors(s.cell) if v not in bays}
        ins = {component[u] for u in layout.graph.predecessors(s.cell) if u not in bays}
        if not outs or not ins:
            verb = "left" if not outs else "reached"
            return Check(
                "C2", False, f"station {s.name} cannot be {verb} without passing another station"
            )
        leaves[s.name] = (outs, ins)
    if len(scc) == 1:
        return Check("C2", True)
    # Several road components: every station's exits must reach every station's entries.
    reach = {c: nx.descendants(condensed, c) | {c} for c in condensed.nodes}
    for s in stations:
        outs, _ = leaves[s.name]
        reachable = set().union(*(reach[c] for c in outs))
        for t in stations:
            if t is not s and not (leaves[t.name][1] & reachable):
                return Check(
                    "C2",
                    False,
                    f"no path from station {s.name} to {t.name} that passes no other station",
                )
    return Check("C2", True)


def check_one_intersection(layout: Layout) -> Check:
    """Sector criterion 1: each sector holds exactly one intersection."""
    if isinstance(layout, TwoWayLayout):
        return skipped(
            "sector_one_intersection",
            "sectors of a two-way floor are tiles of the grid, not one intersection each",
        )
    junction_cells = np.flatnonzero(layout.kind == CellKind.JUNCTION)
    undirected = layout.graph.subgraph(junction_cells.tolist()).to_undirected()
    count: Counter[int] = Counter()
    for component in nx.connected_components(undirected):
        sectors = {int(layout.sector_of[c]) for c in component}
        if len(sectors) > 1:
            return Check(
                "sector_one_intersection",
                False,
                f"an intersection is split across sectors {sorted(sectors)}"
                + _at(layout, min(component)),
            )
        count[sectors.pop()] += 1
    for sector in layout.sectors:
        if count[sector.id] != 1:
            return Check(
                "sector_one_intersection",
                False,
                f"sector {sector.id} holds {count[sector.id]} intersections"
                + (_at(layout, sector.cells[0]) if sector.cells else ""),
            )
    return Check("sector_one_intersection", True)


def check_single_entryway(layout: Layout) -> Check:
    """Sector criterion 2: between neighbouring sectors exactly one entryway each way they meet,
    and (for one-way links) every sector reaching every other (see the module docstring)."""
    if isinstance(layout, TwoWayLayout):
        return _sectors_connected(layout)
    crossings: Counter = Counter()
    first: dict[tuple[int, int], int] = {}
    for u, v in layout.graph.edges:
        a, b = int(layout.sector_of[u]), int(layout.sector_of[v])
        if a != b:
            crossings[(a, b)] += 1
            first.setdefault((a, b), v)
    for (a, b), n in sorted(crossings.items()):
        if n != 1:
            return Check(
                "sector_single_entryway",
                False,
                f"{n} entryways from {sector_name(layout, a)} into {sector_name(layout, b)}",
            )
    one_way = sorted(k for k in crossings if (k[1], k[0]) not in crossings)
    if one_way:
        graph = nx.DiGraph(list(crossings))
        graph.add_nodes_from(range(len(layout.sectors)))
        for a, b in one_way:
            if not nx.has_path(graph, b, a):
                return Check(
                    "sector_single_entryway",
                    False,
                    f"{sector_name(layout, a)} leads into {sector_name(layout, b)} "
                    "but no entryway leads back",
                )
    return Check("sector_single_entryway", True)


def check_entry_to_exit(layout: Layout) -> Check:
    """Sector criterion 3: in each sector every entryway reaches every exit-way, passing no bay."""
    for sector in layout.sectors:
        inside = [c for c in sector.cells if layout.kind[c] != CellKind.BAY]
        local = layout.graph.subgraph(inside).copy()
        for entry in sector.entryways:
            if layout.kind[entry] == CellKind.BAY:
                return Check(
                    "sector_entry_to_exit",
                    False,
                    f"{sector_name(layout, sector.id)}: entryway "
                    f"{where(layout, entry)} is a station",
                )
            reached = nx.descendants(local, entry) | {entry}
            missing = [x for x in sector.exitways if x not in reached]
            if missing:
                return Check(
                    "sector_entry_to_exit",
                    False,
                    f"{sector_name(layout, sector.id)}: entryway "
                    f"{where(layout, entry)} cannot reach exit-way "
                    f"{where(layout, missing[0])} without passing a station",
                )
    return Check("sector_entry_to_exit", True)


def _sectors_connected(layout: TwoWayLayout) -> Check:
    """On a two-way floor: every sector reaches every other over the sector graph."""
    graph = layout.sector_graph()
    components = list(nx.strongly_connected_components(graph))
    if len(components) > 1:
        apart = min(min(c) for c in components if 0 not in c)
        return Check(
            "sector_single_entryway",
            False,
            f"{sector_name(layout, apart)} cannot be reached from {sector_name(layout, 0)}"
            + _at(layout, layout.sectors[apart].cells[0]),
        )
    return Check(
        "sector_single_entryway",
        True,
        f"two-way floor: {graph.number_of_edges()} sector neighbours, every sector reaches every "
        "other (neighbours meet at several crossings: a robot takes the one on its way)",
    )


def _at(layout: Layout, cell: int) -> str:
    describe = getattr(layout, "describe_cell", None)
    return f" (at {describe(cell)})" if describe else ""


def check_all(layout: Layout, robots: int, start_file: str = "") -> list[Check]:
    """Every criterion, in the order of CRITERIA; with a `start_file` (fleet.start_file) the
    robots start on its cells, not at robot stations, so C1 does not apply."""
    c1 = (
        skipped("C1", f"robots start on the cells of {start_file} (fleet.start_file)")
        if start_file
        else check_c1(layout, robots)
    )
    return [
        c1,
        check_c2(layout),
        check_one_intersection(layout),
        check_single_entryway(layout),
        check_entry_to_exit(layout),
    ]
