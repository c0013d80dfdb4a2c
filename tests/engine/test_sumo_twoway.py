"""SumoWorld on a two-way floor: SUMO moves the robots along conflict-free plans, the executor
keeps the temporal-plan-graph order, and the independent monitor (sampled every SUMO step)
sees no two robots closer than a robot's length."""

from __future__ import annotations

import sys
from pathlib import Path

import libsumo
import numpy as np
import pytest
from cosimhelp import scripted_faults

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "net"))

from twowayhelp import (  # noqa: E402
    SMALL_ROWS,
    SMALL_STATIONS,
    cell_of,
    plan_step,
    two_way_layout,
    two_way_scenario,
)

from whsumo.api import simulation  # noqa: E402
from whsumo.engine.sumo_twoway import REACHED_M, TwoWaySumoWorld  # noqa: E402
from whsumo.layout import start_stations  # noqa: E402
from whsumo.net import export_scenario  # noqa: E402
from whsumo.plan.contract import Commands  # noqa: E402
from whsumo.sim.monitor import CollisionMonitor, robot_centres  # noqa: E402
from whsumo.sim.twoway import TwoWaySim  # noqa: E402

pytestmark = [pytest.mark.sumo, pytest.mark.slow]


class Watch:
    """The monitor and the closest two robots came, sampled after every SUMO step."""

    def __init__(self, sim: TwoWaySim, length_m: float) -> None:
        self.monitor = CollisionMonitor(sim.robot_ids, length_m)
        self.ids, self.length_m = sim.robot_ids, length_m
        self.closest = np.inf

    def every_sumo_step(self, monkeypatch) -> None:
        """Sample after every SUMO step from now on (until `monkeypatch.undo()`)."""
        step_once = libsumo.simulationStep

        def stepped(*args):
            step_once(*args)
            self.sample()

        monkeypatch.setattr(libsumo, "simulationStep", stepped)

    def sample(self) -> None:
        now = libsumo.simulation.getTime()
        self.monitor.sample(now)
        centres = robot_centres(self.ids, self.length_m)
        for a in range(len(centres)):
            for b in range(a + 1, len(centres)):
                self.closest = min(self.closest, float(np.hypot(*(centres[a] - centres[b]))))


def run_errands(tmp_path, monkeypatch, rows, stations, errands, steps=150):
    """Run robots (one per robot station, in order) through their errands (map positions in
    order), replanned every step; returns (world, watch, errands done per robot, steps)."""
    layout = two_way_layout(rows, stations=stations)
    scenario = two_way_scenario(len(errands))
    result = export_scenario(scenario, tmp_path / "out", layout=layout)
    goals_of = {r: [cell_of(layout, *rc) for rc in todo] for r, todo in errands.items()}
    starts = [s.cell for s in start_stations(layout, scenario)]
    with TwoWaySim(result.directory) as sim:
        faults, _, _ = scripted_faults(len(errands))
        world = TwoWaySumoWorld(scenario, layout, starts, sim, faults)
        watch = Watch(sim, scenario.robot.length_m)
        watch.every_sumo_step(monkeypatch)
        done = dict.fromkeys(errands, 0)
        for _ in range(steps):
            cells = list(world.observe().cells)
            for robot, goals in goals_of.items():
                if (
                    done[robot] < len(goals)
                    and cells[robot] == goals[done[robot]]
                    and abs(world.states.offset[robot]) < REACHED_M
                ):
                    done[robot] += 1
            if all(done[r] == len(goals_of[r]) for r in errands):
                break
            goals = {r: g[done[r]] for r, g in goals_of.items() if done[r] < len(g)}
            world.apply(Commands(plans=plan_step(layout, cells, goals)))
        monkeypatch.undo()
        return world, watch, done, world.steps_done


