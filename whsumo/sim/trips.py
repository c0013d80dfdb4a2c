"""Robot trips as SUMO measured them: from leaving one station to parking at the next.

Robots never arrive in SUMO here (they live for the whole run, parked between tasks), so SUMO's
tripinfo would hold one unfinished record per robot. A trip (a leg of a task, or a robot's way
back to a robot station) begins when a parked robot is told to drive and ends when it has
parked in its next station. What SUMO measured over it is read at both ends: the odometer
(`getDistance`) and the tripinfo device's waiting-time counters (time at or below 0.1 m/s that
is not a stop, and how often it began), so the difference is the trip's. A handful of getters
per trip: nothing per step.
"""

from __future__ import annotations

from dataclasses import dataclass

from whsumo.sim.backend import api

# The tripinfo device's running counters (`--device.tripinfo.probability 1`).
_WAITING_TIME = "device.tripinfo.waitingTime"
_WAITING_COUNT = "device.tripinfo.waitingCount"


@dataclass(frozen=True)
class Trip:
    """One trip of one robot; `arrival` is -1 for a trip the run ended during (as in SUMO's
    tripinfo with write-unfinished), its lane and station then empty."""

    robot: int
    depart: float
    origin: str  # the parkingArea it left
    depart_lane: str
    depart_pos: float
    arrival: float
    destination: str  # the parkingArea it parked in
    arrival_lane: str
    arrival_pos: float
    duration: float  # seconds, to the arrival or to the end of the run
    route_length: float  # metres driven
    waiting_time: float  # seconds at or below 0.1 m/s, not at a stop
    waiting_count: int


@dataclass
class _Open:
    depart: float
    origin: str
    lane: str
    pos: float
    distance: float
    waiting_time: float
    waiting_count: int


class TripLog:
    """The trips of a running session (`SumoSim(trips=True)`), in the order they ended."""

    def __init__(self) -> None:
        self.trips: list[Trip] = []
        self._open: dict[int, _Open] = {}

    def depart(self, robot: int, vid: str, origin: str) -> None:
        """`robot` (vehicle `vid`), parked at `origin`, has just been told to drive."""
        lane = api.parkingarea.getLaneID(origin)
        self._open[robot] = _Open(
            api.simulation.getTime(),
            origin,
            lane,
            api.parkingarea.getEndPos(origin),
            api.vehicle.getDistance(vid),
            *_waiting(vid),
        )

    def arrive(self, robot: int, vid: str, station: str, when: float) -> None:
        """`robot` parked in `station` at SUMO time `when`."""
        trip = self._open.pop(robot, None)
        if trip is not None:
            self.trips.append(
                self._closed(
                    robot,
                    vid,
                    trip,
                    when,
                    station,
                    api.parkingarea.getLaneID(station),
                    api.parkingarea.getEndPos(station),
                )
            )

    def finish(self, robot_ids: tuple[str, ...]) -> None:
        """The run is over: the trips still on their way end unfinished (SUMO still open)."""
        for robot in sorted(self._open):
            trip = self._open.pop(robot)
            self.trips.append(self._closed(robot, robot_ids[robot], trip, -1.0, "", "", -1.0))

    def _closed(
        self, robot: int, vid: str, trip: _Open, when: float, station: str, lane: str, pos: float
    ) -> Trip:
        waiting_time, waiting_count = _waiting(vid)
        end = when if when >= 0 else api.simulation.getTime()
        return Trip(
            robot=robot,
            depart=trip.depart,
            origin=trip.origin,
            depart_lane=trip.lane,
            depart_pos=trip.pos,
            arrival=when,
            destination=station,
            arrival_lane=lane,
            arrival_pos=pos,
            duration=end - trip.depart,
            route_length=api.vehicle.getDistance(vid) - trip.distance,
            waiting_time=waiting_time - trip.waiting_time,
            waiting_count=waiting_count - trip.waiting_count,
        )


def _waiting(vid: str) -> tuple[float, int]:
    """The tripinfo device's waiting time (s) and count so far."""
    return (
        float(api.vehicle.getParameter(vid, _WAITING_TIME)),
        int(api.vehicle.getParameter(vid, _WAITING_COUNT)),
    )
