"""Hand-made cases of the executor with known answers (no SUMO, milliseconds)."""

from __future__ import annotations

import numpy as np
import pytest
from exechelp import Floor

from whsumo.execute import LOCKSTEP, STRICT, ExecutionError, Executor
from whsumo.execute.executor import CYCLE, DISCONNECTED, STARTS_ELSEWHERE


def _steps(
    executor: Executor, held_at: dict[int, list[int]] | None = None, steps: int = 8, start=0
):
    """Run a lock-step floor from control step `start`; returns every robot's cell after
    each step (row per step)."""
    floor = Floor(executor, strict=executor.mode == STRICT)
    trace = [executor.cells.tolist()]
    for step in range(start, start + steps):
        held = np.zeros(executor.n, dtype=bool)
        held[(held_at or {}).get(step, [])] = True
        floor.step(step, held)
        trace.append(executor.cells.tolist())
    assert floor.violations == []
    return trace


# 3 x 3 grid:  0 1 2 / 3 4 5 / 6 7 8


def test_two_robots_cross_one_cell_in_planned_order():
    executor = Executor([3, 1])
    executor.submit(0, {0: [3, 4, 5, 5], 1: [1, 1, 4, 7]})
    trace = _steps(executor, steps=3)
    assert trace == [[3, 1], [4, 1], [5, 4], [5, 7]]  # B follows A through 4, as planned


def test_the_second_visitor_waits_for_a_delayed_first_one():
    executor = Executor([3, 1])
    executor.submit(0, {0: [3, 4, 5, 5], 1: [1, 1, 4, 7]})
    trace = _steps(executor, held_at={0: [0], 1: [0]}, steps=5)
    # A is held two steps; B, free, still does not take cell 4 before A has passed it
    assert [row[0] for row in trace] == [3, 3, 3, 4, 5, 5]
    assert [row[1] for row in trace] == [1, 1, 1, 1, 4, 7]  # one step behind A, as planned


def test_a_follower_stops_behind_its_delayed_leader_and_moves_with_it():
    # corridor 0-1-2-3-4-5: leader at 2 -> 5, follower right behind it at 1 -> 4
    executor = Executor([2, 1])
    executor.submit(0, {0: [2, 3, 4, 5], 1: [1, 2, 3, 4]})
    trace = _steps(executor, held_at={0: [0]}, steps=5)
    assert trace[:5] == [[2, 1], [2, 1], [3, 2], [4, 3], [5, 4]]


def test_strict_mode_keeps_a_cell_of_gap_behind_the_leader():
    executor = Executor([2, 1], mode=STRICT)
    executor.submit(0, {0: [2, 3, 4, 5], 1: [1, 2, 3, 4]})
    trace = _steps(executor, steps=5)
    # the follower enters a cell only after its leader has reached the next one
    assert trace == [[2, 1], [3, 1], [4, 2], [5, 3], [5, 4], [5, 4]]


def test_a_corridor_pass_uses_the_pocket_without_a_swap():
    # corridor 0-1-2-3 with a pocket 5 under cell 1 (4 x 2 grid, 4, 6, 7 blocked):
    # A goes 0 -> 3, B goes 3 -> 0 and steps into the pocket to let A by
    plans = {0: [0, 0, 0, 0, 1, 2, 3], 1: [3, 2, 1, 5, 5, 1, 0]}
    for held_at in ({}, {1: [1], 2: [1], 3: [0]}, {0: [0, 1], 4: [0]}):
        executor = Executor([0, 3])
        executor.submit(0, plans)
        trace = _steps(executor, held_at=held_at, steps=12)
        assert trace[-1] == [3, 0]


def test_a_ring_of_four_rotates_at_once_in_lockstep():
    # 2 x 2 ring 0 -> 1 -> 3 -> 2 -> 0, every cell taken
    ring = [0, 1, 3, 2]
    plans = {r: [ring[(r + t) % 4] for t in range(3)] for r in range(4)}
    executor = Executor(ring)
    assert executor.submit(0, plans).refused == {}
    trace = _steps(executor, steps=2)
    assert trace == [[0, 1, 3, 2], [1, 3, 2, 0], [3, 2, 0, 1]]


