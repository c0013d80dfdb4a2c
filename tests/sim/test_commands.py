"""Commands through SUMO: authorities renewed every step, parking, holding a robot."""

from __future__ import annotations

import pytest
from simhelp import RouteLine, authority_cell, cell_route, path_edges

from whsumo.layout import start_stations
from whsumo.layout.model import CellKind
from whsumo.sim import SimError, SumoSim

pytestmark = pytest.mark.sumo


def _goal_for(layout, start):
    """A task station reached from `start` through at least one junction, 10-25 cells away."""
    for station in sorted(layout.stations_of_kind("task"), key=lambda s: s.name):
        path = cell_route(layout, start.cell, station.cell)
        junction_cells = sum(layout.kind[c] == CellKind.JUNCTION for c in path)
        if junction_cells and 10 <= len(path) <= 25:
            return station, path
    raise AssertionError("no suitable goal station")


def test_robot_drives_station_to_station_and_parks(strip):
    scenario, layout, export = strip
    robot = 2
    start = start_stations(layout, scenario)[robot]
    goal, path = _goal_for(layout, start)
    edges = path_edges(layout, path)
    events = []
    with SumoSim(export) as sim:
        index = 0
        for _ in range(3 * len(path)):
            states = sim.read_states()
            if states.parked[robot] and sim.station_of(robot) == goal.sumo_id:
                break
            cell = int(states.cell[robot])
            if cell in path:
                index = max(index, path.index(cell))
            target = authority_cell(layout, path, index, 2)
            if target == goal.access:
                sim.park_at(robot, goal.sumo_id, edges)
            else:
                sim.drive(robot, edges, *sim.places.authority_of(target))
            events.append(sim.step())
        states = sim.read_states()
    assert states.parked[robot]
    assert states.cell[robot] == goal.cell
    assert sum(e.collisions for e in events) == 0
    assert sum(e.teleports for e in events) == 0
    assert sum(e.emergency_stops for e in events) == 0
    # one cell per second, give or take leaving and entering bays
    assert len(events) <= len(path) + 4


def test_unrenewed_authority_stops_the_robot_within_a_cell(strip, strip_net):
    robot, route = 2, ["e3", "e1"]
    line = RouteLine(strip_net, route)
    with SumoSim(strip[2]) as sim:
        for _ in range(6):  # cruise with an authority 2 cells ahead, renewed every second
            states = sim.read_states()
            front = line.distance(states.lane_id(robot), states.pos[robot])
            last = line.authority(front + 2.0)
            sim.drive(robot, route, *last)
            sim.step()
        assert sim.read_states().speed[robot] == pytest.approx(1.0)
        for _ in range(4):  # the link is lost: no renewals
            sim.step()
        states = sim.read_states()
    stop = line.distance(*last)
    front = line.distance(states.lane_id(robot), states.pos[robot])
    assert states.speed[robot] == 0.0
    assert stop - 1.0 <= front <= stop + 1e-6


def test_held_robot_does_not_move_for_that_step(strip, strip_net):
    robot, route = 2, ["e3", "e1"]
    line = RouteLine(strip_net, route)
    with SumoSim(strip[2]) as sim:
        sim.drive(robot, route, *line.authority(6.0))
        for _ in range(5):
            sim.step()
        before = sim.read_states()
        assert before.stopped[robot] and not before.parked[robot]
        sim.drive(robot, route, *line.authority(9.0))  # the command it will ignore ...
        sim.hold(robot)  # ... for one control step
        sim.step()
        held = sim.read_states()
        sim.step()
        released = sim.read_states()
    assert held.pos[robot] == before.pos[robot]
    assert held.speed[robot] == 0.0
    assert released.pos[robot] > held.pos[robot] + 0.2


