"""What the SUMO world adds to the executor, on hand-made plans (no SUMO, milliseconds)."""

from __future__ import annotations

import numpy as np

from whsumo.engine.kinematic import anchor_plans, split_cycles
from whsumo.execute import STRICT, Executor

# corridor cells 0-1-2-3-4-5 (the executor needs no floor: cells are ids)


def test_a_plan_from_the_front_cell_is_prefixed_with_the_node_the_rear_is_over():
    executor = Executor([1], mode=STRICT)
    executor.submit(0, {0: [1, 2, 3, 4]})
    executor.release()
    executor.observe([2], np.array([True]))  # front in 2, rear still over 1
    assert executor.cells.tolist() == [1]
    plans, committed, kept = anchor_plans(executor, [2], {0: [2, 3, 4]}, {})
    assert plans == {0: [1, 2, 3, 4]} and committed.tolist() == [1] and kept == []


def test_a_plan_that_leaves_the_cells_sumo_was_told_is_not_taken():
    executor = Executor([1], mode=STRICT)
    executor.submit(0, {0: [1, 2, 3, 4]})
    executor.release()
    told = {0: [2, 3]}  # SUMO drives it to the end of 3
    plans, committed, kept = anchor_plans(executor, [1], {0: [1, 2, 7]}, told)
    assert plans == {} and kept == [0] and committed.tolist() == [2]
    plans, committed, kept = anchor_plans(executor, [1], {0: [1, 2, 3, 5]}, told)
    assert plans == {0: [1, 2, 3, 5]} and kept == []
    assert executor.submit(1, plans, committed).refused == {}
    assert executor.authority(0) == [2, 3]  # both told cells stay released


def test_a_rotation_is_held_and_a_swap_is_a_planner_error():
    ring = [0, 1, 3, 2]
    plans = {r: [ring[r], ring[(r + 1) % 4]] for r in range(4)}
    executor = Executor(ring, mode=STRICT)
    report = executor.submit(0, plans)
    assert split_cycles(0, ring, plans, report, [True] * 4) == ([0, 1, 2, 3], [])
    swap = {0: [0, 1], 1: [1, 0]}
    executor = Executor([0, 1], mode=STRICT)
    report = executor.submit(0, swap)
    assert split_cycles(0, [0, 1], swap, report, [True] * 2) == ([], [0, 1])
