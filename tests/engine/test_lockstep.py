"""The discrete world's onboard avoidance on hand-made moves with known outcomes, and its
collision count, taken from the cells before and after each step: a broken executor shows as
safety stops of the avoidance behind it, a broken avoidance too as collisions."""

from __future__ import annotations

import numpy as np
from cosimhelp import scripted_faults

from whsumo.config import load_scenario
from whsumo.engine import lockstep
from whsumo.engine.lockstep import LockstepWorld, count_conflicts, resolve_moves
from whsumo.engine.move_check import MoveCheck
from whsumo.execute import executor
from whsumo.layout import build_layout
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


def _lab_world(cells: list[int]) -> LockstepWorld:
    """The lab floor's lock-step world with robots in `cells`, no faults."""
    scenario = load_scenario("lab")
    faults, _, _ = scripted_faults(len(cells))
    return LockstepWorld(build_layout(scenario), cells, scenario.planner.k, faults)


def _edge(both_ways: bool = False) -> tuple[int, int]:
    """A move a -> b of the lab floor (one that may also be made back, with `both_ways`)."""
    graph = build_layout(load_scenario("lab")).graph
    return next(
        (u, v) for u, v in sorted(graph.edges) if u != v and (graph.has_edge(v, u) or not both_ways)
    )


def _let_everything_through(pos: list[int], target: dict[int, int]) -> tuple[int, list[int]]:
    """A broken onboard avoidance: every move is made."""
    for robot, cell in target.items():
        pos[robot] = cell
    return 0, sorted(target)


def _release_everything(self, held=None, step=None) -> np.ndarray:
    """A broken executor: every robot not held moves to its next planned cell, whoever is
    there."""
    free = np.ones(self.n, dtype=bool) if held is None else ~np.asarray(held, dtype=bool)
    nxt = np.minimum(self.pos + 1, self.rows.length - 1)
    go = free & (nxt > self.pos)
    self.granted = np.where(go, np.maximum(self.granted, nxt), self.granted)
    return np.where(go, self.rows.cells[np.arange(self.n), nxt], -1)


def test_the_executor_holds_a_robot_behind_one_that_stays_no_stop_no_collision():
    a, b = _edge()
    world = _lab_world([a, b])
    seen = world.apply(Commands(plans={0: [a, b]}))  # robot 1 is not commanded: it stays
    assert world.pos == [a, b] and seen.safety_stops == 0  # not released: it waits
    assert world.safety()["collisions"] == 0
    assert world.describe(0) == {"authority": []}


def test_behind_a_broken_executor_the_avoidance_stops_a_robot_as_a_safety_stop(monkeypatch):
    monkeypatch.setattr(executor.Executor, "moves", _release_everything)
    a, b = _edge()
    world = _lab_world([a, b])
    seen = world.apply(Commands(plans={0: [a, b]}))
    assert world.pos == [a, b] and seen.safety_stops == 1
    assert world.safety()["collisions"] == 0


def test_a_broken_executor_and_avoidance_show_as_collisions_of_the_moves_executed(monkeypatch):
    monkeypatch.setattr(executor.Executor, "moves", _release_everything)
    monkeypatch.setattr(lockstep, "resolve_moves", _let_everything_through)
    a, b = _edge()
    world = _lab_world([a, b])
    world.apply(Commands(plans={0: [a, b]}))
    assert world.pos == [b, b] and world.safety()["collisions"] == 1  # a vertex conflict
    world.apply(Commands())
    assert world.safety()["collisions"] == 2  # still in one cell: counted every step


def test_a_swap_the_checks_let_through_is_a_collision(monkeypatch):
    monkeypatch.setattr(executor.Executor, "moves", _release_everything)
    monkeypatch.setattr(executor, "cyclic_robots", lambda *args: np.zeros(0, dtype=np.int64))
    monkeypatch.setattr(lockstep, "resolve_moves", _let_everything_through)
    monkeypatch.setattr(MoveCheck, "refuse_commands", lambda self, step, pos, plans: set())
    a, b = _edge(both_ways=True)
    world = _lab_world([a, b])
    world.apply(Commands(plans={0: [a, b], 1: [b, a]}))
    assert world.pos == [b, a] and world.safety()["collisions"] == 1


def test_the_world_holds_a_delayed_robot_whatever_the_executor_says(monkeypatch):
    monkeypatch.setattr(executor.Executor, "moves", _release_everything)
    a, b = _edge()
    scenario = load_scenario("lab")
    faults, _, delays = scripted_faults(1)
    world = LockstepWorld(build_layout(scenario), [a], scenario.planner.k, faults)
    delays.delays[1] = [0]
    world.apply(Commands(plans={0: [a, b]}))
    assert world.pos == [a]  # held by its motion delay
    world.apply(Commands(plans={0: [a, b]}))
    assert world.pos == [b]
