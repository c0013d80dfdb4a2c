"""PIBT on floors with one-way moves (the paper's lanes): hand-made cases with known answers
(a one-way ring that must rotate, a robot pushed forward along a one-way lane, a one-way dead
end never entered and refused for a run, a pocket never pushed into, a pocket's mouth cleared)
and a property on random small one-way floors with loops, seeded (no two robots in one cell,
no move against an edge, no swap, every goal reached)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from fieldhelp import step_checked
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from whsumo.config import load_scenario, shipped_scenario
from whsumo.errors import InputError
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.plan.joint import JointFloor, PibtJointPlanner, check_joint_floor
from whsumo.plan.pibt import csr_from_successors, is_one_way

# A one-way lane 0 -> 1 -> ... -> 5 whose end loops back to its start through 6 and 7.
LANE_LOOP = [(i, i + 1) for i in range(7)] + [(7, 0)]
RING = [(0, 1), (1, 2), (2, 3), (3, 0)]
# The ring with a one-way dead end: cell 4 is entered from 1 and has no way out.
RING_AND_TRAP = [*RING, (1, 4)]


def floor_of(n_cells: int, moves: list[tuple[int, int]]) -> JointFloor:
    """The joint planner's floor of `n_cells` cells and the directed `moves`."""
    succ: list[list[int]] = [[] for _ in range(n_cells)]
    for u, v in moves:
        succ[u].append(v)
    indptr, indices = csr_from_successors([sorted(s) for s in succ])
    return JointFloor(indptr, indices)


def drive(
    floor: JointFloor,
    starts: list[int],
    goals: list[int],
    steps: int,
    frozen: list[bool] | None = None,
    rng: np.random.Generator | None = None,
) -> list[list[int]]:
    """Plain PIBT steps with fixed goals: the positions after each step, checked."""
    planner = PibtJointPlanner(rng=rng)
    planner.attach(floor)
    pos = np.array(starts, dtype=np.int64)
    want = np.array(goals, dtype=np.int64)
    still = np.array(frozen or [False] * len(starts))
    closed = np.zeros(0, dtype=np.int64)
    history = []
    for step in range(1, steps + 1):
        nxt = np.asarray(planner.plan(step, pos, want, still, closed), dtype=np.int64)
        step_checked(floor, pos, nxt)
        assert (nxt[still] == pos[still]).all()
        pos = nxt
        history.append(pos.tolist())
    return history


def test_one_way_floors_are_told_from_two_way_ones() -> None:
    assert is_one_way(floor_of(4, RING).indptr, floor_of(4, RING).indices)
    both = floor_of(4, [*RING, *((v, u) for u, v in RING)])
    assert not is_one_way(both.indptr, both.indices)


def test_a_full_one_way_ring_rotates_in_one_step() -> None:
    # every robot's goal is the next cell, which its neighbour holds: only a rotation moves
    assert drive(floor_of(4, RING), [0, 1, 2, 3], [1, 2, 3, 0], 1) == [[1, 2, 3, 0]]


def test_a_one_way_ring_rotates_until_every_robot_is_two_cells_on() -> None:
    assert drive(floor_of(4, RING), [0, 1, 2, 3], [2, 3, 0, 1], 3) == [
        [1, 2, 3, 0],
        [2, 3, 0, 1],
        [2, 3, 0, 1],
    ]


def test_a_robot_behind_another_in_a_one_way_lane_pushes_it_forward() -> None:
    # robot 1 (higher priority) goes to cell 4 through robot 0, which stands on its goal, 2:
    # robot 0 is pushed ahead of it along the lane, never back, and comes round the loop
    history = drive(floor_of(8, LANE_LOOP), [2, 1], [2, 4], 9)
    assert history == [
        [3, 2],
        [4, 3],
        [5, 4],
        [6, 4],
        [7, 4],
        [0, 4],
        [1, 4],
        [2, 4],
        [2, 4],
    ]


def test_a_one_way_dead_end_is_never_entered() -> None:
    # robot 1 wants cell 1, where robot 0 stands on its goal; robot 0 could only make room
    # in cell 4, from which it could never come back: it stays, and robot 1 waits
    floor = floor_of(5, RING_AND_TRAP)
    history = drive(floor, [1, 0, 2], [1, 1, 2], 12, frozen=[False, False, True])
    assert all(4 not in cells for cells in history)
    assert history[-1] == [1, 0, 2]


# Hypothesis's counterexample: a one-way floor of 12 cells where cell 9 is a pocket, its only
# way out back to cell 8. Before the pocket rule robot 1, past its goal 7, was pushed 8 -> 9
# by robot 2 (goal 9) and could never come out: robot 2 never reached 9.
POCKET_FLOOR = [
    (0, 1), (0, 2), (1, 0), (1, 3), (2, 0), (2, 3), (2, 6), (3, 1), (3, 2), (4, 3), (4, 5),
    (5, 4), (5, 9), (6, 2), (6, 7), (6, 10), (7, 3), (7, 6), (7, 8), (7, 11), (8, 4), (8, 7),
    (8, 9), (9, 8), (10, 6), (10, 11), (11, 10),
]  # fmt: skip


def test_a_robot_is_not_pushed_into_a_pocket_that_is_not_its_goal() -> None:
    history = drive(
        floor_of(12, POCKET_FLOOR), [0, 2, 1, 3], [0, 7, 9, 4], 8, rng=np.random.default_rng(0)
    )
    assert all(cells[1] != 9 for cells in history)
    assert history[5] == [0, 2, 9, 4]  # robots 0, 2 and 3 on their goals after 6 steps
    assert history[-1] == [0, 7, 9, 4]  # and robot 1 too after 8


