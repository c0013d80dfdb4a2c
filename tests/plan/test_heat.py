"""Heat map, abnormal map and w_ij = d_ij (1 + k_h h_j + k_l l_j) on known numbers."""

from __future__ import annotations

import numpy as np
import pytest

from whsumo.plan.heat import abnormal_map, edge_weights, heat_map


def test_heat_counts_only_counted_robots_per_capacity():
    sectors = np.array([0, 0, 1, 2, 2, 2])
    counted = np.array([True, False, True, True, True, False])
    capacity = np.array([4.0, 2.0, 8.0, 5.0])
    np.testing.assert_allclose(heat_map(sectors, counted, capacity), [0.25, 0.5, 0.25, 0.0])


def test_heat_of_an_empty_fleet_is_zero():
    heat = heat_map(np.array([], dtype=np.int64), np.array([], dtype=bool), np.ones(3))
    np.testing.assert_array_equal(heat, np.zeros(3))


def test_abnormal_map_counts_abnormal_robots():
    sectors = np.array([1, 1, 1, 0])
    abnormal = np.array([True, True, False, False])
    np.testing.assert_allclose(abnormal_map(sectors, abnormal, np.array([2.0, 4.0])), [0.0, 0.5])


def test_edge_weight_uses_the_head_sector():
    distance = np.array([10.0, 10.0, 5.0])
    head = np.array([1, 0, 1])  # edges 0->1, 1->0, 2->1
    heat = np.array([0.0, 0.5, 0.0])
    lost = np.array([0.2, 0.0, 0.0])
    weights = edge_weights(distance, head, heat, lost, kh=10.0, kl=50.0)
    np.testing.assert_allclose(weights, [10.0 * 6.0, 10.0 * 11.0, 5.0 * 6.0])


@pytest.mark.parametrize("kh,kl", [(0.0, 0.0), (10.0, 50.0)])
def test_weights_never_undercut_the_distance(kh, kl):
    rng = np.random.default_rng(0)
    distance = rng.random(50) * 10
    head = rng.integers(0, 5, size=50)
    weights = edge_weights(distance, head, rng.random(5), rng.random(5), kh, kl)
    assert np.all(weights >= distance)
    assert np.allclose(weights, distance) == (kh == 0.0 and kl == 0.0)