def test_a_head_on_pair_in_one_corridor_passes_at_the_siding(tmp_path, monkeypatch):
    rows = ("......", "@@.@@@")  # one corridor, one siding below its third cell
    stations = {(0, 0): "robot", (0, 5): "robot"}
    world, watch, done, steps = run_errands(
        tmp_path, monkeypatch, rows, stations, {0: [(0, 5)], 1: [(0, 0)]}
    )
    assert done == {0: 1, 1: 1}
    assert watch.monitor.count.contacts == 0
    assert watch.closest >= 0.8
    assert world.safety()["collisions"] == 0 and world.safety()["planner_errors"] == 0
    assert watch.monitor.count.samples == 4 * steps  # every SUMO step was sampled


def test_a_swap_head_on_is_refused_and_nobody_moves(tmp_path):
    rows = ("....",)
    layout = two_way_layout(rows, stations={(0, 1): "robot", (0, 2): "robot"})
    scenario = two_way_scenario(2)
    result = export_scenario(scenario, tmp_path / "out", layout=layout)
    a, b = cell_of(layout, 0, 1), cell_of(layout, 0, 2)
    with TwoWaySim(result.directory) as sim:
        faults, _, _ = scripted_faults(2)
        world = TwoWaySumoWorld(scenario, layout, [a, b], sim, faults)
        for _ in range(3):
            outcome = world.apply(Commands(plans={0: [a, b, b], 1: [b, a, a]}))
        assert list(outcome.cells) == [a, b]
        assert world.safety()["planner_errors"] == 6  # both robots, three steps
        assert {e["what"] for e in world.planner_errors()} == {"swap"}
        centres = robot_centres(sim.robot_ids, scenario.robot.length_m)
        assert np.hypot(*(centres[0] - centres[1])) == pytest.approx(1.0, abs=1e-6)


def test_three_robots_run_their_errands_without_a_contact(tmp_path, monkeypatch):
    errands = {
        0: [(4, 9), (0, 0)],
        1: [(4, 0), (0, 9)],
        2: [(0, 1), (2, 5)],
    }
    stations = dict(SMALL_STATIONS)
    world, watch, done, _ = run_errands(tmp_path, monkeypatch, SMALL_ROWS, stations, errands)
    assert done == {0: 2, 1: 2, 2: 2}
    assert watch.monitor.count.contacts == 0
    assert world.safety()["collisions"] == 0
    assert world.safety()["planner_errors"] == 0


def test_robots_stand_exactly_on_their_cells(tmp_path):
    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    scenario = two_way_scenario(3)
    result = export_scenario(scenario, tmp_path / "out", layout=layout)
    with TwoWaySim(result.directory) as sim:
        states = sim.read()
        starts = [s.cell for s in start_stations(layout, scenario)]
        assert states.cell.tolist() == starts
        expected = np.array([layout.centre_m(c) for c in starts])
        assert np.abs(states.xy - expected).max() < 1e-6


def test_the_papers_controller_finishes_every_task_on_a_two_way_floor(monkeypatch):
    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    scenario = two_way_scenario(3, tasks=6, faults=False, max_steps=300)
    with simulation(scenario, "sumo", layout=layout) as run:
        watch = Watch(run.world.sim, scenario.robot.length_m)
        watch.every_sumo_step(monkeypatch)
        outcome = run.loop.run()
        monkeypatch.undo()
        assert isinstance(run.world, TwoWaySumoWorld)
        assert outcome == "finished"
        assert run.recorder.steps[-1].tasks_finished == 6
    assert watch.monitor.count.contacts == 0
    assert run.world.safety()["collisions"] == 0
    assert run.world.safety()["planner_errors"] == 0


def test_the_same_two_way_run_twice_moves_every_robot_alike():
    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    scenario = two_way_scenario(3, tasks=4, max_steps=60)  # with the paper's faults

    def cells_per_step() -> list[list[int]]:
        with simulation(scenario, "sumo", layout=layout) as run:
            log = []
            while run.loop.step_index < scenario.sim.max_steps:
                info = run.loop.step()
                moved = info.outcome.sensed
                log.append([*moved.cells, *np.round(moved.positions, 6).ravel()])
            return log

    first, second = cells_per_step(), cells_per_step()
    assert len(first) == len(second) == 60
    assert first == second
    assert first[0] != first[-1]  # the robots did move
