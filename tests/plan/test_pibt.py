"""PIBT: distance tables, one joint step, and the lifelong planner on small hand-made floors."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from fieldhelp import two_way_floor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from whsumo.plan.pibt import (
    EXTRA_TABLES,
    UNREACHABLE,
    DistanceTables,
    PibtPlanner,
    alternate_aisles,
    crisscross_costs,
    csr_from_successors,
    pibt_step,
)


class Floor:
    """A two-way floor of a picture: its compressed rows and cell lookups by row:col."""

    def __init__(self, rows: list[str]) -> None:
        layout = two_way_floor(rows)
        self.graph = layout.graph
        self.succ = [sorted(layout.graph.successors(c)) for c in range(layout.n_cells)]
        self.indptr, self.indices = csr_from_successors(self.succ)
        self.width = len(rows[0])
        self._cell = dict(layout.cell_of_location)

    def at(self, *where: tuple[int, int]) -> np.ndarray:
        """The cells at the given (row, col) positions."""
        return np.array([self._cell[r * self.width + c] for r, c in where], dtype=np.int64)

    def planner(self, **kw) -> PibtPlanner:
        return PibtPlanner(self.indptr, self.indices, **kw)


def check_step(floor_succ: list[list[int]], pos: np.ndarray, nxt: np.ndarray) -> None:
    """The guarantees of one step: one robot per cell, no swap, moves along edges or waits."""
    assert np.unique(nxt).size == nxt.size, "two robots in one cell"
    for a in range(pos.size):
        assert nxt[a] == pos[a] or nxt[a] in floor_succ[pos[a]], f"robot {a} jumps"
    came_from = dict(zip(nxt.tolist(), pos.tolist(), strict=True))
    for a in range(pos.size):
        if nxt[a] != pos[a]:
            assert came_from.get(int(pos[a])) != nxt[a], f"robot {a} swaps"


def run_until_home(floor: Floor, pos, goals, steps: int, **kw) -> int | None:
    """Steps until every robot stands on its goal at once (None: not within `steps`)."""
    planner = floor.planner(**kw)
    for step in range(steps + 1):
        if (pos == goals).all():
            return step
        nxt = planner.plan(pos, goals)
        check_step(floor.succ, pos, nxt)
        pos = nxt
    return None


# --- distance tables --------------------------------------------------------------------------


def test_tables_match_shortest_paths_and_mark_unreachable():
    floor = Floor(["....@..", ".@@.@..", "....@.."])  # two parts: the right one is apart
    tables = DistanceTables(floor.indptr, floor.indices, max_tables=4)
    goal = int(floor.at((0, 0))[0])
    lengths = nx.single_source_shortest_path_length(floor.graph.reverse(), goal)
    table = tables.table(goal)
    for cell in range(len(floor.succ)):
        assert table[cell] == lengths.get(cell, UNREACHABLE)
    assert (table == UNREACHABLE).sum() == 6
    with pytest.raises(ValueError):
        table[0] = 5  # read-only view


def test_tables_follow_one_way_moves():
    indptr, indices = csr_from_successors([[1], [2], [0], [0]])  # a one-way ring, 3 -> 0
    table = DistanceTables(indptr, indices, max_tables=1).table(0)
    assert table.tolist() == [0, 2, 1, 1]


def test_tables_evict_least_recently_used():
    indptr, indices = csr_from_successors([[1], [0, 2], [1, 3], [2]])
    tables = DistanceTables(indptr, indices, max_tables=2)
    tables.rows(np.array([0, 0, 1]))
    assert (tables.hits, tables.misses, tables.size) == (0, 2, 2)
    tables.rows(np.array([0]))  # 1 is now the oldest
    tables.rows(np.array([3]))
    assert (tables.hits, tables.misses, tables.size) == (1, 3, 2)
    rows = tables.rows(np.array([0, 3]))
    assert tables.hits == 3
    assert tables.pool[rows[0]].tolist() == [0, 1, 2, 3]
    assert tables.pool[rows[1]].tolist() == [3, 2, 1, 0]
    with pytest.raises(ValueError, match="3 distinct goals need more than max_tables=2"):
        tables.rows(np.array([0, 1, 2]))


# --- one step ---------------------------------------------------------------------------------


def step(floor: Floor, pos, goals, priority=None, **kw) -> np.ndarray:
    tables = DistanceTables(floor.indptr, floor.indices, max_tables=max(1, len(goals)))
    rows = tables.rows(goals)
    if priority is None:
        priority = -np.arange(len(pos), dtype=float)  # robot 0 first
    nxt = pibt_step(floor.indptr, floor.indices, pos, goals, tables.pool, rows, priority, **kw)
    check_step(floor.succ, pos, nxt)
    return nxt


def test_priority_inheritance_pushes_a_chain_along():
    floor = Floor(["....."])
    pos, goals = floor.at((0, 0), (0, 1), (0, 2)), floor.at((0, 4), (0, 1), (0, 2))
    # robot 0 wants cell 1: robot 1 (at its goal) is pushed to 2, robot 2 to 3
    assert step(floor, pos, goals).tolist() == floor.at((0, 1), (0, 2), (0, 3)).tolist()


def test_backtracking_when_the_pushed_robot_has_no_way_out():
    floor = Floor(["...", "@.@"])  # a T: cell (1,1) is a dead end below (0,1)
    pos = floor.at((0, 0), (0, 1), (1, 1))
    goals = floor.at((0, 2), (0, 1), (1, 1))
    nxt = step(floor, pos, goals)
    # robot 0 cannot push robot 1 right (that is its own way) ... robot 1 goes right, 0 follows
    assert nxt.tolist() == floor.at((0, 1), (0, 2), (1, 1)).tolist()
    # with the right end walled, robot 1 has nowhere to go but back: robot 0 waits
    floor = Floor(["..@", "@.@"])
    pos, goals = floor.at((0, 0), (0, 1), (1, 1)), floor.at((1, 1), (0, 1), (1, 1))
    assert step(floor, pos, goals).tolist() == pos.tolist()


def test_free_first_takes_the_free_one_of_two_equally_near_cells():
    floor = Floor(["...", "...", "..."])
    # robot 0 in the middle heads for the top left corner: up and left are as near; robot 1
    # stands above it, at its goal (the lower cell id: ties by cell id take it first)
    pos, goals = floor.at((1, 1), (0, 1)), floor.at((0, 0), (0, 1))
    pushing = step(floor, pos, goals)
    assert pushing[0] == floor.at((0, 1))[0] and pushing[1] != pos[1]
    nxt = step(floor, pos, goals, free_first=True)
    assert nxt.tolist() == floor.at((1, 0), (0, 1)).tolist()  # nobody pushed


def test_rejects_robots_sharing_a_cell():
    floor = Floor(["..."])
    with pytest.raises(ValueError, match="two robots stand in one cell"):
        step(floor, floor.at((0, 1), (0, 1)), floor.at((0, 0), (0, 2)))


def test_frozen_robot_stays_and_blocks():
    floor = Floor(["....."])
    pos, goals = floor.at((0, 0), (0, 2)), floor.at((0, 4), (0, 4))
    frozen = np.array([False, True])
    nxt = step(floor, pos, goals, frozen=frozen)
    assert nxt.tolist() == floor.at((0, 1), (0, 2)).tolist()
    nxt = step(floor, nxt, goals, frozen=frozen)
    assert nxt.tolist() == floor.at((0, 1), (0, 2)).tolist()


def test_fixed_robot_gets_its_cell_and_pushes_the_occupant():
    floor = Floor(["....."])
    pos, goals = floor.at((0, 1), (0, 2)), floor.at((0, 0), (0, 0))
    fixed = np.array([floor.at((0, 2))[0], -1])  # robot 0 goes right, against its goal
    nxt = step(floor, pos, goals, fixed=fixed, priority=np.array([0.0, 9.0]))
    # robot 1 may neither take cell 2 nor swap into cell 1: it is pushed right
    assert nxt.tolist() == floor.at((0, 2), (0, 3)).tolist()


@pytest.mark.parametrize(
    ("fixed_at", "message"),
    [
        ([(0, 3), (0, 0)], "no move from cell"),
        ([(0, 2), (0, 1)], "would swap cells"),
        ([(0, 2), (0, 2)], "two fixed robots go to one cell"),
    ],
)
def test_fixed_moves_are_checked(fixed_at, message):
    floor = Floor(["...."])
    pos, goals = floor.at((0, 1), (0, 2)), floor.at((0, 0), (0, 3))
    with pytest.raises(ValueError, match=message):
        step(floor, pos, goals, fixed=floor.at(*fixed_at))


def test_fixed_move_into_a_robot_that_cannot_leave():
    floor = Floor(["..."])
    pos, goals = floor.at((0, 1), (0, 2)), floor.at((0, 1), (0, 2))
    fixed = np.array([floor.at((0, 2))[0], -1])
    with pytest.raises(ValueError, match="robot 1 at cell 2 cannot leave"):
        step(floor, pos, goals, fixed=fixed)


# --- lifelong ---------------------------------------------------------------------------------


RING = ["....", "...."]  # a 2 x 4 loop, cells joined across too
RING_ORDER = [(0, 0), (0, 1), (0, 2), (0, 3), (1, 3), (1, 2), (1, 1), (1, 0)]


@pytest.mark.parametrize("swap", [False, True])
def test_a_full_ring_rotates_in_one_step(swap):
    floor = Floor(RING)
    pos = floor.at(*RING_ORDER)
    goals = np.roll(pos, -1)
    assert run_until_home(floor, pos, goals, steps=1, swap=swap) == 1


@pytest.mark.parametrize("swap", [False, True])
def test_a_ring_with_one_hole_rotates(swap):
    floor = Floor(RING)
    ring = floor.at(*RING_ORDER)
    pos, goals = ring[:-1], ring[1:]
    assert run_until_home(floor, pos, goals, steps=8, swap=swap) is not None


CORRIDOR = ["@@@.@@@@", "........"]  # a corridor with a side pocket above its fourth cell


@pytest.mark.parametrize("seed", range(6))
def test_facing_robots_pass_at_the_pocket_with_swap(seed):
    floor = Floor(CORRIDOR)
    pos, goals = floor.at((1, 0), (1, 7)), floor.at((1, 7), (1, 0))
    rng = np.random.default_rng(seed)
    assert run_until_home(floor, pos, goals, steps=30, rng=rng, swap=True) is not None


DEAD_END = ["@@.@@", "@@.@@", "....."]  # a two-cell dead end above the middle of a corridor


@pytest.mark.parametrize("seed", range(6))
def test_robot_pulled_out_of_a_dead_end(seed):
    """Robot 1's goal is the dead end's tip, where robot 0 stands on its way out to the
    corridor's right end. Whichever ranks first, the swap operation gets them past each other
    (plain PIBT leaves them facing each other in the dead end when robot 1 ranks first)."""
    floor = Floor(DEAD_END)
    pos, goals = floor.at((0, 2), (2, 0)), floor.at((2, 4), (0, 2))
    rng = np.random.default_rng(seed)
    assert run_until_home(floor, pos, goals, steps=30, rng=rng, swap=True) is not None


def test_plain_pibt_is_stuck_in_a_dead_end():
    """The limit the swap operation lifts: robot 1 (first by rank) enters the dead end, robot 0
    inside cannot get past it, and neither ever reaches its goal."""
    floor = Floor(DEAD_END)
    pos, goals = floor.at((0, 2), (2, 0)), floor.at((2, 4), (0, 2))
    assert run_until_home(floor, pos, goals, steps=60, swap=False) is None


def test_same_seed_same_steps():
    floor = Floor(["......", ".@..@.", "......", ".@..@.", "......"])
    rng = np.random.default_rng(7)
    free = np.arange(len(floor.succ))
    pos = rng.choice(free, 10, replace=False)
    goals = rng.choice(free, 10)

    def log(seed: int) -> list[list[int]]:
        planner = floor.planner(rng=np.random.default_rng(seed), swap=True)
        here, steps = pos.copy(), []
        for _ in range(25):
            here = planner.plan(here, goals)
            steps.append(here.tolist())
        return steps

    first, second, other = log(3), log(3), log(4)
    assert len(first) == len(second) == 25
    assert first == second
    assert first != other


# --- properties on random floors --------------------------------------------------------------


@st.composite
def random_floors(draw, bridgeless: bool = False):
    """A connected random floor (walls dropped at random, the largest part kept)."""
    height = draw(st.integers(2, 6))
    width = draw(st.integers(3, 7))
    walls = draw(st.lists(st.booleans(), min_size=height * width, max_size=height * width))
    grid = nx.grid_2d_graph(height, width)
    grid.remove_nodes_from(
        [
            (r, c)
            for r in range(height)
            for c in range(width)
            if walls[r * width + c] and draw(st.booleans())
        ]
    )
    part = max(nx.connected_components(grid), key=len, default=set())
    # a floor of fewer than 3 cells has no room to move: the smallest ring instead
    graph = grid.subgraph(part) if len(part) >= 3 else nx.grid_2d_graph(2, 3)
    if bridgeless and nx.has_bridges(graph):
        graph = nx.grid_2d_graph(2, width)
    cells = sorted(graph.nodes)
    index = {c: i for i, c in enumerate(cells)}
    succ = [sorted(index[v] for v in graph.neighbors(c)) for c in cells]
    return succ, nx.diameter(graph), np.array(cells).reshape(-1, 2)


def guidance(data, succ, cells, indptr, indices) -> tuple[np.ndarray | None, float]:
    """No costs, or a crisscross guidance of a drawn strength."""
    against = data.draw(st.sampled_from([1.0, 1.5, 3.0]))
    if against == 1.0:
        return None, against
    return crisscross_costs(cells[:, 0], cells[:, 1], indptr, indices, against), against


def few(examples: int):
    return settings(
        max_examples=examples,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
        database=None,
    )


def keeps_the_guarantees(data, floor):
    succ, _, cells_at = floor
    n_cells = len(succ)
    indptr, indices = csr_from_successors(succ)
    costs, _ = guidance(data, succ, cells_at, indptr, indices)
    n_robots = data.draw(st.integers(1, n_cells))
    cells = st.integers(0, n_cells - 1)
    pos = np.array(data.draw(st.permutations(range(n_cells)))[:n_robots], dtype=np.int64)
    goals = np.array(data.draw(st.lists(cells, min_size=n_robots, max_size=n_robots)))
    frozen = np.array(data.draw(st.lists(st.booleans(), min_size=n_robots, max_size=n_robots)))
    planner = PibtPlanner(
        indptr,
        indices,
        rng=np.random.default_rng(data.draw(st.integers(0, 9))),
        swap=data.draw(st.booleans()),
        costs=costs,
        free_first=data.draw(st.booleans()),
    )
    for _ in range(data.draw(st.integers(5, 30))):
        nxt = planner.plan(pos, goals, frozen=frozen)
        check_step(succ, pos, nxt)
        assert (nxt[frozen] == pos[frozen]).all()
        pos = nxt


def reaches_every_goal(data, floor):
    """Okumura et al.'s theorem: where every edge lies on a cycle and a cell stays free, each
    robot reaches its goal within diameter x robots steps (goals renewed on arrival); with a
    guidance, the highest robot's walk to its goal may be `against` times longer."""
    succ, diameter, cells_at = floor
    n_cells = len(succ)
    indptr, indices = csr_from_successors(succ)
    costs, against = guidance(data, succ, cells_at, indptr, indices)
    n_robots = data.draw(st.integers(1, min(4, n_cells - 1)))
    pos = np.array(data.draw(st.permutations(range(n_cells)))[:n_robots], dtype=np.int64)
    cells = st.integers(0, n_cells - 1)
    goals = np.array(data.draw(st.lists(cells, min_size=n_robots, max_size=n_robots)))
    renewals = data.draw(st.lists(cells, min_size=n_robots, max_size=n_robots))
    rng = np.random.default_rng(data.draw(st.integers(0, 9)))
    free_first = data.draw(st.booleans())
    planner = PibtPlanner(indptr, indices, rng=rng, costs=costs, free_first=free_first)
    reached = pos == goals
    goals = np.where(reached, renewals, goals)
    for _ in range(math.ceil(diameter * against) * n_robots):
        if reached.all():
            break
        pos = planner.plan(pos, goals)
        arrived = (pos == goals) & ~reached
        reached |= arrived
        goals = np.where(arrived, renewals, goals)
    assert reached.all()


