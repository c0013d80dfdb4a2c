"""K-step redundancy: what a disconnected robot may still reach, and what it does on its own."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.plan.redundancy import k_step_reach, next_move_disconnected, spatial_route

PLAN = [10, 10, 11, 12, 12, 13, 14, 15, 16]  # a space-time plan with waits


def drive(plan, position, k, exitways, steps=20) -> list[int]:
    """A disconnected robot's cells, step by step, following next_move_disconnected."""
    cells = [position]
    moves = 0
    for _ in range(steps):
        nxt = next_move_disconnected(plan, cells[-1], moves, k, exitways)
        if nxt != cells[-1]:
            moves += 1
        cells.append(nxt)
    return cells


def test_spatial_route_drops_waits():
    assert spatial_route(PLAN) == [10, 11, 12, 13, 14, 15, 16]
    assert spatial_route([3, 7, 7, 3, 2]) == [3, 7, 3, 2]


def test_reach_is_k_moves_along_the_plan():
    assert k_step_reach(PLAN, 11, 3, set()) == [11, 12, 13, 14]
    assert k_step_reach(PLAN, 10, 0, set()) == [10]


def test_reach_stops_at_the_first_exitway():
    assert k_step_reach(PLAN, 11, 3, {13, 14}) == [11, 12, 13]
    assert k_step_reach(PLAN, 13, 3, {13}) == [13]


def test_reach_is_cut_by_the_end_of_the_plan():
    assert k_step_reach(PLAN, 15, 3, set()) == [15, 16]


def test_reach_off_the_plan_is_the_robot_cell():
    assert k_step_reach(PLAN, 99, 3, set()) == [99]


def test_disconnected_robot_stops_after_k_moves():
    cells = drive(PLAN, 11, 3, set())
    assert cells[:5] == [11, 12, 13, 14, 14]
    assert set(cells[4:]) == {14}


def test_disconnected_robot_stops_at_an_exitway():
    assert drive(PLAN, 11, 3, {12})[-1] == 12
    assert next_move_disconnected(PLAN, 12, 0, 3, {12}) == 12


def test_disconnected_robot_follows_a_plan_that_revisits_a_cell():
    """A dodge: 3 -> pocket 7 -> back to 3 -> on to 2. The robot must not go back to 7."""
    plan = [3, 7, 7, 3, 2, 1, 0]
    assert drive(plan, 3, 3, set())[-1] == 2
    assert drive(plan, 3, 3, set())[:5] == [3, 7, 3, 2, 2]


@settings(max_examples=25, deadline=None)
@given(
    route=st.lists(st.integers(0, 12), min_size=1, max_size=10),
    waits=st.lists(st.integers(0, 2), min_size=10, max_size=10),
    k=st.integers(0, 5),
    start=st.integers(0, 1),
    exitways=st.sets(st.integers(0, 12)),
)
def test_a_disconnected_robot_stays_inside_its_reach(route, waits, k, start, exitways):
    """Whatever the plan (waits, revisits), the cells it visits are inside the closed area."""
    cells = [c for i, c in enumerate(route) if i == 0 or c != route[i - 1]]
    plan = [c for c, w in zip(cells, waits, strict=False) for _ in range(w + 1)]
    position = spatial_route(plan)[min(start, len(cells) - 1)]
    reach = k_step_reach(plan, position, k, exitways)
    assert len(reach) <= k + 1
    assert reach[0] == position
    assert not any(c in exitways for c in reach[:-1])
    visited = drive(plan, position, k, exitways)
    assert set(visited) <= set(reach)
    assert visited[-1] == reach[-1]  # it goes as far as the coordinator assumes, no farther
