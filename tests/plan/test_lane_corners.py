"""How near robots may follow round a corner inside a lane (whsumo.plan.lane_corners)."""

from __future__ import annotations

import numpy as np

from whsumo.plan.lane_corners import LaneCorners

L = 0.8
# a lane 4 m east, then 4 m north: the corner at 4 m
SHAPES = {"bend": (8.0, ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0))), "straight": (8.0, ((0, 0), (8, 0)))}


def test_only_lanes_that_turn_are_kept() -> None:
    corners = LaneCorners(SHAPES, L)
    assert "bend" in corners and "straight" not in corners


def test_a_follower_stays_a_length_from_the_leader_round_the_corner() -> None:
    corners = LaneCorners(SHAPES, L)
    for leader in np.arange(1.0, 8.0, 0.1):
        limit = corners.follow_limit("bend", float(leader))
        assert limit <= leader - L + 1e-9
        fronts = np.arange(limit, limit - 2.0, -0.05)
        gaps = np.hypot(
            *(corners.centre("bend", fronts) - corners.centre("bend", np.array([leader]))).T
        )
        assert gaps.min() >= L - 1e-6


def test_the_corner_costs_distance_only_near_it() -> None:
    corners = LaneCorners(SHAPES, L)
    assert corners.follow_limit("bend", 2.0) == 2.0 - L  # both on the first leg
    assert corners.follow_limit("bend", 7.5) == 7.5 - L  # both on the second leg
    assert corners.follow_limit("bend", 4.5) < 4.5 - L - 0.1  # leader round the corner
