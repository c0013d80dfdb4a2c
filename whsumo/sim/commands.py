"""Commands to robots in SUMO: route + movement authority, parking at a station, holding.

A robot always has exactly one pending SUMO stop, with a duration longer than any run, so it can
never reach the end of its route (SUMO would remove it): either its movement authority (a plain
stop at a lane position it may not pass) or the parkingArea of a station. Moving the authority
forward removes that stop (`replaceStop(i, "")`, which keeps the route) and adds the new one,
which must lie downstream on the current route: the route is replaced first when it changed
(`setRoute`, starting at the robot's current edge). The new stop is added with `insertStop` where
SUMO's own route to it is certainly the robot's (see `_add_authority`), else with `setStop`,
which keeps a copy of the stop for the vehicle's life. Removing a parked robot's stop lets it
leave its bay. `replaceStop` with a new place is not used because it reroutes by itself. A stop
the robot has halted at is kept among the vehicle's ended stops once it is removed (about 1 kB
each: SUMO drops an ended stop only when a new route no longer has its edge, and every route it
is given keeps the edges already driven).
A held robot gets speed 0 for one control step and is released (speed -1) after it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from whsumo.errors import SimError
from whsumo.sim.backend import api
from whsumo.sim.places import edge_of_lane

if TYPE_CHECKING:
    from whsumo.sim.session import SumoSim

LONG_STOP_S = 1.0e7  # outlasts any run: a robot waits at its authority or bay until told
PARKING_FLAGS = api.constants.STOP_PARKING_AREA | api.constants.STOP_PARKING


def drive(sim: SumoSim, robot: int, edges: Sequence[str], lane: str, pos: float) -> None:
    """Route `robot` along `edges` and move its authority to (`lane`, `pos`); see module doc."""
    vid = sim.robot_ids[robot]
    command = sim._commands[robot]
    old_route = _set_route(sim, robot, edges)
    authority = (lane, float(pos))
    if command.authority == authority and not command.station:
        return
    edge = edge_of_lane(lane)
    if edge not in command.route:
        _restore(sim, robot, None, "", old_route)
        raise SimError(f"{vid}: authority lane {lane} is not on its route {command.route}")
    previous = (command.authority, command.station)
    _remove_next_stop(vid)
    try:
        _add_authority(vid, edges, edge, float(pos), int(lane.rsplit("_", 1)[1]))
    except api.TraCIException as exc:
        _restore(sim, robot, *previous, old_route)
        raise SimError(f"{vid}: cannot set authority {lane}@{pos:g}: {exc}") from None
    if command.parked_since is not None and sim.trips is not None:
        sim.trips.depart(robot, vid, command.bay)  # it leaves the station it parked at
    command.authority = authority
    command.station = ""
    command.parked_since = None


def park_at(
    sim: SumoSim, robot: int, station: str, edges: Sequence[str] | None, service_s: float
) -> None:
    """Send `robot` into parkingArea `station`, where it stays (service, then waiting)."""
    vid = sim.robot_ids[robot]
    command = sim._commands[robot]
    old_route = _set_route(sim, robot, edges) if edges is not None else None
    if command.station == station:
        command.service_s = service_s
        return
    edge = edge_of_lane(api.parkingarea.getLaneID(station))
    if edge not in command.route:
        _restore(sim, robot, None, "", old_route)
        raise SimError(f"{vid}: station {station} (on {edge}) is not on its route {command.route}")
    previous = (command.authority, command.station)
    _remove_next_stop(vid)
    try:
        api.vehicle.setStop(vid, station, duration=LONG_STOP_S, flags=PARKING_FLAGS)
    except api.TraCIException as exc:
        _restore(sim, robot, *previous, old_route)
        raise SimError(f"{vid}: cannot park at {station}: {exc}") from None
    if command.parked_since is not None and sim.trips is not None:
        sim.trips.depart(robot, vid, command.bay)  # straight from one station to the next
    command.station = station  # `bay` follows when it has parked there (state read)
    command.authority = None
    command.service_s = service_s
    command.parked_since = None


def route_to(sim: SumoSim, robot: int, station: str) -> list[str]:
    """SUMO's routing from the robot's current edge to `station` (see `SumoSim.route_to`)."""
    vid = sim.robot_ids[robot]
    command = sim._commands[robot]
    lane = api.vehicle.getLaneID(vid)
    if lane and lane[0] == ":":
        here = api.vehicle.getRoute(vid)[api.vehicle.getRouteIndex(vid)]
    elif lane:
        here = edge_of_lane(lane)
    else:  # off-road, in (or leaving) its bay
        bay = sim.places.cells[sim.places.bay_of_station[command.bay]]
        here = edge_of_lane(bay.lane)
    target_lane = api.parkingarea.getLaneID(station)
    target = edge_of_lane(target_lane)
    pos = api.vehicle.getLanePosition(vid) if lane else bay.end
    if here == target and pos <= api.parkingarea.getEndPos(station) - 1e-3:
        return [here]
    best: list[str] = []
    starts = (
        [here]
        if here != target
        else [edge_of_lane(link[0]) for link in api.lane.getLinks(target_lane)]
    )
    for start in starts:
        edges = list(api.simulation.findRoute(start, target).edges)
        if edges and (not best or len(edges) < len(best)):
            best = edges
    if not best:
        raise SimError(f"{vid}: SUMO finds no route from {here} to station {station}")
    return best if here != target else [here, *best]


def hold(sim: SumoSim, robot: int) -> None:
    """Speed 0 for `robot` until the end of the next control step."""
    api.vehicle.setSpeed(sim.robot_ids[robot], 0.0)
    sim._held.add(robot)


def release_held(sim: SumoSim) -> None:
    """Hand every held robot back to SUMO's driving model (after its control step)."""
    for robot in sorted(sim._held):
        api.vehicle.setSpeed(sim.robot_ids[robot], -1.0)
    sim._held.clear()