def test_a_ring_in_strict_mode_is_a_cycle_and_refused():
    ring = [0, 1, 3, 2]
    plans = {r: [ring[(r + t) % 4] for t in range(3)] for r in range(4)}
    executor = Executor(ring, mode=STRICT)
    report = executor.submit(0, plans)
    assert report.refused == {r: CYCLE for r in range(4)}
    assert report.cycles == 1
    assert _steps(executor, steps=2)[-1] == ring  # nobody moves: no plan, no collision


def test_a_planned_swap_is_refused_in_lockstep():
    executor = Executor([0, 1], mode=LOCKSTEP)
    report = executor.submit(0, {0: [0, 1], 1: [1, 0]})
    assert set(report.refused) == {0, 1}
    assert executor.moves().tolist() == [-1, -1]


def test_a_disconnected_robots_plan_ends_with_its_authority_and_others_wait_there():
    # 2 x 2 block 0 1 / 2 3. B (robot 1) at 2 was planned 2 -> 3 -> 1 and lost its link,
    # granted cell 3: it drives there and no farther, so A's new plan 0 -> 1 -> 3 (head on
    # into B's old plan) closes no cycle; A waits at 1 for B to leave 3.
    executor = Executor([0, 2], max_authority=1)
    executor.submit(0, {0: [0, 0, 0, 0], 1: [2, 3, 1, 1]})
    executor.release()
    executor.set_links([True, False])
    assert executor.remaining(1) == [2, 3]
    report = executor.submit(1, {0: [0, 1, 3]})
    assert report.refused == {}
    trace = _steps(executor, steps=3, start=1)
    assert trace == [[0, 2], [1, 3], [1, 3], [1, 3]]
    executor.set_links([True, True])
    executor.submit(4, {1: [3, 2]})  # heard again, it makes way
    trace = _steps(executor, steps=2, start=4)
    assert trace == [[1, 3], [3, 2], [3, 2]]  # A follows B out of 3 in the same step


def test_a_replan_that_reorders_a_kept_plan_into_a_head_on_meeting_is_refused():
    # B (robot 1) at 2 keeps its plan 2 -> 3 -> 1 (no new one this step); A's new plan
    # 0 -> 1 -> 3 meets it head on: 3 after B, 1 before it (a cycle). Refused: A waits.
    executor = Executor([0, 2])
    executor.submit(0, {0: [0, 0, 0, 0], 1: [2, 2, 3, 1]})
    report = executor.submit(1, {0: [0, 1, 3]})
    assert report.refused == {0: CYCLE} and report.cycles == 1
    assert executor.remaining(0) == [0]  # A keeps its old plan: wait where it is
    assert executor.remaining(1) == [2, 3, 1]
    trace = _steps(executor, steps=3, start=1)
    assert trace[-1] == [0, 1]


def test_a_disconnected_robot_drives_on_its_authority_and_others_wait_on_it():
    # corridor 0..6: B (robot 1) at 3 heads for 6, A follows from 0 to 5
    executor = Executor([0, 3], max_authority=2)
    executor.submit(0, {0: [0, 1, 2, 3, 4, 5], 1: [3, 4, 5, 6, 6, 6]})
    executor.set_links([True, True])
    executor.release()
    executor.set_links([True, False])
    assert executor.authority(1) == [4, 5]
    trace = _steps(executor, steps=6)
    assert [row[1] for row in trace] == [3, 4, 5, 5, 5, 5, 5]  # stops at its authority's end
    assert [row[0] for row in trace] == [0, 1, 2, 3, 4, 4, 4]  # waits behind it, no collision
    assert executor.remaining(1) == [5]  # its plan ended with its authority
    executor.set_links([True, True])
    executor.submit(6, {1: [5, 6]})  # heard again, it gets a plan
    trace = _steps(executor, steps=3, start=6)
    assert trace[-1] == [5, 6]


def test_plans_for_disconnected_robots_or_from_elsewhere_are_refused():
    executor = Executor([0, 5])
    executor.set_links([True, False])
    report = executor.submit(0, {0: [1, 2], 1: [5, 6]})
    assert report.refused == {0: STARTS_ELSEWHERE, 1: DISCONNECTED}


def test_a_world_that_moves_a_robot_outside_its_authority_is_an_error():
    executor = Executor([0, 5])
    executor.submit(0, {0: [0, 1, 2], 1: [5, 5, 5]})
    executor.release()
    with pytest.raises(ExecutionError, match="robot 0 reported in cell 3"):
        executor.observe([3, 5])


