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
        limit = min(corners.follow_limit("bend", float(leader)), leader - L)
        fronts = np.arange(limit, limit - 2.0, -0.05)
        gaps = np.hypot(
            *(corners.centre("bend", fronts) - corners.centre("bend", np.array([leader]))).T
        )
        assert gaps.min() >= L - 1e-6


def test_the_corner_costs_distance_only_near_it() -> None:
    corners = LaneCorners(SHAPES, L)
    # both on one leg: bumper to bumper behind where the leader stands
    assert corners.follow_limit("bend", 2.0) == 2.0 - L
    assert corners.follow_limit("bend", 7.5) == 7.5 - L


def test_no_limit_where_no_corner_is_near_the_robot() -> None:
    corners = LaneCorners(SHAPES, L)
    # a robot from 5.5 to 6.5 and beyond the corner: SUMO's following keeps it a length away
    assert corners.follow_limit("bend", 7.5, front_from=5.5, front_to=6.5) == np.inf
    # one from 0.2 to 0.6, the corner more than three lengths ahead
    assert corners.follow_limit("bend", 1.5, front_from=0.2, front_to=0.6) == np.inf
    # one from 1.0 to 1.7: the corner is near enough for the leader to be round it
    assert corners.follow_limit("bend", 2.5, front_from=1.0, front_to=1.7) == 2.5 - L
    assert corners.follow_limit("bend", 4.5) < 4.5 - L - 0.1  # leader round the corner
