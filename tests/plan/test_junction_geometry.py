"""Body-based junction foes and stop-line clearances on a hand-made junction of the paper's
shape (2 x 2 cells of 1 m, lanes on the cells' centre lines, SUMO's internal lane shapes), with
answers known from the geometry."""

from __future__ import annotations

import numpy as np

from whsumo.plan.junction_geometry import Crossing, junction_bodies

WEST_IN = ((-12.0, 0.5), (0.0, 0.5))  # enters the bottom-left cell heading east
NORTH_IN = ((0.5, 14.0), (0.5, 2.0))  # enters the top-left cell heading south
SOUTH_IN = ((1.5, -12.0), (1.5, 0.0))  # enters the bottom-right cell heading north
CROSSINGS = {
    # the left column, north to south
    "straight south": Crossing(((0.5, 2.0), (0.5, 0.0)), NORTH_IN, ((0.5, 0.0), (0.5, -12.0)), "n"),
    # the right column, south to north: a metre from the one above
    "straight north": Crossing(((1.5, 0.0), (1.5, 2.0)), SOUTH_IN, ((1.5, 2.0), (1.5, 14.0)), "s"),
    # from the west, round through the left column and back west
    "turn round": Crossing(
        ((0.0, 0.5), (0.375, 0.75), (0.5, 1.0), (0.375, 1.25), (0.0, 1.5)),
        WEST_IN,
        ((0.0, 1.5), (-12.0, 1.5)),
        "w",
    ),
    "right turn": Crossing(
        ((0.0, 0.5), (0.219, 0.469), (0.375, 0.375), (0.469, 0.219), (0.5, 0.0)),
        WEST_IN,
        ((0.5, 0.0), (0.5, -12.0)),
        "w",
    ),
    "straight east": Crossing(((0.0, 0.5), (2.0, 0.5)), WEST_IN, ((2.0, 0.5), (14.0, 0.5)), "w"),
}
NAMES = list(CROSSINGS)


def _bodies(shift=(0.0, 0.0)):
    def moved(points):
        return tuple((x + shift[0], y + shift[1]) for x, y in points)

    crossings = [
        Crossing(moved(c.shape), moved(c.from_shape), moved(c.to_shape), c.from_lane)
        for c in CROSSINGS.values()
    ]
    return junction_bodies(crossings, 0.8)


def _foe(bodies, a: str, b: str) -> bool:
    return bool(bodies.foes[NAMES.index(a), NAMES.index(b)])


def test_a_robot_turning_round_sweeps_the_column_a_straight_robot_drives():
    bodies = _bodies()
    # their centre lines only touch (SUMO's foe matrix of the paper's floor misses them)
    assert _foe(bodies, "turn round", "straight south")
    assert _foe(bodies, "straight south", "straight east")  # crossing straights
    assert not _foe(bodies, "straight south", "straight north")  # a metre apart
    assert np.array_equal(bodies.foes, bodies.foes.T)


def test_following_through_a_tight_turn_is_one_robot_at_a_time_but_not_on_a_straight():
    bodies = _bodies()
    assert _foe(bodies, "turn round", "turn round")
    assert _foe(bodies, "right turn", "right turn")
    assert not _foe(bodies, "straight east", "straight east")
    assert not _foe(bodies, "straight south", "straight south")


def test_a_robot_behind_a_turning_one_waits_short_of_the_stop_line():
    bodies = _bodies()
    clearance = dict(zip(NAMES, bodies.clearance, strict=True))
    assert 0.2 <= clearance["right turn"]["w"] <= 0.6
    assert 0.2 <= clearance["turn round"]["w"] <= 0.6
    # behind a straight one SUMO's gap is enough; nobody waits for a robot on another lane here
    assert clearance["straight east"] == {} and clearance["straight south"] == {}
    assert all(set(c) <= {CROSSINGS[n].from_lane} for n, c in clearance.items())


def test_the_same_junction_elsewhere_has_the_same_answers():
    here, there = _bodies(), _bodies((137.0, -52.5))
    assert np.array_equal(here.foes, there.foes) and here.clearance == there.clearance