def test_authority_is_at_most_k_cells_and_a_replan_keeps_what_was_granted():
    executor = Executor([0], max_authority=3, mode=STRICT)
    executor.submit(0, {0: [0, 1, 2, 3, 4, 5]})
    assert executor.release().tolist() == [3]
    assert executor.authority(0) == [1, 2, 3]
    executor.observe([1])
    executor.submit(1, {0: [1, 2, 7, 8]})  # turns off after cell 2: cells 2 stays granted
    assert executor.authority(0) == [2]
    assert executor.release().tolist() == [3]


def test_a_robot_that_loses_its_link_stops_at_the_first_exitway_of_its_authority():
    executor = Executor([0], max_authority=3, exitways={2, 3})
    executor.submit(0, {0: [0, 1, 2, 3, 4]})
    executor.release()
    assert executor.authority(0) == [1, 2, 3]
    executor.set_links([False])
    assert executor.authority(0) == [1, 2]  # it drives into the exit-way and stops there
    trace = _steps(executor, steps=4)
    assert [row[0] for row in trace] == [0, 1, 2, 2, 2]


def test_a_robot_at_an_exitway_when_its_link_breaks_stays_there():
    executor = Executor([2], max_authority=3, exitways={2})
    executor.submit(0, {0: [2, 3, 4]})
    executor.release()
    executor.set_links([False])
    assert executor.authority(0) == []


def test_a_planned_wait_is_kept_and_a_late_robot_drives_on():
    executor = Executor([0])
    executor.submit(0, {0: [0, 0, 0, 1, 2]})  # e.g. a service of three steps, then away
    assert [row[0] for row in _steps(executor, steps=5)] == [0, 0, 0, 1, 2, 2]
    executor = Executor([0])
    executor.submit(0, {0: [0, 1, 2, 3]})
    trace = _steps(executor, held_at={0: [0], 1: [0]}, steps=4)
    assert [row[0] for row in trace] == [0, 0, 0, 1, 2]  # two steps late, then one a step


def test_a_granted_cell_stays_granted_when_a_replan_adds_a_wait_before_it():
    # strict: a kinematic robot keeps the first cell granted to it through a replan, and a
    # later release must not take it back (its place first in the cell's order stays, so the
    # others' plans were checked for cycles with it there)
    executor = Executor([0], mode=STRICT, max_authority=3)
    executor.submit(0, {0: [0, 1, 2]})
    executor.release()
    assert executor.authority(0) == [1, 2]
    executor.submit(1, {0: [0, 0, 1, 2]})  # the robot has not moved; now it is to wait
    assert executor.authority(0) == [1]
    executor.release()
    assert executor.authority(0) == [1]


def test_a_plan_back_into_the_robots_own_cell_is_released_through():
    # 0 -> 1 -> 0: its return into 0 waits only on itself having left 0, which its plan's
    # order guarantees, so both cells are released at once
    executor = Executor([0], max_authority=2, mode=STRICT)
    executor.submit(0, {0: [0, 1, 0]})
    executor.release()
    assert executor.authority(0) == [1, 0]


def test_an_offline_robot_keeps_its_plans_waits_on_the_lockstep_clock():
    # planned: one step to 1, a wait of two steps there, then 2 and 3
    plan = [0, 1, 1, 1, 2, 3]
    executor = Executor([0], max_authority=3)
    executor.submit(0, {0: plan})
    executor.release()
    assert executor.authority(0) == [1]  # what is due now
    executor.set_links([False])
    assert executor.authority(0) == [1, 2, 3]  # what it takes with it: released, not yet due
    assert [row[0] for row in _steps(executor, steps=6)] == plan + [3]  # its plan's times
    strict = Executor([0], max_authority=3, mode=STRICT)
    strict.submit(0, {0: plan})
    strict.release()
    strict.set_links([False])
    assert strict.authority(0) == [1]  # a kinematic robot takes only what is due