def test_park_reports_service_done_after_service_time(strip, strip_net):
    robot, route = 2, ["e3", "e1"]
    line = RouteLine(strip_net, route)
    with SumoSim(strip[2]) as sim:
        station = "robot_0002"  # the bay on e3 ending at 10 m
        sim.park_at(robot, station, route, service_s=2.0)
        seen = []
        for _ in range(12):
            sim.step()
            states = sim.read_states()
            seen.append(
                (
                    bool(states.parked[robot]),
                    bool(states.service_done[robot]),
                    float(states.parked_s[robot]),
                )
            )
        bay = sim.places.bay_of_station[station]
        assert states.cell[robot] == bay
        assert line.distance(states.lane_id(robot), states.pos[robot]) == pytest.approx(10.0)
    parked_at = next(k for k, (parked, _, _) in enumerate(seen) if parked)
    assert all(parked for parked, _, _ in seen[parked_at:])  # it stays, waiting
    assert all(done == (parked_s >= 2.0) for _, done, parked_s in seen)
    parked_for = [parked_s for _, _, parked_s in seen[parked_at:]]
    assert 0.0 < parked_for[0] <= 1.0  # counted from SUMO's arrival, within the first step
    assert parked_for == pytest.approx([parked_for[0] + k for k in range(len(parked_for))])


def test_authority_inside_braking_distance_is_refused_and_the_old_one_kept(strip):
    robot, route = 2, ["e3", "e1"]
    with SumoSim(strip[2]) as sim:
        sim.drive(robot, route, "e3_0", 11.0)
        for _ in range(4):
            sim.step()
        states = sim.read_states()
        assert states.speed[robot] == pytest.approx(1.0)
        with pytest.raises(SimError, match="too close to brake"):
            sim.drive(robot, route, "e3_0", float(states.pos[robot]) + 0.1)
        with pytest.raises(SimError, match="not downstream"):
            sim.drive(robot, route, "e3_0", float(states.pos[robot]) - 1.0)
        for _ in range(6):
            sim.step()
        states = sim.read_states()
    assert states.stopped[robot]
    assert states.pos[robot] == pytest.approx(11.0)


def test_a_moving_authority_is_the_robots_one_stop_on_the_route_it_was_given(strip, strip_net):
    """Authorities moved on the robot's edge and onto the next one (where SUMO routes to the
    stop by itself), while cruising and after the robot halted at one: after every move the
    robot has the route it was given, from its edge on, and one stop, at the new authority."""
    from whsumo.sim.backend import api

    robot, route = 2, ["e3", "e1"]
    line = RouteLine(strip_net, route)
    with SumoSim(strip[2]) as sim:
        vid = sim.robot_ids[robot]

        def move_authority(ahead_m: float) -> str:
            states = sim.read_states()
            lane = states.lane_id(robot)
            authority = line.authority(line.distance(lane, states.pos[robot]) + ahead_m)
            inside = lane[0] == ":"  # inside a junction: its route cannot change
            edges = list(sim.route(robot)) if inside else route[route.index(lane[:-2]) :]
            sim.drive(robot, edges, *authority)
            assert [(s.lane, round(s.endPos, 6)) for s in api.vehicle.getStops(vid)] == [authority]
            assert sim.route(robot) == tuple(edges)
            return authority[0]

        lanes = []
        for _ in range(12):  # cruising: the authority 2 m ahead, renewed every second
            lanes.append(move_authority(2.0))
            sim.step()
        for _ in range(4):  # no renewal: it halts at its stop
            sim.step()
        halted = sim.read_states()
        lanes.append(move_authority(3.0))  # the stop it halted at ends; the new one is ahead
        for _ in range(5):
            sim.step()
        states = sim.read_states()
    assert "e3_0" in lanes and "e1_0" in lanes
    assert halted.stopped[robot] and states.stopped[robot]
    assert line.distance(states.lane_id(robot), states.pos[robot]) == pytest.approx(
        line.distance(halted.lane_id(robot), halted.pos[robot]) + 3.0
    )
    assert sim.totals["collisions"] == 0 and sim.totals["teleports"] == 0