@few(15)
@given(data=st.data(), floor=random_floors())
def test_random_floors_keep_the_guarantees(data, floor):
    keeps_the_guarantees(data, floor)


@pytest.mark.slow
@few(400)
@given(data=st.data(), floor=random_floors())
def test_random_floors_keep_the_guarantees_long(data, floor):
    keeps_the_guarantees(data, floor)


@few(25)
@given(data=st.data(), floor=random_floors(bridgeless=True))
def test_bridgeless_floors_reach_every_goal(data, floor):
    reaches_every_goal(data, floor)


@pytest.mark.slow
@few(300)
@given(data=st.data(), floor=random_floors(bridgeless=True))
def test_bridgeless_floors_reach_every_goal_long(data, floor):
    reaches_every_goal(data, floor)


@few(15)
@given(data=st.data(), floor=random_floors())
def test_one_way_moves_keep_the_guarantees(data, floor):
    """Moves dropped one way at random (some goals unreachable, some robots stuck): a step
    is still safe, the swap operation included."""
    succ, _, _ = floor
    keep = iter(data.draw(st.lists(st.booleans(), min_size=sum(map(len, succ)))))
    one_way = [[v for v in row if next(keep)] for row in succ]
    n_cells = len(one_way)
    indptr, indices = csr_from_successors(one_way)
    n_robots = data.draw(st.integers(1, n_cells))
    pos = np.array(data.draw(st.permutations(range(n_cells)))[:n_robots], dtype=np.int64)
    cells = st.integers(0, n_cells - 1)
    goals = np.array(data.draw(st.lists(cells, min_size=n_robots, max_size=n_robots)))
    planner = PibtPlanner(indptr, indices, rng=np.random.default_rng(1), swap=True)
    for _ in range(data.draw(st.integers(5, 20))):
        nxt = planner.plan(pos, goals)
        check_step(one_way, pos, nxt)
        pos = nxt


