"""The two-way SUMO world keeps robots at speed where the plans let them: a robot told free cells
ahead drives through them without braking, a robot behind another follows it out of its cell,
a follower behind a delayed leader waits behind it, and the field's planner finishes every task
of a small floor; the independent monitor, sampled every SUMO step, sees no contact."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from cosimhelp import scripted_faults

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "net"))

from test_sumo_twoway import Watch  # noqa: E402
from twowayhelp import (  # noqa: E402
    SMALL_ROWS,
    SMALL_STATIONS,
    cell_of,
    two_way_layout,
    two_way_scenario,
)

from whsumo.api import simulation  # noqa: E402
from whsumo.engine.sumo_twoway import TwoWaySumoWorld, braking_distance  # noqa: E402
from whsumo.layout import start_stations  # noqa: E402
from whsumo.net import export_scenario  # noqa: E402
from whsumo.plan.contract import Commands  # noqa: E402
from whsumo.sim.twoway import TwoWaySim  # noqa: E402

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

CORRIDOR = 12


def test_braking_distance_is_sumos_euler_sum():
    # 1 m/s braking at 1.5 m/s^2 in 0.25 s steps: 0.625 then 0.25 m/s, then standing
    assert braking_distance(1.0, 1.5, 0.25) == pytest.approx(0.25 * (0.625 + 0.25))
    assert braking_distance(0.0, 1.5, 0.25) == 0.0
    assert braking_distance(0.3, 1.5, 0.25) == 0.0  # it stands after one step


def corridor(tmp_path, robots: int, watch: bool = True):
    """A straight corridor of CORRIDOR cells, robots at its west end (the last in front)."""
    rows = ("." * CORRIDOR,)
    stations = {(0, c): "robot" for c in range(robots)}
    layout = two_way_layout(rows, stations=stations)
    scenario = two_way_scenario(robots, faults=False)
    export = export_scenario(scenario, tmp_path / "out", layout=layout)
    cells = [cell_of(layout, 0, c) for c in range(CORRIDOR)]
    return layout, scenario, export, cells


def run_corridor(tmp_path, monkeypatch, robots, ahead, steps, delays=None):
    """Every robot told its next `ahead` cells east each step; returns per step each robot's
    corridor index and speed, the watch and the world."""
    layout, scenario, export, cells = corridor(tmp_path, robots)
    starts = [s.cell for s in start_stations(layout, scenario)]
    with TwoWaySim(export.directory) as sim:
        faults, _, scripted = scripted_faults(robots)
        scripted.delays.update(delays or {})
        world = TwoWaySumoWorld(scenario, layout, starts, sim, faults)
        watch = Watch(sim, scenario.robot.length_m)
        watch.every_sumo_step(monkeypatch)
        where, speeds = [], []
        for _ in range(steps):
            now = world.observe().cells
            plans = {}
            for robot in range(robots):
                i = cells.index(now[robot])
                plans[robot] = (cells[i:] + [cells[-1]] * ahead)[: ahead + 1]
            outcome = world.apply(Commands(plans=plans))
            where.append([cells.index(c) for c in outcome.cells])
            speeds.append(world.states.speed.tolist())
        monkeypatch.undo()
        return np.array(where), np.array(speeds), watch, world


@pytest.mark.parametrize("ahead", [1, 3])
def test_a_robot_told_free_cells_ahead_covers_them_without_stopping(tmp_path, monkeypatch, ahead):
    # From standing, SUMO's Euler steps at 1 m/s^2 bring it 0.625 m in the first step (its
    # centre in the next cell), then 1 m per step at its 1 m/s: one cell per step, never braking
    where, speeds, watch, world = run_corridor(tmp_path, monkeypatch, 1, ahead, CORRIDOR)
    last = CORRIDOR - 1
    arrived = int(np.argmax(where[:, 0] == last)) + 1
    assert arrived == last  # one cell per control step, the first step included
    assert where[:last, 0].tolist() == list(range(1, last + 1))
    assert (speeds[1 : last - 1, 0] == 1.0).all()  # full speed between the first and last cell
    assert world.safety()["planner_errors"] == 0


def test_a_follower_keeps_one_cell_behind_its_leader_at_full_speed(tmp_path, monkeypatch):
    # robot 1 in front, robot 0 one cell behind it: the follower is granted the leader's cell
    # as the leader is granted the next, and SUMO's car-following keeps it behind the rear
    where, speeds, watch, world = run_corridor(tmp_path, monkeypatch, 2, 1, 8)
    assert (where[:, 1] - where[:, 0] == 1).all()  # one cell apart at every step
    assert where[-1, 0] == 8  # and the follower covered a cell per step
    assert (speeds[2:6] == 1.0).all()
    assert watch.monitor.count.contacts == 0
    assert watch.closest >= 0.8
    assert world.safety()["collisions"] == 0


def test_a_follower_behind_a_delayed_leader_waits_behind_it(tmp_path, monkeypatch):
    # the leader is held for two steps while both drive at full speed, one cell apart
    where, speeds, watch, world = run_corridor(
        tmp_path, monkeypatch, 2, 1, 9, delays={4: [1], 5: [1]}
    )
    assert speeds[4, 1] == 0.0  # the leader stood at the end of its second delayed step
    assert speeds[4, 0] == 0.0  # and so did the follower behind it
    assert (where[:, 1] > where[:, 0]).all()  # never beside or past it
    assert where[-1, 1] > where[4, 1]  # both drove on after the delay
    assert where[-1, 0] > where[4, 0]
    assert watch.monitor.count.contacts == 0
    assert watch.closest >= 0.8
    assert world.safety()["collisions"] == 0
    assert world.safety()["planner_errors"] == 0


def test_the_fields_planner_finishes_every_task_of_a_small_floor(monkeypatch):
    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    scenario = two_way_scenario(3, tasks=6, faults=False, max_steps=400)
    with simulation(scenario, "sumo", layout=layout, planner="pibt-guided") as run:
        watch = Watch(run.world.sim, scenario.robot.length_m)
        watch.every_sumo_step(monkeypatch)
        outcome = run.loop.run()
        monkeypatch.undo()
        assert outcome == "finished"
        assert run.recorder.steps[-1].tasks_finished == 6
        safety = run.world.safety()
    assert watch.monitor.count.contacts == 0
    assert safety["collisions"] == 0 and safety["sumo_collisions"] == 0
    assert safety["planner_errors"] == 0


def run_scripted(tmp_path, monkeypatch, rows, stations, script, steps, decel=None, delays=None):
    """Robots (one per station, in order) told `script(step, cells)` -> plans each step;
    returns per step each robot's cell and offset, the watch and the world."""
    layout = two_way_layout(rows, stations=stations)
    scenario = two_way_scenario(len(stations), faults=False)
    if decel is not None:
        scenario = scenario.with_overrides(robot={"decel": decel})
    export = export_scenario(scenario, tmp_path / "out", layout=layout)
    starts = [s.cell for s in start_stations(layout, scenario)]
    with TwoWaySim(export.directory) as sim:
        faults, _, scripted = scripted_faults(len(stations))
        scripted.delays.update(delays or {})
        world = TwoWaySumoWorld(scenario, layout, starts, sim, faults)
        watch = Watch(sim, scenario.robot.length_m)
        watch.every_sumo_step(monkeypatch)
        where, offsets = [], []
        for step in range(1, steps + 1):
            now = world.observe().cells
            outcome = world.apply(Commands(plans=script(step, now, layout)))
            where.append(list(outcome.cells))
            offsets.append(world.states.offset.round(3).tolist())
        monkeypatch.undo()
        return where, offsets, watch, world


