"""The discrete world's onboard avoidance on hand-made moves with known outcomes."""

from __future__ import annotations

import pytest
from cosimhelp import scripted_faults

from whsumo.config import load_scenario
from whsumo.engine.lockstep import LockstepWorld, count_conflicts, resolve_moves
from whsumo.layout import build_layout, start_stations
from whsumo.plan.contract import Commands


def test_a_chain_follows_its_leader():
    pos = [0, 1, 2]
    stops, movers = resolve_moves(pos, {0: 1, 1: 2, 2: 3})
    assert pos == [1, 2, 3] and stops == 0 and movers == [0, 1, 2]


def test_a_stopped_leader_stops_the_whole_chain():
    pos = [0, 1, 2]  # robot 2 is delayed: it has no move
    stops, movers = resolve_moves(pos, {0: 1, 1: 2})
    assert pos == [0, 1, 2] and stops == 2 and movers == []


def test_a_full_ring_turns_together():
    pos = [0, 1, 2, 3]
    stops, _ = resolve_moves(pos, {0: 1, 1: 2, 2: 3, 3: 0})
    assert pos == [1, 2, 3, 0] and stops == 0


def test_a_swap_and_a_shared_target_are_refused():
    pos = [0, 1]
    assert resolve_moves(pos, {0: 1, 1: 0})[0] == 2 and pos == [0, 1]
    pos = [0, 2]
    stops, movers = resolve_moves(pos, {0: 1, 1: 1})
    assert stops == 1 and movers == [0] and pos == [1, 2]


def test_count_conflicts_sees_vertex_and_swap():
    assert count_conflicts([0, 1], [1, 1]) == 1
    assert count_conflicts([0, 1], [1, 0]) == 1
    assert count_conflicts([0, 1, 2], [1, 2, 0]) == 0  # a rotation is no swap


def _lab_world() -> tuple[LockstepWorld, list[int]]:
    scenario = load_scenario("lab")
    layout = build_layout(scenario)
    cells = [s.cell for s in start_stations(layout, scenario)][: scenario.fleet.robots]
    faults, _, _ = scripted_faults(len(cells))
    return LockstepWorld(layout, cells, scenario.planner.k, faults), cells


def test_a_plan_that_jumps_or_starts_elsewhere_is_a_controller_bug_not_a_move():
    world, cells = _lab_world()
    here = cells[0]
    graph = world.layout.graph
    step = next(iter(graph.successors(here)))
    far = next(c for c in range(world.layout.n_cells) if c != here and not graph.has_edge(here, c))
    for plan in ([here, far], [step, step]):
        with pytest.raises(ValueError, match="robot 0"):
            world.apply(Commands(plans={0: plan}))
    assert world.pos == cells and world.steps_done == 0  # nothing moved
    world.apply(Commands(plans={0: [here, step]}))
    assert world.pos[0] == step