@pytest.mark.parametrize("seed", range(10))
def test_swap_keeps_the_guarantees_in_a_crowd(seed):
    """Robots crowding one goal: a robot pulled behind another never lands on a cell that
    the robot pushing them holds (a case the random floors find only rarely)."""
    floor = Floor(["...", "..."])
    rng = np.random.default_rng(seed)
    pos = rng.permutation(6)[:3]
    goals = np.zeros(3, dtype=np.int64)
    planner = floor.planner(rng=rng, swap=True)
    for _ in range(12):
        nxt = planner.plan(pos, goals)
        check_step(floor.succ, pos, nxt)
        pos = nxt


# --- guidance ---------------------------------------------------------------------------------


def test_costed_tables_match_dijkstra():
    floor = Floor(["....@.", ".@....", "...@..", "......"])
    rng = np.random.default_rng(5)
    costs = rng.integers(1, 5, floor.indices.size)
    weighted = nx.DiGraph()
    for u in range(len(floor.succ)):
        for e in range(floor.indptr[u], floor.indptr[u + 1]):
            weighted.add_edge(u, int(floor.indices[e]), cost=int(costs[e]))
    tables = DistanceTables(floor.indptr, floor.indices, max_tables=3, costs=costs)
    for goal in (0, 7, len(floor.succ) - 1):
        expected = nx.single_source_dijkstra_path_length(weighted.reverse(), goal, weight="cost")
        assert tables.table(goal).tolist() == [expected[c] for c in range(len(floor.succ))]


