"""A two-way grid floor built by hand from a free mask (until the floor kind has its builder).

Every free cell is a cell (id in map order, row 0 first; x = col, y = height-1-row), joined
both ways with its 4-adjacent free cells; a cell with three or four free neighbours is a
JUNCTION, the others LANE; no bays; stations (named in `stations`: map position -> kind) have
`cell == access`. Imported by name (tests/ is not a package).
"""

from __future__ import annotations

from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind, Station


def two_way_layout(
    rows: list[str] | tuple[str, ...],
    *,
    cell_m: float = 1.0,
    stations: dict[tuple[int, int], str] | None = None,
    name: str = "twoway",
) -> Layout:
    """The two-way floor of `rows` (characters; `@` and `T` are walls, anything else free)."""
    height, width = len(rows), len(rows[0])
    free = [(r, c) for r in range(height) for c in range(width) if rows[r][c] not in "@T"]
    cell_of = {rc: i for i, rc in enumerate(free)}
    moves = []
    degree = [0] * len(free)
    for (r, c), i in cell_of.items():
        for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            j = cell_of.get((r + dr, c + dc))
            if j is not None:
                moves.append((i, j))
                degree[i] += 1
    kinds = [CellKind.JUNCTION if d >= 3 else CellKind.LANE for d in degree]
    made: list[Station] = []
    counts: dict[str, int] = {}
    for (r, c), kind in sorted((stations or {}).items()):
        index = counts.get(kind, 0)
        counts[kind] = index + 1
        cell = cell_of[(r, c)]
        made.append(Station(f"{kind}{index}", kind, index, kind, cell, cell))
    return Layout(
        cell_m=cell_m,
        size_cells=(width, height),
        xy=[(c, height - 1 - r) for r, c in free],
        kinds=kinds,
        moves=moves,
        stations=made,
        junctions=[],
        links=[],
        sector_of=[0] * len(free),
        name=name,
    )


def plan_step(
    layout: Layout, cells: list[int], goals: dict[int, int], horizon: int = 20
) -> dict[int, list[int]]:
    """Conflict-free plans (no shared cell, no swap) for every robot from `cells`, `horizon`
    steps long: conflict-based search over the whole floor (whsumo.plan.motion.cbs) for the
    robots with a goal elsewhere; the others stay where they are."""
    import networkx as nx

    from whsumo.plan.motion import Agent, Reservations, SectorWorld, cbs

    succ = [sorted(layout.graph.successors(c)) for c in range(layout.n_cells)]
    world = SectorWorld(succ=succ, allowed=lambda c: True)
    reverse = layout.graph.reverse(copy=False)
    dist_cache: dict[int, dict[int, int]] = {}

    def dist_for(goal: int) -> dict[int, int]:
        if goal not in dist_cache:
            dist_cache[goal] = dict(nx.single_source_shortest_path_length(reverse, goal))
        return dist_cache[goal]

    moving = [r for r in range(len(cells)) if goals.get(r, cells[r]) != cells[r]]
    background = Reservations()
    for robot in range(len(cells)):
        if robot not in moving:  # it stays: its cell is held for the whole window
            background.add_path(robot, [cells[robot]], hold_end=True)
    background.cover(horizon)
    plans = {r: [cells[r]] * (horizon + 1) for r in range(len(cells)) if r not in moving}
    if moving:
        agents = [Agent(r, cells[r], goals[r]) for r in moving]
        paths = cbs(world, agents, dist_for, background, horizon, budget=500)
        assert paths is not None, "the test floor's robots found no conflict-free plans"
        plans.update({r: p + [p[-1]] * (horizon + 1 - len(p)) for r, p in paths.items()})
    return plans


# A small two-way floor: three aisles joined by four cross aisles, shelves (@) between.
SMALL_ROWS = (
    "..........",
    ".@@.@@.@@.",
    "..........",
    ".@@.@@.@@.",
    "..........",
)
SMALL_STATIONS = {
    (0, 1): "robot",
    (0, 5): "robot",
    (4, 8): "robot",
    (2, 1): "task",
    (2, 2): "task",
    (4, 1): "working",
    (4, 2): "working",
}


def cell_of(layout: Layout, row: int, col: int) -> int:
    """The cell at map position row:col."""
    return layout.cell_at[(col, layout.height_cells - 1 - row)]


def two_way_scenario(robots: int, tasks: int = 3, faults: bool = True, **sim):
    """A scenario of `robots` robots at 1 m cells for a hand-made two-way floor (`faults`
    False: uncertainty level 0)."""
    from exporthelp import small_grid

    from whsumo.config import parse_scenario, to_dict

    raw = to_dict(small_grid(cell_m=1.0))
    raw["fleet"] = {"robots": robots}
    raw["tasks"] = {**raw["tasks"], "count": tasks}
    raw["sim"] = {**raw["sim"], **sim}
    if not faults:
        raw["uncertainty"] = {**raw["uncertainty"], "level": 0}
    return parse_scenario(raw, source="<two-way>")
