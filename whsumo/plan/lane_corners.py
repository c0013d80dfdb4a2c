"""How near a robot may follow another round a corner inside one lane, from the lane's shape.

SUMO keeps a follower's front its minimum gap behind the leader's rear, measured along the
lane. On a straight lane that keeps their centres a length apart; where a lane turns a corner
between junctions (a one-way map floor's lane round a block) the chord between the two centres
is shorter than the arc, and two robots following each other round it come nearer than a
length (0.60-0.79 m for 0.8 m robots): the independent collision monitor counts a contact.
`LaneCorners` keeps the lanes whose shape turns and answers, for a leader's front on such a
lane, the farthest front a follower on it may reach: bumper to bumper along the lane, less what
the corner takes, so that the two centres (the middle of the chord from rear to front, as SUMO
places a body) stay at least a length apart; where the corner takes nothing, SUMO's following
alone keeps them apart and there is no limit. Lanes that do not turn are not kept: there the
arc is the chord and nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

SAMPLE_M = 0.05  # the spacing of the follower fronts tried, backwards from bumper to bumper
TURN_SINE = 1e-3  # a vertex whose segments turn by more than this (sine of the angle) is a corner
_BACK_OFF_M = 3.0  # how far behind bumper to bumper the follower fronts tried reach (in lengths)
_EXTEND_M = 50.0  # a lane's first and last segments extended, for bodies sticking out of it


class LaneCorners:
    """The lanes of `shapes` (lane -> (its length in SUMO positions, its shape points)) that
    turn, and how near a robot of `length_m` may follow on them (see module doc)."""

    def __init__(
        self, shapes: Mapping[str, tuple[float, Sequence[tuple[float, float]]]], length_m: float
    ) -> None:
        self.length_m = length_m
        self._paths: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
        self._corners: dict[str, np.ndarray] = {}  # lane -> its corners' SUMO positions
        for lane in sorted(shapes):
            length, points = shapes[lane]
            xy = _distinct(np.asarray(points, dtype=float).reshape(-1, 2))
            corners = _corners(xy)
            if length > 0 and len(corners):
                self._paths[lane] = path = _extended(xy, length)
                self._corners[lane] = corners / path[2]

    def __contains__(self, lane: str) -> bool:
        return lane in self._paths

    def centre(self, lane: str, fronts: np.ndarray) -> np.ndarray:
        """The centres of robots whose fronts are at `fronts` (SUMO positions) on `lane`."""
        along, xy, scale = self._paths[lane]
        front = _at(along, xy, fronts * scale)
        rear = _at(along, xy, (fronts - self.length_m) * scale)
        return (front + rear) / 2.0

    def follow_limit(
        self,
        lane: str,
        leader_front: float,
        front_from: float = -math.inf,
        front_to: float = math.inf,
    ) -> float:
        """The farthest front (SUMO position) a robot on `lane`, its front now at `front_from`
        and asked to drive to `front_to`, may reach behind a leader whose front is at
        `leader_front` (where it stands now: it only moves on).

        Infinity when no corner of the lane lies between a length behind the robot and
        `_BACK_OFF_M` lengths beyond `front_to`: on a straight lane SUMO's following keeps
        the two a length apart, whatever the leader does. Otherwise bumper to bumper behind
        where the leader stands, less what the corner takes: every front from there back
        keeps the robot's centre at least a length from the leader's."""
        reach = _BACK_OFF_M * self.length_m
        corners = self._corners[lane]
        if not np.any((corners >= front_from - self.length_m) & (corners <= front_to + reach)):
            return math.inf
        nearest = leader_front - self.length_m
        fronts = nearest - np.arange(0.0, reach, SAMPLE_M)
        ahead = self.centre(lane, np.array([leader_front]))
        gaps = np.hypot(*(self.centre(lane, fronts) - ahead).T)
        near = np.flatnonzero(gaps < self.length_m - 1e-6)
        if not len(near):
            return nearest
        last = int(near[-1]) + 1
        return float(fronts[last]) if last < len(fronts) else float(fronts[-1]) - SAMPLE_M


def _distinct(xy: np.ndarray) -> np.ndarray:
    """The points of polyline `xy` without repeats of the one before."""
    if len(xy) < 2:
        return xy
    return xy[np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])]


def _corners(xy: np.ndarray) -> np.ndarray:
    """The arc lengths (metres from its start) of the vertices where polyline `xy` turns."""
    if len(xy) < 3:
        return np.zeros(0)
    d = np.diff(xy, axis=0)
    norms = np.hypot(d[:, 0], d[:, 1])
    d = d / norms[:, None]
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = (d[:-1] * d[1:]).sum(axis=1)
    along = np.cumsum(norms)[:-1]  # the inner vertices
    return along[(np.abs(cross) > TURN_SINE) | (dot < 0)]


def _extended(xy: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Arc lengths and points of `xy` with its end segments extended by `_EXTEND_M` (arc 0 at
    the lane's start), and the factor from SUMO positions to metres of the shape."""
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    head = xy[0] - _EXTEND_M * _unit(xy[1] - xy[0])
    tail = xy[-1] + _EXTEND_M * _unit(xy[-1] - xy[-2])
    points = np.vstack([head, xy, tail])
    arcs = np.concatenate([[-_EXTEND_M], along, [along[-1] + _EXTEND_M]])
    return arcs, points, float(along[-1]) / length


def _unit(v: np.ndarray) -> np.ndarray:
    return v / float(np.hypot(*v))


def _at(along: np.ndarray, xy: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths `s` along the polyline (`along` its vertices' arc lengths)."""
    return np.column_stack([np.interp(s, along, xy[:, 0]), np.interp(s, along, xy[:, 1])])