def test_crisscross_prefers_alternating_directions():
    rows = np.array([0, 0, 1, 1])  # a 2 x 2 floor: cells 0 1 / 2 3
    cols = np.array([0, 1, 0, 1])
    indptr, indices = csr_from_successors([[1, 2], [0, 3], [0, 3], [1, 2]])
    costs = crisscross_costs(rows, cols, indptr, indices, against=3)
    by_edge = {
        (u, int(indices[e])): int(costs[e])
        for u in range(4)
        for e in range(indptr[u], indptr[u + 1])
    }
    # row 0 east, row 1 west; column 0 south (down), column 1 north (up)
    assert by_edge == {
        (0, 1): 2,
        (1, 0): 6,
        (3, 2): 2,
        (2, 3): 6,
        (0, 2): 2,
        (2, 0): 6,
        (3, 1): 2,
        (1, 3): 6,
    }


def test_neighbouring_one_cell_aisles_run_opposite_ways():
    # column aisles 0, 4, 8, 12 (all even: one way by parity) alternate from column 0's
    # direction; rows 0 and 3 (aisles along the top and bottom shelves' sides) already do
    picture = [".............", ".@@@.@@@.@@@.", ".@@@.@@@.@@@.", "............."]
    where = [(r, c) for r, line in enumerate(picture) for c, ch in enumerate(line) if ch == "."]
    rows, cols = (np.array([rc[k] for rc in where]) for k in (0, 1))
    new_rows, new_cols = alternate_aisles(rows, cols)
    south = {int(c): int(b) % 2 == 0 for c, b in zip(cols, new_cols, strict=True)}
    assert [south[c] for c in (0, 4, 8, 12)] == [True, False, True, False]
    assert [south[c] for c in (1, 2, 3)] == [False, True, False]  # open columns: parity
    assert (new_rows % 2 == rows % 2).all()  # rows 0 and 3 already alternate
    # the order of rows and columns stays, so crisscross_costs reads moves the same way
    assert (np.argsort(new_cols, kind="stable") == np.argsort(cols, kind="stable")).all()


