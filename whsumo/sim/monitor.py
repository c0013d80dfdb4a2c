"""The independent collision monitor: robots closer than their length, seen from positions.

SUMO's own collision check compares vehicles that follow each other on one lane or cross at a
junction; two robots that meet head-on on opposite edges, or in the interiors of two junction
links SUMO does not see as foes, are not reported. This monitor asks nothing of SUMO's models:
after every SUMO step it reads each robot's centre (front bumper minus half a length along its
heading; a robot on no lane stands in its bay, at the bay's centre) and counts a contact for
every pair of robots whose centres are closer than a robot's length, on any lanes, in bays or
inside junctions. A contact is counted once when it begins,
as SUMO counts its collisions: a pair that stays too close over several steps is one contact.

The pairs are found with a k-d tree (scipy), so a sample of 10,000 robots costs a few
milliseconds rather than the 50 million distances of a full comparison.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Container, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from whsumo.sim.backend import api

# A pair is in contact when its centres are nearer than this share of the robot's length: the
# small margin keeps two robots that touch exactly (bumper to bumper, standing) out of the count.
CONTACT_SHARE = 1.0 - 1e-6
_NO_POSITION = -1e9  # SUMO's INVALID_DOUBLE_VALUE is -2**30


@dataclass
class ContactCount:
    """Contacts found so far, and the pairs in contact at the last sample."""

    contacts: int = 0
    samples: int = 0
    touching: frozenset[tuple[int, int]] = frozenset()
    first: list[tuple[float, int, int, float]] = field(default_factory=list)  # time, a, b, m


def close_pairs(centres: np.ndarray, distance: float) -> set[tuple[int, int]]:
    """Index pairs (i < j) of the rows of `centres` (n x 2, metres) nearer than `distance`."""
    if len(centres) < 2:
        return set()
    pairs = cKDTree(centres).query_pairs(distance * CONTACT_SHARE, output_type="ndarray")
    return {(int(a), int(b)) for a, b in pairs}


def robot_centres(robot_ids: Sequence[str], length_m: float) -> np.ndarray:
    """The centres of `robot_ids` from SUMO (the front bumper less half a length along the
    heading); NaN for a robot on no lane (parked in its bay or waiting there to re-enter the
    lane: SUMO's place for a parked vehicle is where its parkingArea draws it, one side of the
    lane whichever side the bay is on, or none at all)."""
    vehicle = api.vehicle
    get_lane, get_position, get_angle = vehicle.getLaneID, vehicle.getPosition, vehicle.getAngle
    centres = np.full((len(robot_ids), 2), np.nan)
    half = 0.5 * length_m
    for i, vid in enumerate(robot_ids):
        if get_lane(vid):
            x, y = get_position(vid)
            theta = math.radians(get_angle(vid))  # SUMO: clockwise from north
            if x > _NO_POSITION:
                centres[i] = (x - half * math.sin(theta), y - half * math.cos(theta))
    return centres


class CollisionMonitor:
    """Counts contacts between robots from their positions, one sample per SUMO step."""

    def __init__(
        self,
        robot_ids: Sequence[str],
        length_m: float,
        keep_first: int = 10,
        in_bay: Callable[[int], tuple[float, float]] | None = None,
    ) -> None:
        self.robot_ids = tuple(robot_ids)
        self.length_m = length_m
        self.keep_first = keep_first
        # where robot i stands when it is on no lane (its bay's centre); None: nowhere
        self.in_bay = in_bay
        self.count = ContactCount()
        self.centres = np.full((len(self.robot_ids), 2), np.nan)
        self._read_all = True

    def sample(self, time: float, still: Container[int] = ()) -> int:
        """Read the fleet and count the contacts that began since the last sample. Robots in
        `still` (parked and not commanded since their last sample) keep their last centres."""
        if self._read_all:
            moving = list(range(len(self.robot_ids)))
            self._read_all = False
        else:
            moving = [i for i in range(len(self.robot_ids)) if i not in still]
        if moving:
            ids = [self.robot_ids[i] for i in moving]
            centres = robot_centres(ids, self.length_m)
            if self.in_bay is not None:
                for row in np.flatnonzero(np.isnan(centres[:, 0])).tolist():
                    centres[row] = self.in_bay(moving[row])
            self.centres[moving] = centres
        return self.take(time, self.centres)

    def take(self, time: float, centres: np.ndarray) -> int:
        """Count the contacts of one sample of the fleet's centres (n x 2 metres, NaN: none)."""
        count = self.count
        known = np.flatnonzero(~np.isnan(centres).any(axis=1))
        touching = frozenset(
            (int(known[a]), int(known[b])) for a, b in close_pairs(centres[known], self.length_m)
        )
        began = sorted(touching - count.touching)
        for a, b in began[: max(0, self.keep_first - len(count.first))]:
            gap = float(np.hypot(*(centres[a] - centres[b])))
            count.first.append((time, a, b, round(gap, 3)))
        count.contacts += len(began)
        count.samples += 1
        count.touching = touching
        return len(began)
