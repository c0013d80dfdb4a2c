"""The bulk state read: every robot's place and motion, in numpy arrays, once per control step.

Four libsumo getters per robot (lane, lane position, speed, stop state; ~0.7 us each in-process,
cheaper than subscriptions here), a fifth (x, y) only for robots inside a junction; none for a
robot that has parked and has not been commanded since (`SumoSim._settled`: at saturation about
half the fleet waits in its stations), whose last reading still holds. Each robot
also gets a planner cell: a parked robot its bay, a robot on a lane the cell under its front
(a front exactly on a cell boundary counts to the cell behind), a robot inside a junction the
junction cell nearest its front. Each robot's centre (x, y in metres) and heading come from the
lane geometry read once at start (front position along the lane, half a body back), from
SUMO's own position and angle only inside a junction, and from its bay for a parked robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from whsumo.errors import SimError
from whsumo.sim.backend import api
from whsumo.sim.places import junction_of_internal_lane

if TYPE_CHECKING:
    from whsumo.sim.session import SumoSim

_STOPPED = 1
_PARKING = 2


@dataclass(frozen=True)
class RobotStates:
    """One snapshot of the fleet, arrays indexed by robot number.

    `lane` indexes `lanes` (internal junction lanes included); `pos` is the front's lane
    position (m), `speed` m/s; `parked` is true inside a station's parkingArea, `stopped` for any
    SUMO stop (authority reached, or parked); `cell` the planner cell (see module doc);
    `junction` names the junction a robot is inside ("" elsewhere); `parked_s` how long it has
    been parked (-1 when not), `service_done` whether that reached its park command's service;
    `on_road` is false for a robot off the lane (parked, or leaving its bay and waiting for a
    gap: its `lane` and `pos` are then its bay's access lane and end).
    """

    time: float
    lanes: tuple[str, ...]
    lane: np.ndarray
    pos: np.ndarray
    speed: np.ndarray
    parked: np.ndarray
    stopped: np.ndarray
    cell: np.ndarray
    junction: tuple[str, ...]
    parked_s: np.ndarray
    service_done: np.ndarray
    on_road: np.ndarray
    xy: np.ndarray  # (n, 2) the robot's centre in floor metres
    heading: np.ndarray  # radians, counter-clockwise from +x

    def lane_id(self, robot: int) -> str:
        """The SUMO lane id `robot` is on."""
        return self.lanes[int(self.lane[robot])]


def read_states(sim: SumoSim) -> RobotStates:
    """Read every robot's state from the running SUMO session `sim`."""
    now = api.simulation.getTime()
    n = len(sim.robot_ids)
    lanes = np.empty(n, dtype=np.int32)
    pos = np.empty(n)
    speed = np.empty(n)
    stop_state = np.empty(n, dtype=np.int32)
    cell = np.empty(n, dtype=np.int32)
    parked_s = np.full(n, -1.0)
    junction = [""] * n
    on_road = np.ones(n, dtype=bool)
    inside: dict[int, tuple[float, float, float]] = {}  # robots inside a junction: x, y, angle
    try:
        _read_all(
            sim, now, lanes, pos, speed, stop_state, cell, parked_s, junction, on_road, inside
        )
    except api.TraCIException as exc:
        raise SimError(
            f"reading the fleet failed: {exc} (a robot that reaches the end of its "
            "route without a stop leaves SUMO)"
        ) from None
    service = np.array([c.service_s for c in sim._commands])
    parked = (stop_state & _PARKING) != 0
    xy, heading = _centres(sim, lanes, pos, on_road, cell, inside)
    states = RobotStates(
        time=now,
        lanes=sim.lanes,
        lane=lanes,
        pos=pos,
        speed=speed,
        parked=parked,
        stopped=(stop_state & _STOPPED) != 0,
        cell=cell,
        junction=tuple(junction),
        parked_s=parked_s,
        service_done=parked & (parked_s >= service - 1e-9),
        on_road=on_road,
        xy=xy,
        heading=heading,
    )
    sim._last_states, sim._last_stop = states, stop_state
    return states


def _centres(
    sim: SumoSim,
    lanes: np.ndarray,
    pos: np.ndarray,
    on_road: np.ndarray,
    cell: np.ndarray,
    inside: dict[int, tuple[float, float, float]],
) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's centre and heading (module doc), vectorised over the fleet."""
    geometry = sim.lane_geometry
    assert geometry is not None, "the lanes are read when the session starts"
    start, direction = geometry.start[lanes], geometry.direction[lanes]
    back = np.maximum(pos - 0.5 * sim.places.robot_length, 0.0)
    xy = start + direction * back[:, None]
    heading = np.arctan2(direction[:, 1], direction[:, 0])
    parked = ~on_road
    if parked.any():
        xy[parked] = sim.places.cell_centres[cell[parked]]
    for robot, (x, y, angle) in inside.items():
        theta = np.radians(90.0 - angle)  # SUMO: degrees clockwise from north
        half = 0.5 * sim.places.robot_length
        xy[robot] = (x - half * np.cos(theta), y - half * np.sin(theta))
        heading[robot] = theta
    return xy, heading


def _read_all(
    sim: SumoSim,
    now: float,
    lanes,
    pos,
    speed,
    stop_state,
    cell,
    parked_s,
    junction,
    on_road,
    inside,
) -> None:
    """The per-robot loop of `read_states`, filling its arrays in place."""
    vehicle = api.vehicle
    get_lane, get_pos = vehicle.getLaneID, vehicle.getLanePosition
    get_speed, get_stop = vehicle.getSpeed, vehicle.getStopState
    places, lane_index = sim.places, sim.lane_index
    settled = sim._settled
    # a robot is settled only after a read that found it parked: the last read is there then
    last = cast(RobotStates, sim._last_states)
    last_stop = cast(np.ndarray, sim._last_stop)
    for i, vid in enumerate(sim.robot_ids):
        if i in settled:  # parked and not commanded since: nothing about it has changed
            lanes[i], pos[i], speed[i] = last.lane[i], last.pos[i], 0.0
            stop_state[i], cell[i], on_road[i] = last_stop[i], last.cell[i], False
            since = sim._commands[i].parked_since
            assert since is not None, "a settled robot parked at a known time"
            parked_s[i] = now - since
            continue
        lane = get_lane(vid)
        front = get_pos(vid)
        state = get_stop(vid)
        pos[i] = front
        speed[i] = get_speed(vid)
        stop_state[i] = state
        if not lane:
            # Off-road: parked, or told to leave and waiting for a gap to re-enter its lane.
            command = sim._commands[i]
            if state & _PARKING and command.station:
                command.bay = command.station  # parked where it was sent
            cell[i] = bay = places.bay_of_station[command.bay]
            lanes[i] = lane_index[places.cells[bay].lane]
            pos[i] = places.cells[bay].end  # SUMO's position of a leaving robot is invalid
            speed[i] = 0.0
            on_road[i] = False
            if state & _PARKING:
                if command.parked_since is None:
                    command.parked_since = vehicle.getStops(vid, 1)[0].arrival
                    if sim.trips is not None:
                        sim.trips.arrive(i, vid, command.station, command.parked_since)
                parked_s[i] = now - command.parked_since
                settled.add(i)
            continue
        lanes[i] = lane_index[lane]
        if lane[0] == ":":
            junction[i] = junction_of_internal_lane(lane)
            x, y = vehicle.getPosition(vid)
            inside[i] = (x, y, vehicle.getAngle(vid))
            cell[i] = places.junctions[junction[i]].nearest(x, y)
        else:
            cell[i] = places.lane_cell(lane, front)
