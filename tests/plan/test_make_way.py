"""The compiled searches of making way give the answers of plain breadth-first searches."""

from __future__ import annotations

from collections.abc import Collection, Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.plan.make_way import MAX_WAY_CHECKS, RECHECK_EVERY, STALLED_STEPS, Ways


def reference_path(succ, start, goal, avoid):
    """A shortest path start -> goal entering no `avoid` cell but the goal: lists and dicts."""
    if start == goal:
        return [start]
    parent = {start: start}
    frontier = [start]
    while frontier:
        nxt = []
        for cell in frontier:
            for other in succ[cell]:
                if other in parent or (other in avoid and other != goal):
                    continue
                parent[other] = cell
                if other == goal:
                    path = [goal]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return path[::-1]
                nxt.append(other)
        frontier = nxt
    return None


def reference_in_the_way(succ, free_standing, standing, movers, step):
    blockers: list[int] = []
    needed: set[int] = set()
    checks = 0
    for cell, goal, last_progress in movers:
        needed.add(goal)
        robot = free_standing.get(goal)
        if robot is not None and goal != cell:
            blockers.append(robot)
        stalled = step - last_progress
        if stalled < STALLED_STEPS or (stalled - STALLED_STEPS) % RECHECK_EVERY:
            continue
        if checks == MAX_WAY_CHECKS:
            continue
        checks += 1
        if reference_path(succ, cell, goal, standing) is not None:
            continue
        path = reference_path(succ, cell, goal, ())
        if path is None:
            continue
        needed.update(path)
        blockers.extend(free_standing[c] for c in path if c in free_standing)
    return sorted(set(blockers)), needed


def reference_aside(
    succ: Sequence[Sequence[int]],
    start: int,
    taken: Collection[int],
    needed: Collection[int],
    endpoints: Collection[int],
    standing: Collection[int],
) -> int | None:
    fallback = None
    seen = {start}
    frontier = [start]
    while frontier:
        nxt = []
        for cell in frontier:
            for other in succ[cell]:
                if other in seen or other in standing:
                    continue
                seen.add(other)
                nxt.append(other)
                if other in taken or other in needed:
                    continue
                if other not in endpoints:
                    return other
                if fallback is None:
                    fallback = other
        frontier = nxt
    return fallback


@st.composite
def floors(draw):
    """A random small grid floor: free cells, moves to free neighbours (some one-way), each
    cell's successors in a random order (the searches must follow that order)."""
    rows, cols = draw(st.integers(2, 6)), draw(st.integers(2, 7))
    free = draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols))
    free[0] = True
    cell_of = {}
    for i, is_free in enumerate(free):
        if is_free:
            cell_of[divmod(i, cols)] = len(cell_of)
    succ = []
    for (r, c), _cell in sorted(cell_of.items(), key=lambda item: item[1]):
        moves = [
            cell_of[n]
            for n in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1))
            if n in cell_of and draw(st.integers(0, 9)) > 0  # one move in ten is missing
        ]
        succ.append(draw(st.permutations(moves)))
    return succ


@st.composite
def situations(draw):
    succ = draw(floors())
    cells = st.integers(0, len(succ) - 1)
    standing = draw(st.sets(cells))
    free_cells = draw(st.sets(st.sampled_from(sorted(standing)))) if standing else set()
    free_standing = {cell: 100 + i for i, cell in enumerate(sorted(free_cells))}
    step = draw(st.integers(0, 30))
    movers = draw(
        st.lists(st.tuples(cells, cells, st.integers(0, step)), max_size=MAX_WAY_CHECKS + 8)
    )
    return succ, free_standing, standing, movers, step


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(situations())
def test_in_the_way_finds_what_plain_searches_find(situation):
    succ, free_standing, standing, movers, step = situation
    assert Ways(succ).in_the_way(free_standing, standing, movers, step) == reference_in_the_way(
        succ, free_standing, standing, movers, step
    )


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(floors(), st.data())
def test_a_path_is_the_plain_searchs_path(succ, data):
    cells = st.integers(0, len(succ) - 1)
    start, goal, avoid = data.draw(cells), data.draw(cells), data.draw(st.sets(cells))
    assert Ways(succ).path(start, goal, avoid) == reference_path(succ, start, goal, avoid)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(floors(), st.data())
def test_aside_sends_each_robot_where_plain_searches_in_turn_do(succ, data):
    cells = st.integers(0, len(succ) - 1)
    starts = data.draw(st.lists(cells, max_size=6))
    taken, needed = data.draw(st.sets(cells)), data.draw(st.sets(cells))
    endpoints, standing = data.draw(st.sets(cells)), data.draw(st.sets(cells))
    expected, taken_now = [], set(taken)
    for start in starts:
        cell = reference_aside(succ, start, taken_now, needed, endpoints, standing)
        expected.append(cell)
        if cell is not None:
            taken_now.add(cell)
    assert Ways(succ).aside(starts, taken, needed, endpoints, standing) == expected


def test_a_search_leaves_no_trace_for_the_next():
    # 0 - 1 - 2 in a row: after a path 0 -> 2 a path 2 -> 0 still finds its way back
    ways = Ways([[1], [0, 2], [1]])
    assert ways.path(0, 2) == [0, 1, 2]
    assert ways.path(2, 0) == [2, 1, 0]
    assert ways.path(0, 2, avoid={1}) is None
    assert ways.aside([0, 0], taken={0}, needed=(), endpoints=()) == [1, 2]
