"""Space-time CA* and CBS inside one sector: known meetings and rolling-loop properties.

A rolling loop plans the sector every step, commits every agent's first move only and rebuilds
the reservations (`planhelp.rolling`, which checks every step's committed moves).
"""

from __future__ import annotations

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planhelp import (
    by_distance,
    by_id,
    dist_to,
    grid_cells,
    grid_pairs,
    oriented,
    rolling,
    succ_from_edges,
    two_way,
)

from whsumo.plan.motion import (
    Agent,
    Reservations,
    SectorWorld,
    first_conflict,
    plan_sector,
    space_time_astar,
)


def everywhere(cell: int) -> bool:
    return True


def corridor(length: int, pocket_at: int) -> SectorWorld:
    """A two-way corridor 0..length-1 with one side pocket (cell `length`) off `pocket_at`."""
    pairs = [(i, i + 1) for i in range(length - 1)] + [(pocket_at, length)]
    return SectorWorld(succ_from_edges(length + 1, two_way(pairs)), everywhere)


# -- single agent -----------------------------------------------------------------------------


def test_single_agent_waits_out_a_reservation_instead_of_swapping():
    """Corridor 0-1-2; cell 1 is someone else's at t=1: the shortest safe path waits once."""
    world = SectorWorld(succ_from_edges(3, two_way([(0, 1), (1, 2)])), everywhere)
    reservations = Reservations(vertex={(1, 1): 9})
    path, complete = space_time_astar(
        world, Agent(0, 0, 2), dist_to(world.succ, 2), reservations, horizon=6
    )
    assert complete
    assert path == [0, 0, 1, 2]


def test_single_agent_never_swaps_with_a_reserved_robot():
    """Robot 9 plans 1 -> 0 at t=0..1; agent 0 at 0 may not take 0 -> 1 at the same time."""
    world = SectorWorld(succ_from_edges(3, two_way([(0, 1), (1, 2)])), everywhere)
    reservations = Reservations(vertex={(1, 0): 9, (0, 1): 9})
    path, _ = space_time_astar(world, Agent(0, 0, 2), dist_to(world.succ, 2), reservations, 6)
    assert path[:2] != [0, 1]


def test_halted_agent_stays_for_the_whole_horizon():
    world = SectorWorld(succ_from_edges(3, two_way([(0, 1), (1, 2)])), everywhere)
    path, complete = space_time_astar(
        world, Agent(0, 0, 2, halted=True), dist_to(world.succ, 2), Reservations(), horizon=5
    )
    assert path == [0] * 6
    assert complete


def test_no_enter_forbids_only_the_next_move():
    """0 -> 1 -> 3 (short) or 0 -> 2 -> 4 -> 3 (long); no_enter={1} forces the long way."""
    world = SectorWorld(succ_from_edges(5, [(0, 1), (1, 3), (0, 2), (2, 4), (4, 3)]), everywhere)
    agent = Agent(0, 0, 3, no_enter=frozenset({1}))
    path, complete = space_time_astar(world, agent, dist_to(world.succ, 3), Reservations(), 6)
    assert complete
    assert path == [0, 2, 4, 3]


def test_first_conflict_finds_vertex_and_swap():
    assert first_conflict({0: [0, 1, 2], 1: [3, 1, 4]}, 5) == (0, 1, "vertex", 1, (1,))
    assert first_conflict({0: [0, 1], 1: [1, 0]}, 5) == (0, 1, "edge", 1, (0, 1))
    assert first_conflict({0: [0, 1, 2], 1: [3, 4, 5]}, 5) is None
    # a rotation of three is no swap
    assert first_conflict({0: [0, 1], 1: [1, 2], 2: [2, 0]}, 5) is None


# -- known meetings ---------------------------------------------------------------------------


@pytest.mark.parametrize("priority", [by_id, by_distance], ids=["by_id", "by_distance"])
def test_head_on_corridor_is_safe(priority):
    world = corridor(7, pocket_at=4)
    log = rolling(world, [0, 6], [6, 0], horizon=8, steps=40, priority=priority)
    assert len(log) > 1  # every step was checked for conflicts inside `rolling`


@pytest.mark.parametrize("pocket_at", [2, 3])
def test_head_on_corridor_passes_through_the_pocket(pocket_at):
    """The pocket positions where the current code does get both agents through."""
    world = corridor(7, pocket_at)
    priority = by_id if pocket_at == 2 else by_distance
    log = rolling(world, [0, 6], [6, 0], horizon=8, steps=30, priority=priority)
    assert log[-1] == (6, 0)
    assert any(7 in step for step in log)  # someone stepped aside


@pytest.mark.parametrize("priority", [by_id, by_distance], ids=["by_id", "by_distance"])
@pytest.mark.parametrize("horizon", [8, 16])
def test_head_on_corridor_both_reach_their_goals(priority, horizon):
    world = corridor(7, pocket_at=4)
    log = rolling(world, [0, 6], [6, 0], horizon=horizon, steps=40, priority=priority)
    assert log[-1] == (6, 0)


def test_full_roundabout_rotates_to_the_next_but_one_cell():
    """a->b->c->d->a, nobody may wait on the ring, every cell taken: only a joint rotation
    moves anyone (CA* alone cannot: each agent's next cell is reserved for its owner)."""
    world = SectorWorld(
        succ_from_edges(4, [(0, 1), (1, 2), (2, 3), (3, 0)]),
        everywhere,
        no_wait=frozenset(range(4)),
    )
    goals = [2, 3, 0, 1]
    log = rolling(world, [0, 1, 2, 3], goals, horizon=8, steps=10)
    assert log == [(0, 1, 2, 3), (1, 2, 3, 0), (2, 3, 0, 1)]