def test_a_follower_turns_only_once_a_braked_leaders_rear_is_clear(tmp_path, monkeypatch):
    # Robot 1 leads east from column 2, robot 0 follows from column 1 at one cell. A delay
    # brakes the leader as it enters column 3 (at 1.8 m/s^2 it stands 0.21 m short of the
    # centre, its rear 0.11 m over column 2); the follower, told to turn south in column 2,
    # stands behind that rear (car-following). A turn on the spot puts its centre on the
    # cell's: it waits until the leader has driven on (turned at once it came within 0.79 m).
    rows = ("......", "......")
    stations = {(0, 1): "robot", (0, 2): "robot"}

    def script(step, cells, layout):
        east = [cell_of(layout, 0, c) for c in range(6)]
        south = cell_of(layout, 1, 2)
        leader = east[min(east.index(cells[1]) + 1, 5)] if cells[1] in east else cells[1]
        follower = east[2] if cells[0] == east[1] else south
        return {0: [cells[0], follower], 1: [cells[1], leader]}

    where, offsets, watch, world = run_scripted(
        tmp_path, monkeypatch, rows, stations, script, 10, decel=1.8, delays={2: [1], 3: [1]}
    )
    layout = world.layout
    assert where[2][1] == cell_of(layout, 0, 3) and offsets[2][1] < -0.2  # braked short
    assert where[2][0] == cell_of(layout, 0, 2)  # the follower stood behind it
    assert where[-1][0] == cell_of(layout, 1, 2)  # and turned south once the rear was clear
    assert watch.monitor.count.contacts == 0
    assert watch.closest >= 0.8
    assert world.safety()["planner_errors"] == 0


def test_a_rotation_of_four_robots_is_not_started(tmp_path, monkeypatch):
    # Four robots fill a 2x2 block and are told to rotate clockwise, each into the cell of
    # the next. Moved in lock, two robots turning a corner together come 0.71 m apart (cell
    # centres 1 m apart, 0.8 m bodies): no member may start before the rear ahead of it is
    # clear, so none does, and nobody touches anybody (a planner for SUMO plans no rings).
    rows = ("....", "....", "....")
    block = [(0, 1), (0, 2), (1, 2), (1, 1)]  # clockwise on the map
    stations = {rc: "robot" for rc in sorted(block)}

    def script(step, cells, layout):
        ring = [cell_of(layout, *rc) for rc in block]
        return {r: [cells[r], ring[(ring.index(cells[r]) + 1) % 4]] for r in range(4)}

    where, offsets, watch, world = run_scripted(tmp_path, monkeypatch, rows, stations, script, 4)
    assert where[-1] == where[0] == world.observe().cells
    assert sorted(where[-1]) == sorted(cell_of(world.layout, *rc) for rc in block)
    assert watch.monitor.count.contacts == 0
    assert world.safety()["planner_errors"] == 0
