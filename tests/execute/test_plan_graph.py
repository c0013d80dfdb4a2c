"""The plan graph against networkx: visit order, and the cycle check with its shortcut."""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.execute.plan_graph import (
    NONE,
    RANK_OCCUPANT,
    Rows,
    cyclic_robots,
    order_visits,
    routes_from_plans,
)


def test_waits_are_compressed_and_keys_are_first_arrivals():
    robots, rows = routes_from_plans(10, {3: [5, 5, 6, 6, 7], 1: [2, 3]})
    assert robots.tolist() == [1, 3]
    assert rows.cells.tolist() == [[2, 3, NONE], [5, 6, 7]]
    assert rows.keys.tolist() == [[10, 11, NONE], [10, 12, 14]]
    assert rows.length.tolist() == [2, 3]


def _random_rows(seed: int, robots: int, cells: int, width: int):
    rng = np.random.default_rng(seed)
    length = rng.integers(1, width + 1, robots)
    grid = np.full((robots, width), NONE)
    keys = np.full((robots, width), NONE)
    for r in range(robots):
        route = [int(rng.integers(cells))]
        while len(route) < length[r]:
            nxt = int(rng.integers(cells))
            if nxt != route[-1]:
                route.append(nxt)
        grid[r, : length[r]] = route
        keys[r, : length[r]] = np.cumsum(rng.integers(1, 4, length[r])) - int(rng.integers(0, 6))
    rank = rng.integers(0, 3, (robots, width)).astype(np.int8)
    rank[:, 0] = RANK_OCCUPANT
    return Rows(grid, keys, length), rank


def _reference(rows: Rows, pred_robot, pred_col, rotations_allowed: bool) -> set[int]:
    graph = nx.DiGraph()
    along = set()
    for r in range(rows.length.size):
        for i in range(rows.length[r]):
            graph.add_node((r, i))
            if i:
                graph.add_edge((r, i - 1), (r, i))
                along.add(((r, i - 1), (r, i)))
            lead, col = pred_robot[r, i], pred_col[r, i]
            if lead >= 0 and col + 1 < rows.length[lead]:
                graph.add_edge((int(lead), int(col) + 1), (r, i))
    bad = set()
    for component in nx.strongly_connected_components(graph):
        if len(component) < 2:
            continue
        has_along = any((u, v) in along for u in component for v in component)
        if not rotations_allowed or len(component) == 2 or has_along:
            bad |= {r for r, _ in component}
    return bad


@settings(max_examples=100, deadline=None, database=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    robots=st.integers(1, 7),
    cells=st.integers(2, 8),
    width=st.integers(1, 5),
    rotations=st.booleans(),
)
def test_cycles_are_those_networkx_finds(seed, robots, cells, width, rotations):
    rows, rank = _random_rows(seed, robots, cells, width)
    pred_robot, pred_col = order_visits(rows, rank)
    # the order: per cell, visits sorted by (rank, key, robot), each after its predecessor
    for r in range(robots):
        for i in range(rows.length[r]):
            lead, col = pred_robot[r, i], pred_col[r, i]
            if lead >= 0:
                assert rows.cells[lead, col] == rows.cells[r, i]
                assert (rank[lead, col], rows.keys[lead, col], lead) < (
                    rank[r, i],
                    rows.keys[r, i],
                    r,
                )
    found = cyclic_robots(rows, pred_robot, pred_col, rotations).tolist()
    assert found == sorted(_reference(rows, pred_robot, pred_col, rotations))