def ring_with_exits() -> SectorWorld:
    """Ring 0->1->2->3->0 (no waiting on it), exit i -> 4+i from every ring cell, 8 feeds 0."""
    edges = [(0, 1), (1, 2), (2, 3), (3, 0)] + [(i, 4 + i) for i in range(4)] + [(8, 0)]
    return SectorWorld(succ_from_edges(9, edges), everywhere, no_wait=frozenset(range(4)))


def test_full_roundabout_with_exits_empties():
    log = rolling(ring_with_exits(), [0, 1, 2, 3], [6, 7, 4, 5], horizon=8, steps=10)
    assert log == [(0, 1, 2, 3), (1, 2, 3, 0), (2, 3, 0, 1), (6, 7, 4, 5)]


@pytest.mark.parametrize("priority", [by_id, by_distance], ids=["by_id", "by_distance"])
def test_full_roundabout_with_a_robot_waiting_to_enter(priority):
    log = rolling(
        ring_with_exits(), [0, 1, 2, 3, 8], [6, 7, 4, 5, 1], horizon=8, steps=12, priority=priority
    )
    assert log[1][:4] == (1, 2, 3, 0)  # the ring moves at once; 8 waits (0 is taken at t=1)
    assert log[-1] == (6, 7, 4, 5, 1)


def test_every_plan_has_a_next_cell():
    succ = [[1, 2], [3], [3], []]
    world = SectorWorld(succ, everywhere)
    agents = [Agent(0, 0, 0, (0,)), Agent(1, 1, 2, (1,))]
    plans = plan_sector(world, agents, lambda g: dist_to(succ, g), Reservations(), horizon=1)
    assert all(len(path) >= 2 for path in plans.values())


def test_plan_sector_keeps_reservations_it_was_given():
    """A foreign robot holding cell 1 at t=1 (e.g. one leaving the sector) is respected."""
    world = SectorWorld(succ_from_edges(3, two_way([(0, 1), (1, 2)])), everywhere)
    reservations = Reservations(vertex={(1, 0): 99, (1, 1): 99})
    plans = plan_sector(
        world, [Agent(0, 0, 2)], lambda g: dist_to(world.succ, g), reservations, horizon=6
    )
    assert plans[0][1] == 0


# -- properties -------------------------------------------------------------------------------


@st.composite
def grid_world(draw, min_cells: int = 2):
    width = draw(st.integers(2, 4))
    height = draw(st.integers(2, 4))
    present = draw(st.lists(st.booleans(), min_size=width * height, max_size=width * height))
    cells = grid_cells(width, height, present)
    if len(cells) < min_cells:
        cells = grid_cells(width, height, [True] * (width * height))
    pairs = grid_pairs(cells)
    kinds = draw(st.lists(st.integers(0, 3), min_size=len(pairs), max_size=len(pairs)))
    succ = succ_from_edges(len(cells), oriented(pairs, kinds))
    return succ


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_rolling_loop_never_commits_a_conflict(data):
    succ = data.draw(grid_world(min_cells=3))
    n = len(succ)
    k = data.draw(st.integers(2, min(5, n)))
    starts = data.draw(st.permutations(range(n)))[:k]
    goals = data.draw(st.permutations(range(n)))[:k]
    no_wait = frozenset(data.draw(st.sets(st.sampled_from(range(n)), max_size=n // 3)))
    halted = data.draw(st.lists(st.booleans(), min_size=k, max_size=k))
    horizon = data.draw(st.integers(1, 8))
    priority = data.draw(st.sampled_from([by_id, by_distance]))
    world = SectorWorld(succ, everywhere, no_wait=no_wait)
    log = rolling(world, starts, goals, horizon, steps=12, priority=priority, halted=halted)
    assert log[0] == tuple(starts)


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_single_agent_path_is_a_shortest_path(data):
    succ = data.draw(grid_world())
    graph = nx.DiGraph([(u, v) for u, vs in enumerate(succ) for v in vs])
    graph.add_nodes_from(range(len(succ)))
    start = data.draw(st.sampled_from(range(len(succ))))
    goal = data.draw(st.sampled_from(sorted(nx.descendants(graph, start) | {start})))
    no_wait = frozenset(data.draw(st.sets(st.sampled_from(range(len(succ))))))
    world = SectorWorld(succ, everywhere, no_wait=no_wait)
    length = nx.shortest_path_length(graph, start, goal)
    path, complete = space_time_astar(
        world, Agent(0, start, goal), dist_to(succ, goal), Reservations(), horizon=length + 2
    )
    assert complete
    assert len(path) - 1 == length
    assert path[0] == start and path[-1] == goal
    assert all(graph.has_edge(u, v) for u, v in zip(path, path[1:], strict=False))


def test_cbs_never_gives_away_a_robots_next_cell():
    succ = [[1, 3], [4], [6], [0, 4], [3, 5], [], []]
    world = SectorWorld(succ, everywhere, no_wait=frozenset({0, 5}))
    pos, goals = [2, 4, 0, 1], [1, 0, 3, 4]
    agents = [Agent(i, pos[i], goals[i], (i,)) for i in range(4)]
    plans = plan_sector(world, agents, lambda g: dist_to(succ, g), Reservations(), horizon=3)
    nxt = [plans[i][1] if len(plans[i]) > 1 else pos[i] for i in range(4)]
    assert len(set(nxt)) == 4