def test_an_offline_robot_takes_no_cell_another_robot_is_to_pass_first():
    # corridor 0-1-2-3-4: B (robot 1) at 2 is planned through 3 before A, which waits at 0
    # and then follows it; B is held at 2 while A is offline: A stops at 1, behind it
    executor = Executor([0, 2], max_authority=3)
    executor.submit(0, {0: [0, 0, 1, 2, 3], 1: [2, 3, 4, 4, 4]})
    executor.release()
    executor.set_links([False, True])
    assert executor.authority(0) == [1]  # 2 is B's until B has left it
    trace = _steps(executor, held_at={step: [1] for step in range(4)}, steps=4)
    assert [row[0] for row in trace] == [0, 0, 1, 1, 1]
    assert [row[1] for row in trace] == [2, 2, 2, 2, 2]


def test_a_robot_heard_for_an_instant_takes_a_fresh_authority_on_its_plan():
    # corridor 0..6, K = 2: offline, the robot drives its two cells and stands; its link back
    # and lost again in one draw, it hears the executor once and drives two more
    executor = Executor([0], max_authority=2)
    executor.submit(0, {0: [0, 1, 2, 3, 4, 5, 6]})
    executor.release()
    executor.set_links([False])
    assert executor.remaining(0) == [0, 1, 2]  # its plan ends with its authority
    assert [row[0] for row in _steps(executor, steps=3)] == [0, 1, 2, 2]
    executor.hear(3, [0])
    assert not executor.connected[0]  # heard, and offline again
    assert executor.authority(0) == [3, 4] and executor.remaining(0) == [2, 3, 4]
    assert [row[0] for row in _steps(executor, steps=3, start=3)] == [2, 3, 4, 4]
    executor.set_links([True])
    executor.submit(6, {0: [4, 5]})  # back for good: a new plan replaces the cut one
    assert executor.tails == {}
    assert [row[0] for row in _steps(executor, steps=2, start=6)] == [4, 5, 5]


def test_a_heard_robot_keeps_its_plans_times_and_takes_no_cell_still_taken():
    # corridor 0..5: A (robot 0) is to wait at 1, then follow B (at 3) through 3 and 4. Offline,
    # A takes 1 and 2 (3 is B's); each time it is heard it takes only what is released at
    # that instant: nothing of the cell B is in, nothing before its planned step
    executor = Executor([0, 3], max_authority=3)
    executor.submit(0, {0: [0, 1, 1, 1, 2, 3, 4, 4], 1: [3, 3, 3, 3, 4, 5, 5, 5]})
    executor.release()
    executor.set_links([False, True])
    assert executor.authority(0) == [1, 2]
    trace = _steps(executor, steps=2)
    executor.hear(2, [0])  # B is still in 3
    assert executor.authority(0) == [2] and executor.remaining(0) == [1, 2]
    trace += _steps(executor, steps=2, start=2)[1:]
    executor.hear(4, [0])  # B has left 3 and is in 4
    assert executor.authority(0) == [3]
    trace += _steps(executor, steps=4, start=4)[1:]
    assert [row[0] for row in trace] == [0, 1, 1, 1, 2, 3, 3, 3, 3]  # 2 and 3 as planned
    assert [row[1] for row in trace] == [3, 3, 3, 3, 4, 5, 5, 5, 5]


# -- a kinematic world's needs: junctions crossed in one movement, cells it cannot give back --


def test_a_junction_is_released_whole_up_to_the_cell_beyond_or_not_at_all():
    # corridor 0-1-2-3-4-5 with junction cells 2 and 3: robot 1 stands in 4, beyond the junction
    executor = Executor([1, 4], mode=STRICT, max_authority=4, junctions={2, 3})
    executor.submit(0, {0: [1, 2, 3, 4], 1: [4, 5]})
    executor.release()
    assert executor.authority(1) == [5]
    assert executor.authority(0) == []  # 4 is taken: it does not stop inside the junction
    executor.observe([1, 5])
    executor.release()
    assert executor.authority(0) == [2, 3, 4]


def test_junction_cells_order_nobody_and_make_no_cycle():
    # two robots planned through two junction cells in opposite orders: a cycle on ordinary
    # cells, none where another rule (SUMO's junction guard) keeps the order
    plans = {0: [0, 1, 2, 6], 1: [3, 2, 1, 7]}
    assert set(Executor([0, 3], mode=STRICT).submit(0, plans).refused) == {0, 1}
    executor = Executor([0, 3], mode=STRICT, max_authority=3, junctions={1, 2})
    assert executor.submit(0, plans).refused == {}
    executor.release()
    assert executor.authority(0) == [1, 2, 6] and executor.authority(1) == [2, 1, 7]


