"""Greedy allocation: the nearest free robot by road (reverse BFS), ties to the lowest id,
never through a bay but into one; and the forward nearest accepted cell (C5)."""

from __future__ import annotations

from types import SimpleNamespace

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planhelp import grid_cells, grid_pairs, oriented, succ_from_edges, two_way

from whsumo.plan.allocation import NearestFreeRobot, nearest_free_robot
from whsumo.plan.tasks import Task


def pred_of(succ: list[list[int]]) -> list[list[int]]:
    pred: list[list[int]] = [[] for _ in succ]
    for u, vs in enumerate(succ):
        for v in vs:
            pred[v].append(u)
    return pred


def no_bays(cell: int) -> bool:
    return False


def one_way_loop(n: int = 10) -> list[list[int]]:
    """Cells 0 -> 1 -> ... -> n-1 -> 0 around a ring: 1 is next to 0 but n-1 moves away."""
    return succ_from_edges(n, [(i, (i + 1) % n) for i in range(n)])


def test_nearest_by_road_not_by_euclid():
    robots = {1: 0, 7: 5}  # robot 0 one cell behind the target's back, robot 5 three moves away
    found = nearest_free_robot(pred_of(one_way_loop()), 0, robots.get, no_bays)
    assert found == (5, 3)


def test_far_robot_is_found_when_it_is_the_only_one():
    found = nearest_free_robot(pred_of(one_way_loop()), 0, {1: 0}.get, no_bays)
    assert found == (0, 9)


def test_robot_on_the_target_is_at_distance_zero():
    assert nearest_free_robot(pred_of(one_way_loop()), 4, {4: 3, 3: 1}.get, no_bays) == (3, 0)


def test_ties_go_to_the_lowest_robot_id():
    # 0 <- 1 <- 2 and 0 <- 3 <- 4: robots at 2 and 4 are both two moves away
    succ = succ_from_edges(5, [(1, 0), (2, 1), (3, 0), (4, 3)])
    assert nearest_free_robot(pred_of(succ), 0, {2: 8, 4: 2}.get, no_bays) == (2, 2)
    assert nearest_free_robot(pred_of(succ), 0, {2: 1, 4: 6}.get, no_bays) == (1, 2)


def test_search_does_not_pass_through_a_bay():
    """Robot at 0: 0 -> bay 5 -> 4 (2 moves, through a bay) or 0 -> 1 -> 2 -> 3 -> 4 (4)."""
    succ = succ_from_edges(6, [(0, 5), (5, 4), (0, 1), (1, 2), (2, 3), (3, 4)])
    found = nearest_free_robot(pred_of(succ), 4, {0: 0}.get, lambda c: c == 5)
    assert found == (0, 4)
    # without the bay rule the short way would win
    assert nearest_free_robot(pred_of(succ), 4, {0: 0}.get, no_bays) == (0, 2)


def test_robot_parked_in_a_bay_is_found():
    """Lane 0 -> 1 -> 2 -> 3; bay 4 hangs off 1 (1 -> 4 -> 1)."""
    succ = succ_from_edges(5, [(0, 1), (1, 2), (2, 3)] + two_way([(1, 4)]))
    robots = {4: 2, 0: 1}  # parked robot 2 is 3 moves from 3, robot 1 on the lane too
    assert nearest_free_robot(pred_of(succ), 3, robots.get, lambda c: c == 4) == (1, 3)
    assert nearest_free_robot(pred_of(succ), 3, {4: 2}.get, lambda c: c == 4) == (2, 3)


def test_no_free_robot_reachable():
    succ = succ_from_edges(3, [(0, 1)])
    assert nearest_free_robot(pred_of(succ), 1, {2: 0}.get, no_bays) is None


def random_floor(data, side: int, robots: int):
    """A random grid of 2..`side` cells a side with random one- and two-way moves, some bays,
    and up to `robots` robots: (successors, bays, robot by cell)."""
    width, height = data.draw(st.integers(2, side)), data.draw(st.integers(2, side))
    cells = grid_cells(width, height, [True] * (width * height))
    pairs = grid_pairs(cells)
    kinds = data.draw(st.lists(st.integers(0, 3), min_size=len(pairs), max_size=len(pairs)))
    succ = succ_from_edges(len(cells), oriented(pairs, kinds))
    n = len(succ)
    bays = data.draw(st.sets(st.integers(0, n - 1), max_size=n // 3))
    robot_cells = data.draw(st.lists(st.integers(0, n - 1), unique=True, max_size=robots))
    ids = data.draw(st.permutations(range(len(robot_cells))))
    return succ, bays, dict(zip(robot_cells, ids, strict=True))


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_nearest_free_robot_matches_networkx(data):
    succ, bays, robots = random_floor(data, side=4, robots=5)
    n = len(succ)
    target = data.draw(st.integers(0, n - 1))
    graph = nx.DiGraph([(u, v) for u, vs in enumerate(succ) for v in vs])
    graph.add_nodes_from(range(n))
    options = []
    for cell, robot in robots.items():
        # no bay strictly between the robot and the target
        keep = [c for c in range(n) if c not in bays or c in (cell, target)]
        try:
            options.append((nx.shortest_path_length(graph.subgraph(keep), cell, target), robot))
        except nx.NetworkXNoPath:
            pass
    found = nearest_free_robot(pred_of(succ), target, robots.get, bays.__contains__)
    assert found == (None if not options else min(options)[::-1])


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_the_compiled_allocation_gives_each_task_the_plain_searchs_robot(data):
    succ, bays, free_at = random_floor(data, side=5, robots=6)
    n = len(succ)
    targets = data.draw(st.lists(st.integers(0, n - 1), max_size=6))
    tasks = [
        Task(id=i, published=0, pickup=0, working=None, goals=(t,)) for i, t in enumerate(targets)
    ]
    floor = SimpleNamespace(pred=pred_of(succ), is_bay=[c in bays for c in range(n)])
    expected, free = [], dict(free_at)
    for task in tasks:
        if not free:
            break
        found = nearest_free_robot(floor.pred, task.goals[0], free.get, bays.__contains__)
        if found is None:
            break
        robot = found[0]
        del free[next(c for c, r in free.items() if r == robot)]
        expected.append((task.id, robot))
    allocator = NearestFreeRobot()
    for _ in range(2):  # twice: the second call reuses the arrays of the floor
        offers = ((task, 0) for task in tasks)
        answer = allocator.allocate(offers, dict(free_at), floor)
        assert [(task.id, robot) for task, _, robot in answer] == expected
