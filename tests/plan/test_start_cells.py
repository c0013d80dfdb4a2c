"""Start cells are observed: the controller and the books learn where every robot starts from
the world's first report, never from the scenario. A world that puts its robots elsewhere
than the scenario says is planned from where they are: no plan starts elsewhere than its
robot (0 planner errors), and the books count what happens there."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from fieldhelp import aisles_scenario, grid_of_aisles

from whsumo.api import simulation
from whsumo.config import load_scenario
from whsumo.engine.lockstep import LockstepWorld
from whsumo.layout.endpoints import start_cells
from whsumo.plan.contract import Observation, Sensed, TaskNews
from whsumo.plan.controller import HierarchicalController

PACKAGE = Path(__file__).resolve().parents[2] / "whsumo"


class FirstPlans:
    """The cells every robot was reported in before the first step, and each robot's first
    plan with its step and the cell the robot was reported in then."""

    def __init__(self) -> None:
        self.cells: list[int] | None = None
        self.plans: dict[int, tuple[int, int, list[int]]] = {}

    def on_step(self, info) -> None:
        seen = list(info.observation.sensed.cells)
        if self.cells is None:
            self.cells = seen
        for robot, plan in info.commands.plans.items():
            self.plans.setdefault(robot, (info.observation.step, seen[robot], list(plan)))

    def from_where_seen(self) -> bool:
        """Every robot planned, each first plan starting where the world saw its robot."""
        return len(self.plans) == len(self.cells or ()) and all(
            plan[0] == seen for _, seen, plan in self.plans.values()
        )


def _shifted_run(scenario, shift, steps: int, **options):
    """`steps` lock-step steps of `scenario` in a world whose robots start at
    `shift(scenario's start cells, layout)`: (start cells, shifted cells, first plans, sim)."""
    log = FirstPlans()
    with simulation(scenario, "discrete", observers=(log,), **options) as sim:
        layout = sim.layout
        starts = start_cells(layout, scenario)
        shifted = shift(starts, layout)
        # the controller and the books have seen nothing yet: a world of their own
        faults = sim.world.faults
        sim.loop.world = LockstepWorld(layout, shifted, scenario.planner.k, faults)
        while sim.loop.step_index < steps and not sim.books.done:
            sim.step()
        return starts, shifted, log, sim.loop.safety(), sim.books


def _rotated(starts: list[int], layout) -> list[int]:
    """Robot i starts where the scenario puts robot i + 1 (each on another robot station)."""
    return starts[1:] + starts[:1]


@pytest.mark.slow
def test_the_paper_controller_plans_from_where_the_world_put_its_robots():
    # the task stream publishes from step 1: robots are planned in the very first step
    stream = {"file": "", "sha256": "", "count": 20, "frequency": 3.0}
    lab = load_scenario("lab").with_overrides(uncertainty={"level": 0}, tasks=stream)
    starts, shifted, log, safety, books = _shifted_run(lab, _rotated, 150)
    assert any(step == 1 for step, _, _ in log.plans.values())
    assert all(a != b for a, b in zip(starts, shifted, strict=True))  # nobody where it "should" be
    assert log.cells == shifted
    assert log.from_where_seen()
    # a controller that took its start cells from the scenario planned robots from where they
    # were not in step 1: "starts elsewhere", 3 planner errors here
    assert safety["planner_errors"] == 0 and safety["collisions"] == 0
    assert books.board.finished > 0  # tasks are served from there, and counted


def _elsewhere(starts: list[int], layout) -> list[int]:
    """Every robot on a free cell of the floor, none on the scenario's start cells."""
    taken = set(starts)
    free = [c for c in range(layout.n_cells) if c not in taken]
    return free[-len(starts) :]


@pytest.mark.slow
def test_a_joint_planner_plans_errands_from_where_the_world_put_its_robots(tmp_path: Path):
    aisles = aisles_scenario(tmp_path, grid_of_aisles(4, 3), 6, tasks=12)
    starts, shifted, log, safety, books = _shifted_run(aisles, _elsewhere, 300, planner="pibt")
    assert not set(starts) & set(shifted)
    assert log.cells == shifted
    assert all(plan[0] == shifted[r] for r, (_, _, plan) in log.plans.items())  # at once
    assert log.from_where_seen()  # from the scenario's start cells: 6 planner errors here
    assert safety["planner_errors"] == 0 and safety["collisions"] == 0
    assert books.board.finished == 12 and books.done


def _sensed(cells: list[int]) -> Sensed:
    n = len(cells)
    return Sensed(
        step=1,
        cells=cells,
        connected=[True] * n,
        delayed=np.zeros(n, dtype=bool),
        blocked_behind=frozenset(),
        faults=(),
        authority={},
        safety_stops=0,
        positions=np.zeros((n, 2)),
        headings=np.zeros(n),
    )


def test_the_first_observation_places_the_fleet_and_nothing_before_it_does():
    lab = load_scenario("lab")
    with simulation(lab, "discrete") as sim:
        controller = sim.controller
        assert isinstance(controller, HierarchicalController)
        starts = start_cells(sim.layout, lab)
        assert not set(controller.fleet.pos) & set(starts)  # unplaced until it is told
        shifted = _rotated(starts, sim.layout)
        commands = controller.plan(Observation(_sensed(shifted), TaskNews()))
        assert controller.fleet.pos == shifted and controller.fleet.home == shifted
        assert all(plan[0] == shifted[r] for r, plan in commands.plans.items())


def test_a_world_of_another_fleet_size_is_refused():
    lab = load_scenario("lab")
    with simulation(lab, "discrete") as sim:
        starts = start_cells(sim.layout, lab)
        with pytest.raises(ValueError, match="reports 6 robots, the scenario has 7"):
            sim.controller.plan(Observation(_sensed(starts[:6]), TaskNews()))


def test_only_the_worlds_builders_read_the_scenarios_start_cells():
    """`start_cells` is called where a world is made (the run's world, its SUMO export) and
    where `whsumo validate` reads the agent file; no controller, planner or book asks it."""
    callers = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "start_cells":
                callers.add(path.relative_to(PACKAGE).as_posix())
    assert callers == {"api.py", "cli/floor.py", "net/demand.py", "net/twoway_export.py"}
