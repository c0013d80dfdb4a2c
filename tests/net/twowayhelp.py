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
    layout: Layout, cells: list[int], goals: dict[int, int], horizon: int = 8
) -> dict[int, list[int]]:
    """Conflict-free plans (no shared cell, no swap) for every robot from `cells`: prioritised
    space-time A* over the whole floor, robot 0 first; robots without a goal stay."""
    import networkx as nx

    from whsumo.plan.motion import Agent, Reservations, SectorWorld, space_time_astar

    succ = [sorted(layout.graph.successors(c)) for c in range(layout.n_cells)]
    world = SectorWorld(succ=succ, allowed=lambda c: True)
    reservations = Reservations()
    plans: dict[int, list[int]] = {}
    # robots without a goal (or at it) first: they hold their cells
    order = sorted(range(len(cells)), key=lambda r: (r in goals and goals[r] != cells[r], r))
    for robot in order:
        goal = goals.get(robot, cells[robot])
        dist = nx.single_source_shortest_path_length(layout.graph.reverse(copy=False), goal)
        path, _ = space_time_astar(
            world,
            Agent(robot, cells[robot], goal, no_enter=frozenset()),
            dict(dist),
            reservations,
            horizon,
        )
        path = path + [path[-1]] * (horizon + 1 - len(path))
        reservations.add_path(robot, path, hold_end=True)
        plans[robot] = path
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


def two_way_scenario(robots: int, **sim):
    """A scenario of `robots` robots at 1 m cells for a hand-made two-way floor."""
    from exporthelp import small_grid

    from whsumo.config import parse_scenario, to_dict

    raw = to_dict(small_grid(cell_m=1.0))
    raw["fleet"] = {"robots": robots}
    raw["sim"] = {**raw["sim"], **sim}
    return parse_scenario(raw, source="<two-way>")
