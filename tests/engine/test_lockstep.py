"""The discrete world's onboard avoidance on hand-made moves with known outcomes."""

from __future__ import annotations

from whsumo.engine.lockstep import count_conflicts, resolve_moves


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
