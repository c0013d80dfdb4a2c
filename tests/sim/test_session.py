"""The SUMO session: start, close on every exit path, one session at a time, event counts."""

from __future__ import annotations

import pytest
from PIL import Image
from simhelp import RouteLine

from whsumo.layout import start_stations
from whsumo.sim import SimError, SumoSim, fit_picture, junction_conflicts

pytestmark = pytest.mark.sumo


def test_start_parks_the_fleet_at_its_start_stations(tiny):
    scenario, layout, export = tiny
    with SumoSim(export) as sim:
        states = sim.read_states()
    stations = start_stations(layout, scenario)
    assert states.parked.all()
    assert states.cell.tolist() == [s.cell for s in stations]
    assert list(states.junction) == [""] * len(stations)


def test_exception_inside_with_closes_and_a_new_session_starts(tiny):
    export = tiny[2]
    with pytest.raises(RuntimeError, match="boom"):
        with SumoSim(export) as sim:
            sim.step()
            raise RuntimeError("boom")
    assert not sim.is_open
    with pytest.raises(SimError):
        sim.step()
    with SumoSim(export) as again:
        events = again.step()
        assert again.read_states().parked.all()
    assert events.collisions == 0


def test_second_session_is_refused_while_one_runs(tiny):
    export = tiny[2]
    with SumoSim(export) as sim:
        with pytest.raises(SimError, match="already running"):
            SumoSim(export).start()
        sim.step()  # the first one is unharmed
    with SumoSim(export):
        pass


def test_opposing_left_turns_collide_once_in_sumo(tiny, tiny_net):
    """SUMO's own right of way does not keep two robots turning left from opposite arms apart
    (SUMO 1.28): the collision is counted once although the contact lasts several substeps."""
    export = tiny[2]
    conflicts = junction_conflicts(export / "tiny.net.xml")["j5"]
    a = conflicts.index("e33", "e8")
    b = conflicts.index("e30", "e7")
    assert conflicts.foes[a, b]

    def route(start, via, to):
        return [
            e.getID()
            for e in tiny_net.getShortestPath(tiny_net.getEdge(start), tiny_net.getEdge(via))[0]
        ] + [to]

    robots = {0: route("e5", "e33", "e8"), 3: route("e15", "e30", "e7")}
    lines = {r: RouteLine(tiny_net, edges) for r, edges in robots.items()}
    arms = {0: "e33", 3: "e30"}
    with SumoSim(export) as sim:
        for r, line in lines.items():  # both wait at the junction ...
            sim.drive(
                r,
                robots[r],
                *line.authority(
                    line.distance(arms[r] + "_0", tiny_net.getEdge(arms[r]).getLength())
                ),
            )
        for _ in range(40):
            sim.step()
        for r, line in lines.items():  # ... and are let go at once
            sim.drive(r, robots[r], *line.authority(line.length - 1))
        events = [sim.step() for _ in range(12)]
    assert sum(e.collisions for e in events) == 1
    assert [p for e in events for p in e.collision_pairs] == [("robot0", "robot3")]


def test_emergency_braking_is_read_from_sumos_log_once_per_episode(strip, tmp_path):
    log = tmp_path / "messages.log"
    lines = [  # robot1 brakes over two consecutive steps (one event), then again later
        "Warning: Vehicle 'robot1' performs emergency braking on lane 'e3_0' with decel=3.00, "
        "wished=1.50, severity=1.00, time=10.25.",
        "Warning: Vehicle 'robot1' performs emergency braking on lane 'e3_0' with decel=3.00, "
        "wished=1.50, severity=1.00, time=10.50.",
        "Warning: Vehicle 'robot2' junction collision with vehicle 'robot3', time=11.00.",
        "Warning: Vehicle 'robot1' performs emergency braking on lane 'e1_0' with decel=3.00, "
        "wished=1.50, severity=1.00, time=14.00.",
    ]
    log.write_text("\n".join(lines[:2]) + "\n")
    sim = SumoSim(strip[2])  # not started: only its log reader is exercised
    sim._log = log.open()
    assert sim._scan_log() == 1
    with log.open("a") as handle:
        handle.write("\n".join(lines[2:]) + "\n")
    assert sim._scan_log() == 1
    assert sim.totals["emergency_brakes"] == 2
    sim._log.close()


def test_sumo_seed_is_derived_from_the_scenario_seed_and_fits_sumo(strip):
    from whsumo.net.sumocfg import sumo_seed

    seeds = [sumo_seed(s) for s in (1, 2, 3795707230, 2**32 - 1)]
    assert all(0 <= s < 2**31 for s in seeds) and len(set(seeds)) == 4
    assert sumo_seed(3795707230) == sumo_seed(3795707230)
    sim = SumoSim(strip[2], seed=3795707230)
    assert sim.command_line()[sim.command_line().index("--seed") + 1] == str(seeds[2])


def test_a_gui_picture_is_cropped_or_padded_to_the_size_asked_at_its_scale(tmp_path):
    path = tmp_path / "shot.png"
    Image.new("RGB", (300, 200), "red").save(path)
    fit_picture(path, (400, 150))  # wider (padded white), lower (cropped)
    with Image.open(path) as picture:
        assert picture.size == (400, 150)
        assert picture.getpixel((10, 75)) == (255, 255, 255)
        assert picture.getpixel((200, 0)) == picture.getpixel((349, 149)) == (255, 0, 0)