def test_a_robot_steps_aside_for_one_leaving_the_pocket_it_wants() -> None:
    # robot 1 (higher priority) at the pocket's mouth 8 wants the pocket 9, where robot 0
    # stands, bound for 7: waiting at 8 would hold both for ever, so robot 1 steps aside
    history = drive(floor_of(12, POCKET_FLOOR), [9, 8], [7, 9], 6)
    assert history[0][1] != 8 and history[0][0] == 8
    assert [7, 9] in history


def test_a_one_way_dead_end_is_refused_for_a_joint_planner() -> None:
    scenario = load_scenario(shipped_scenario("lab"))
    layout = Layout(
        cell_m=1.0,
        size_cells=(5, 1),
        xy=[(i, 0) for i in range(5)],
        kinds=[CellKind.LANE] * 5,
        moves=RING_AND_TRAP,
        stations=[],
        junctions=[],
        links=[],
        sector_of=[0] * 5,
    )
    with pytest.raises(InputError, match=r"'pibt'.*cell 0 cannot be reached from cell 4"):
        check_joint_floor(layout, scenario, "pibt", "discrete")


def test_the_paper_floor_kind_runs_lock_step_only(lab) -> None:
    scenario, layout = lab
    check_joint_floor(layout, scenario, "pibt", "discrete")  # one-way lanes, bays both ways
    with pytest.raises(InputError, match=r"'pibt' runs on 'lab'.*lock-step world only"):
        check_joint_floor(layout, scenario, "pibt", "sumo")


@st.composite
def one_way_floors(draw):
    """A random small floor of one-way moves with loops: a grid with cells dropped, its
    largest part without a bridge, oriented strongly (Robbins: depth first from a drawn root,
    tree moves away from it, the others back towards it), a few moves made two-way."""
    height, width = draw(st.integers(2, 5)), draw(st.integers(3, 6))
    grid = nx.grid_2d_graph(height, width)
    dropped = draw(
        st.lists(st.integers(0, 3), min_size=height * width, max_size=height * width)
    )  # a cell in four is dropped
    grid.remove_nodes_from([n for n, d in zip(sorted(grid.nodes), dropped, strict=True) if d == 3])
    grid.remove_edges_from(list(nx.bridges(grid)))
    part = max(nx.connected_components(grid), key=len, default=set())
    if len(part) < 4:
        part = set(nx.grid_2d_graph(2, 2).nodes)  # the smallest loop
        grid = nx.grid_2d_graph(2, 2)
    edges = draw(st.permutations(sorted(grid.subgraph(part).edges)))
    shuffled = nx.Graph(edges)
    root = draw(st.sampled_from(sorted(part)))
    tree = list(nx.dfs_edges(shuffled, root))
    found = {root: 0, **{v: k + 1 for k, (_, v) in enumerate(tree)}}
    tree_set = set(tree)
    directed = nx.DiGraph(tree)
    for u, v in edges:
        if (u, v) not in tree_set and (v, u) not in tree_set:
            directed.add_edge(*((u, v) if found[u] > found[v] else (v, u)))
    for u, v in list(directed.edges):
        if draw(st.integers(0, 5)) == 0:
            directed.add_edge(v, u)
    cells = sorted(part)
    index = {c: i for i, c in enumerate(cells)}
    return floor_of(len(cells), [(index[u], index[v]) for u, v in directed.edges])


def reaches_every_goal(floor: JointFloor, data) -> None:
    """Robots (at most a third of the cells) with distinct goals: every step safe, and every
    robot at its goal at some step."""
    assert nx.is_strongly_connected(
        nx.DiGraph(
            [
                (u, int(v))
                for u in range(floor.n_cells)
                for v in floor.indices[floor.indptr[u] : floor.indptr[u + 1]]
            ]
        )
    )
    n = data.draw(st.integers(1, max(1, floor.n_cells // 3)))
    starts = data.draw(st.permutations(range(floor.n_cells)))[:n]
    goals = data.draw(st.permutations(range(floor.n_cells)))[:n]
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
    planner = PibtJointPlanner(rng=rng)
    planner.attach(floor)
    pos, want = np.array(starts), np.array(goals)
    frozen, closed = np.zeros(n, dtype=bool), np.zeros(0, dtype=np.int64)
    arrived = pos == want
    for step in range(1, 8 * floor.n_cells * n + 10):
        if arrived.all():
            break
        nxt = np.asarray(planner.plan(step, pos, want, frozen, closed), dtype=np.int64)
        step_checked(floor, pos, nxt)
        pos = nxt
        arrived |= pos == want
    assert arrived.all(), f"robots {np.flatnonzero(~arrived).tolist()} never reached their goals"


def few(examples: int):
    """Settings of a property: `examples` draws, the same ones every run (CI reproducible;
    `--hypothesis-seed` does not change them: drop `derandomize` to explore)."""
    return settings(
        max_examples=examples,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
        database=None,
        derandomize=True,
    )


@few(8)
@given(floor=one_way_floors(), data=st.data())
def test_random_one_way_floors_keep_the_guarantees_and_reach_every_goal(floor, data) -> None:
    reaches_every_goal(floor, data)


@pytest.mark.slow
@few(150)
@given(floor=one_way_floors(), data=st.data())
def test_random_one_way_floors_keep_the_guarantees_and_reach_every_goal_long(floor, data) -> None:
    reaches_every_goal(floor, data)
