"""The jam breaker of two-way floors: robots stuck across sector borders moved by one joint
PIBT step (whsumo.plan.jam_breaker), on a hand-made case with a known answer and in runs of
the lock-step world on a grid of one-cell-wide aisles where the sectors alone deadlock."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fieldhelp import aisles_scenario, grid_of_aisles

from whsumo.api import run
from whsumo.config import Scenario
from whsumo.layout import TwoWayLayout, build_layout
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.jam_breaker import JamBreaker, rotations
from whsumo.plan.robots import Fleet, RobotState

# A dead-end stub on an aisle: one cell wide, nobody can pass anybody in it.
STUB = ["@@@@@", "@@.@@", "@@.@@", "@...@", "@@@@@"]


def scenario(tmp_path: Path, rows: list[str], robots: int, seed: int, **planner) -> Scenario:
    return aisles_scenario(
        tmp_path, rows, robots, seed=seed, tasks=120, planner={"deadlock_steps": 100, **planner}
    )


def test_a_robot_in_a_dead_end_is_pushed_out_by_the_one_leaving_it(tmp_path: Path) -> None:
    layout = build_layout(scenario(tmp_path, STUB, 1, 1))
    assert isinstance(layout, TwoWayLayout)
    floor = FloorIndex(layout)
    cell = {layout.map_position(c): c for c in range(layout.n_cells)}
    # Robot 0 at the stub's end heads out to 3:1; robot 1 below it heads for the stub's end.
    fleet = Fleet([cell[(1, 2)], cell[(2, 2)]])
    fleet.goal = [cell[(3, 1)], cell[(1, 2)]]
    fleet.state = [RobotState.ERRAND, RobotState.ERRAND]
    waits = {0: [cell[(1, 2)]] * 3, 1: [cell[(2, 2)]] * 3}
    breaker = JamBreaker(floor, after=5)
    assert breaker.break_jam(fleet, 4, waits, closed=()) == waits  # not stuck long enough yet
    moved = breaker.break_jam(fleet, 5, waits, closed=())
    # Both waited alike; robot 0 goes first, pushes robot 1 down out of its way.
    assert moved == {0: [cell[(1, 2)], cell[(2, 2)]], 1: [cell[(2, 2)], cell[(3, 2)]]}
    # A cell closed for a disconnected robot is never entered: robot 1 cannot make room.
    held = breaker.break_jam(fleet, 6, waits, closed={cell[(3, 2)]})
    assert {r: p[1] for r, p in held.items()} == {0: cell[(1, 2)], 1: cell[(2, 2)]}
    # Robots halted by the world keep their plans.
    assert breaker.break_jam(fleet, 6, waits, closed=(), halted={0, 1}) == waits


@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3])
def test_jams_across_sector_borders_deadlock_the_sectors_and_are_broken(tmp_path, seed) -> None:
    rows = grid_of_aisles(4, 3)
    alone = run(scenario(tmp_path, rows, 14, seed, jam_steps=0), engine="discrete").summary
    assert alone.outcome == "deadlock" and alone.deadlocks > 0
    assert alone.tasks_finished < 120
    summary = run(scenario(tmp_path, rows, 14, seed), engine="discrete").summary
    assert summary.outcome == "finished", summary.deadlock_detail
    assert summary.tasks_finished == 120 and summary.deadlocks == 0
    assert summary.planner_errors == 0 and summary.collisions == 0
    assert summary.safety_stops == 0


def test_a_ring_rotates_in_lock_step_and_never_in_sumo(tmp_path: Path) -> None:
    # Four robots on a 2 x 2 block, each with its goal in the next one's cell (clockwise).
    layout = build_layout(scenario(tmp_path, ["@@@@", "@..@", "@..@", "@@@@"], 1, 1))
    floor = FloorIndex(layout)
    cell = {layout.map_position(c): c for c in range(layout.n_cells)}
    ring = [(1, 1), (1, 2), (2, 2), (2, 1)]
    fleet = Fleet([cell[p] for p in ring])
    fleet.goal = [cell[ring[(i + 1) % 4]] for i in range(4)]
    fleet.state = [RobotState.ERRAND] * 4
    waits = {i: [cell[p]] * 2 for i, p in enumerate(ring)}
    turned = JamBreaker(floor, after=1).break_jam(fleet, 1, waits, closed=())
    assert {r: p[1] for r, p in turned.items()} == dict(enumerate(fleet.goal))
    held = JamBreaker(floor, after=1, rotations=False).break_jam(fleet, 1, waits, closed=())
    assert {r: p[1] for r, p in held.items()} == dict(enumerate(fleet.pos))


def test_a_ring_in_sumo_comes_apart_by_a_robot_stepping_aside(tmp_path: Path) -> None:
    # A 2 x 2 ring with one free cell, beside its least urgent robot (3). Were robot 3 made
    # to wait, robot 2 behind it could go nowhere and nobody of the jam would move, every
    # step again (kiva.map's deadlock in SUMO); robot 3 steps aside into the free cell
    # instead and the others follow it as a chain.
    rows = ["@@@@@", "@@..@", "@...@", "@@@@@"]
    layout = build_layout(scenario(tmp_path, rows, 1, 1))
    floor = FloorIndex(layout)
    cell = {layout.map_position(c): c for c in range(layout.n_cells)}
    ring = [(1, 2), (1, 3), (2, 3), (2, 2)]  # clockwise; (2, 1) is free, beside robot 3
    fleet = Fleet([cell[p] for p in ring])
    fleet.goal = [cell[ring[(i + 1) % 4]] for i in range(4)]
    fleet.state = [RobotState.ERRAND] * 4
    waits = {i: [cell[p]] * 2 for i, p in enumerate(ring)}
    moved = JamBreaker(floor, after=1, rotations=False).break_jam(fleet, 1, waits, closed=())
    nxt = [moved[r][1] for r in range(4)]
    assert nxt == [cell[(1, 3)], cell[(2, 3)], cell[(2, 2)], cell[(2, 1)]]
    assert rotations(fleet.pos, np.array(nxt), set(range(4))) == []


def test_two_robots_seen_in_one_cell_keep_the_sectors_plans(tmp_path: Path) -> None:
    # SUMO may see a follower's centre in the cell of a leader that braked: no PIBT step
    # exists for two robots in one cell, so the jam breaker leaves the plans as they are
    layout = build_layout(scenario(tmp_path, STUB, 1, 1))
    floor = FloorIndex(layout)
    cell = {layout.map_position(c): c for c in range(layout.n_cells)}
    fleet = Fleet([cell[(2, 2)], cell[(2, 2)], cell[(3, 1)]])
    fleet.goal = [cell[(1, 2)], cell[(1, 2)], cell[(3, 3)]]
    fleet.state = [RobotState.ERRAND] * 3
    waits = {r: [fleet.pos[r]] * 2 for r in range(3)}
    assert JamBreaker(floor, after=1, rotations=False).break_jam(fleet, 1, waits, ()) == waits


def test_rings_among_given_robots() -> None:
    # cells 0..4; robots 0-2 turn round a ring 0 -> 1 -> 2 -> 0, robot 3 moves to free cell 4
    pos = [0, 1, 2, 3]
    nxt = np.array([1, 2, 0, 4])
    assert rotations(pos, nxt, {0, 1, 2, 3}) == [[0, 1, 2]]
    assert rotations(pos, nxt, {0, 1, 3}) == []  # robot 2 is not among them: no ring