def _set_route(sim: SumoSim, robot: int, edges: Sequence[str]) -> tuple[str, ...] | None:
    """Replace the robot's route by `edges` if it differs; the remaining route it had."""
    edges = tuple(edges)
    command = sim._commands[robot]
    if not edges or command.route[-len(edges) :] == edges:
        return None  # the remaining route is unchanged
    vid = sim.robot_ids[robot]
    before = tuple(api.vehicle.getRoute(vid)[api.vehicle.getRouteIndex(vid) :])
    try:
        api.vehicle.setRoute(vid, list(edges))
    except api.TraCIException as exc:
        raise SimError(f"{vid}: cannot take route {edges}: {exc}") from None
    command.route = edges
    return before


def _add_authority(vid: str, edges: Sequence[str], edge: str, pos: float, lane: int) -> None:
    """Give `vid` its authority stop at `pos` on lane `lane` of `edge`, on route `edges`.

    `setStop` also files a copy of every stop it is given in the vehicle's parameters, kept for
    the vehicle's life (about 1 kB each: several GB over a 10,080-robot run); `insertStop` does
    not, but it routes to the stop by itself, on SUMO's fastest path, and only where that path
    is `edges` for certain (the stop on the robot's own edge, or on the edge after it) is it
    used. Robots inside a junction, leaving a bay or crossing more than one junction get
    `setStop`."""
    if len(edges) <= 2 and edges[-1] == edge:
        lane_now = api.vehicle.getLaneID(vid)
        if lane_now and lane_now[0] != ":" and edge_of_lane(lane_now) == edges[0]:
            api.vehicle.insertStop(vid, 0, edge, pos, lane, LONG_STOP_S)
            return
    api.vehicle.setStop(vid, edge, pos, lane, LONG_STOP_S)


def _remove_next_stop(vid: str) -> None:
    # every robot has exactly one pending stop (module doc): no need to ask SUMO first
    try:
        api.vehicle.replaceStop(vid, 0, "")
    except api.TraCIException:
        pass  # it had none (it was lost earlier): the new stop is all it gets


def _restore(
    sim: SumoSim,
    robot: int,
    authority: tuple[str, float] | None,
    station: str,
    old_route: tuple[str, ...] | None,
) -> None:
    """Put back the route and the stop a failed command replaced: they were valid (the robot
    was before that stop), and a robot must never run off the end of its route (SUMO would
    remove it)."""
    vid = sim.robot_ids[robot]
    command = sim._commands[robot]
    if old_route:
        api.vehicle.setRoute(vid, list(old_route))
        command.route = old_route
    if station:
        api.vehicle.setStop(vid, station, duration=LONG_STOP_S, flags=PARKING_FLAGS)
    elif authority is not None:
        lane, pos = authority
        api.vehicle.setStop(vid, edge_of_lane(lane), pos, int(lane.rsplit("_", 1)[1]), LONG_STOP_S)