def test_a_replan_keeps_the_cells_the_world_says_the_robot_cannot_stop_short_of():
    executor = Executor([0, 5], mode=STRICT, max_authority=3)
    executor.submit(0, {0: [0, 1, 2, 3], 1: [5, 5]})
    executor.release()
    assert executor.authority(0) == [1, 2, 3]
    committed = np.array([2, 0])
    executor.submit(1, {0: [0, 0, 1, 2, 3], 1: [5, 2]}, committed)  # robot 1 wants 2 first
    assert executor.authority(0) == [1, 2]  # two kept, not the default one
    executor.release()
    assert executor.authority(1) == []  # robot 1 waits until robot 0 has passed 2


def test_a_straddling_robot_has_not_left_the_node_its_rear_is_over():
    # robot 1 follows robot 0 along the corridor 0-1-2-3: it may enter 1 only once robot 0's
    # body (front in 2) has left 1, not when its front is in 2
    executor = Executor([1, 0], mode=STRICT, max_authority=2)
    executor.submit(0, {0: [1, 2, 3], 1: [0, 1, 2]})
    executor.release()
    assert executor.authority(1) == []
    executor.observe([2, 0], np.array([True, False]))  # front in 2, rear still over 1
    assert executor.cells.tolist() == [1, 0]
    assert executor.release().tolist() == [2, 0]
    executor.observe([2, 0])  # its rear is out of 1 now
    assert executor.cells.tolist() == [2, 0]
    executor.release()
    assert executor.authority(1) == [1]


def _straddling_at_step_1(executor: Executor, robot: int, plan: list[int]) -> None:
    """`robot` drives `plan` from step 0 and is observed with its front in `plan[1]`, its
    rear still over `plan[0]` (a kinematic body over two cells)."""
    executor.submit(0, {robot: plan})
    executor.release()
    cells = executor.cells.copy()
    cells[robot] = plan[1]
    straddling = np.zeros(executor.n, dtype=bool)
    straddling[robot] = True
    executor.observe(cells, straddling)
    assert executor.cells[robot] == plan[0]


@pytest.mark.parametrize("early", [False, True])
def test_a_plan_anchored_behind_a_straddling_front_keeps_the_planners_times(early):
    # robot 1's rear is over 0, its front in 1; the planner, seeing it in 1, plans it into 2
    # one step before robot 0 (whose path 4-2 meets it there). Anchored behind the front,
    # the plan [0, 1, 2] would put robot 1 in 2 a step late, tied with robot 0, and robot 0
    # (the lower id) would go first
    executor = Executor([4, 0], mode=STRICT, max_authority=3)
    _straddling_at_step_1(executor, 1, [0, 1, 2])
    plans = {0: [4, 4, 2], 1: [0, 1, 2]}  # robot 1's planner plan: [1, 2]
    shift = np.array([0, 1]) if early else None
    executor.submit(1, plans, None, shift)
    executor.release(1, np.array([0, 1]))
    if early:
        assert executor.authority(1) == [1, 2]  # first in 2, as planned
        assert executor.authority(0) == []  # after robot 1
    else:
        assert executor.authority(1) == [1]  # waits for robot 0, planned after it


def test_a_straddling_front_is_released_no_sooner_than_its_plan_says():
    # the planner has robot 1 wait a step in 1 (its front's cell), then go on to 2
    executor = Executor([7, 0], mode=STRICT, max_authority=3)
    _straddling_at_step_1(executor, 1, [0, 1, 2])
    executor.submit(1, {1: [0, 1, 1, 2]}, None, np.array([0, 1]))
    front = np.array([0, 1])
    executor.release(1, front)
    assert executor.authority(1) == [1]  # the wait is kept
    executor.release(2, front)
    assert executor.authority(1) == [1, 2]


def test_a_robot_placed_outside_its_plan_stands_there_until_its_next_plan():
    executor = Executor([0, 5], mode=STRICT)
    executor.submit(0, {0: [0, 1, 2], 1: [5, 4, 3]})
    executor.release()
    executor.place(0, 7)
    assert executor.cells.tolist() == [7, 5] and executor.remaining(0) == [7]
    assert executor.release().tolist()[0] == 0
    assert executor.submit(1, {0: [7, 8]}).refused == {}
    executor.release()
    assert executor.authority(0) == [8]