def test_aisles_that_already_alternate_keep_their_directions():
    # kiva.map's shape: column aisles 5 and 10 of different parity, no row aisle
    picture = ["...........", ".eeee.eeee.", ".@@@@.@@@@.", ".eeee.eeee."]
    where = [(r, c) for r, line in enumerate(picture) for c, ch in enumerate(line) if ch != "@"]
    rows, cols = (np.array([rc[k] for rc in where]) for k in (0, 1))
    new_rows, new_cols = alternate_aisles(rows, cols)
    assert (new_rows % 2 == rows % 2).all() and (new_cols % 2 == cols % 2).all()


@few(60)
@given(st.data())
def test_aisle_lines_alternate_and_keep_their_order(data):
    height, width = data.draw(st.integers(1, 7)), data.draw(st.integers(1, 7))
    cells = data.draw(st.lists(st.booleans(), min_size=height * width, max_size=height * width))
    free = np.array(cells, dtype=bool).reshape(height, width)
    if not free.any():
        return
    rows, cols = np.nonzero(free)
    new_rows, new_cols = alternate_aisles(rows, cols)
    padded = np.pad(free, 1)
    for line, new, side_a, side_b in (
        (cols, new_cols, padded[rows + 1, cols], padded[rows + 1, cols + 2]),
        (rows, new_rows, padded[rows, cols + 1], padded[rows + 2, cols + 1]),
    ):
        order = np.sign(np.subtract.outer(line, line))
        assert (np.sign(np.subtract.outer(new, new)) == order).all()  # the order stays
        bit = {int(a): int(b) % 2 for a, b in zip(line, new, strict=True)}
        aisles = sorted(set(line[~side_a & ~side_b].tolist()))
        assert all(bit[a] != bit[b] for a, b in zip(aisles, aisles[1:], strict=False))
        assert all(bit[c] == c % 2 for c in set(bit) - set(aisles))  # the others: parity
        if aisles:
            assert bit[aisles[0]] == aisles[0] % 2


def test_costs_are_checked():
    indptr, indices = csr_from_successors([[1], [0]])
    with pytest.raises(ValueError, match="at least 1"):
        DistanceTables(indptr, indices, costs=np.array([0, 1]))
    with pytest.raises(ValueError, match="one integer per edge"):
        DistanceTables(indptr, indices, costs=np.array([1.5, 1.0]))


def test_planner_keeps_a_table_per_robot_and_some():
    floor = Floor(["....."])
    planner = floor.planner()
    assert planner.tables is None
    planner.plan(floor.at((0, 0), (0, 4)), floor.at((0, 4), (0, 0)))
    assert planner.tables is not None
    assert planner.tables.max_tables == 2 + EXTRA_TABLES
    assert planner.tables.size == 2
    with pytest.raises(ValueError, match="the fleet changed size: 2 robots, now 1"):
        planner.plan(floor.at((0, 0)), floor.at((0, 4)))
