"""The discrete engine end to end: the lab's tasks, determinism, faults, entryways, properties."""

from __future__ import annotations

import csv
import gc
from pathlib import Path

import pytest
from cosimhelp import SMALL_WAREHOUSES, scripted_faults, small
from hypothesis import HealthCheck, given, settings

from whsumo.api import run, simulation
from whsumo.config import load_scenario
from whsumo.engine.collector_policy import YOUNG_THRESHOLD
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.plan.redundancy import k_step_reach
from whsumo.plan.robots import RobotState

ROOT = Path(__file__).resolve().parents[2]


def lab():
    return load_scenario(ROOT / "scenarios" / "lab.toml")


def test_lab_finishes_all_twelve_tasks_safely():
    result = run(lab(), engine="discrete")
    summary = result.summary
    assert summary.outcome == "finished"
    assert summary.tasks_finished == summary.tasks_published == 12
    assert summary.planner_errors == 0 and summary.safety_stops == 0  # level 0
    assert summary.deadlocks == 0
    # every task assigned exactly once, to one robot, after it was published
    assert all(row["robot"] != "" for row in result.tasks)
    for row in result.tasks:
        assert row["published"] <= row["assigned"] <= row["picked"] < row["finished"]
    # C3/C4: the two a5 tasks and the two a2 tasks never overlap in time
    by_pickup = {}
    for row in result.tasks:
        by_pickup.setdefault(row["pickup"], []).append(row)
    for rows in by_pickup.values():
        rows.sort(key=lambda r: r["assigned"])
        for first, second in zip(rows, rows[1:], strict=False):
            assert second["assigned"] >= first["finished"]


def test_lab_publishes_table_one_times():
    result = run(lab(), engine="discrete")
    assert [row["published"] for row in result.tasks] == [2, 2, 2, 2, 2, 8, 8, 14, 14, 20, 20, 26]
    assert result.tasks[0]["pickup"] == "d8" and result.tasks[0]["working"].startswith("w4.")


def _read(path: Path, drop: tuple[str, ...] = ()) -> list[dict[str, str]]:
    with path.open() as handle:
        return [{k: v for k, v in row.items() if k not in drop} for row in csv.DictReader(handle)]


@pytest.mark.slow
def test_same_seed_same_results(tmp_path):
    scenario = small(robots=8, tasks=30, level=3)
    run(scenario, out_dir=tmp_path / "a", engine="discrete")
    run(scenario, out_dir=tmp_path / "b", engine="discrete")
    tasks_a, tasks_b = _read(tmp_path / "a" / "tasks.csv"), _read(tmp_path / "b" / "tasks.csv")
    steps_a = _read(tmp_path / "a" / "steps.csv", drop=("cal_time",))
    steps_b = _read(tmp_path / "b" / "steps.csv", drop=("cal_time",))
    assert len(tasks_a) == 30 and tasks_a == tasks_b
    assert len(steps_a) == len(steps_b) > 10 and steps_a == steps_b
    other = run(small(robots=8, tasks=30, level=3, seed=4), engine="discrete")
    assert other.tasks != [dict(r, robot=int(r["robot"])) for r in tasks_a]


def test_disconnected_robot_moves_at_most_k_cells_then_resumes():
    scenario = small(robots=1, tasks=1, level=0).with_overrides(planner={"k": 3})
    faults, links, _ = scripted_faults(1)
    with simulation(scenario, "discrete", faults=faults) as sim:
        fleet, floor = sim.controller.fleet, sim.controller.floor
        while not (
            fleet.state[0] is RobotState.TO_WORKING
            and len(set(fleet.last_plan[0])) > 4
            and not sim.layout.kind[fleet.pos[0]] == 2
        ):
            sim.step()
            assert sim.loop.step_index < 500
        # the link drops before the next step: the robot keeps its last plan, the coordinator
        # closes its K-step reach along that plan
        start, plan = fleet.pos[0], list(fleet.last_plan[0])
        reach = k_step_reach(plan, start, 3, floor.exitways[floor.sector_of[start]])
        links.downs = {sim.loop.step_index + 1: [0]}
        seen = [start]
        for _ in range(8):
            sim.step()
            seen.append(fleet.pos[0])
            assert list(sim.controller.task_level.redundancy.closures[0]) == reach
            assert not fleet.connected[0] and not sim.world.faults.connected[0]
        moves = sum(1 for a, b in zip(seen, seen[1:], strict=False) if a != b)
        assert 1 <= moves <= 3
        assert set(seen) <= set(reach)
        assert seen[-1] == seen[-2] == seen[-3]  # it stopped by itself
        links.ups = {sim.loop.step_index + 1: [0]}
        while not sim.books.done:
            sim.step()
            assert sim.loop.step_index < 800
        assert 0 not in sim.controller.task_level.redundancy.closures
        assert sim.controller.tasks[0].finished is not None
        assert sim.world.safety()["planner_errors"] == 0


def _contended_entryway():
    """(scenario, a, b): three robots parked in sector a, each sent at step 1 to a task
    station of the neighbouring sector b by the direct sector route: they contend for one
    entryway."""
    base = small(robots=3, tasks=1, level=0)
    layout = build_layout(base)
    working = [s.name for s in layout.stations_of_kind("working")[:3]]
    for a in range(len(layout.sectors)):
        robots = [s for s in layout.stations_of_kind("robot") if layout.sector_of[s.cell] == a]
        for b in sorted(layout.sector_graph().successors(a)):
            tasks = [s for s in layout.stations_of_kind("task") if layout.sector_of[s.cell] == b]
            if len(robots) < 3 or len(tasks) < 3:
                continue
            scenario = base.with_overrides(
                fleet={"start": [s.name for s in robots[:3]]},
                tasks={
                    "fixed": [
                        {"publish": 1, "pickup": t.name, "working": w}
                        for t, w in zip(tasks[:3], working, strict=True)
                    ]
                },
            )
            with simulation(scenario, "discrete") as sim:
                sim.step()
                if all(sim.controller.fleet.route[r] == [a, b] for r in range(3)):
                    return scenario, a, b
    raise AssertionError("no sector pair with three robots and three task stations")


def test_entryway_is_held_by_one_robot_at_a_time_and_all_pass():
    scenario, a, b = _contended_entryway()
    with simulation(scenario, "discrete") as sim:
        controller = sim.controller
        fleet = controller.fleet
        exitway, entryway = controller.floor.crossing[(a, b)]
        holders, queued, arrived = [], 0, set()
        for _ in range(80):
            sim.step()
            holder = controller.entryways.entry_holder.get(entryway)
            holders.append(holder)
            if holder is not None:
                assert fleet.pos[holder] in (exitway, entryway)
                # whoever is not the holder never stands in the entryway
                assert all(fleet.pos[r] != entryway for r in range(3) if r != holder)
                queued = max(
                    queued,
                    sum(
                        1
                        for r in range(3)
                        if r != holder and controller.floor.sector_of[fleet.pos[r]] == a
                    ),
                )
            arrived |= {r for r in range(3) if fleet.state[r] is RobotState.PICKING}
            if len(arrived) == 3:
                break
        assert sim.world.safety()["planner_errors"] == 0
    assert arrived == {0, 1, 2}
    grants = [h for i, h in enumerate(holders) if h is not None and (i == 0 or holders[i - 1] != h)]
    assert sorted(grants) == [0, 1, 2]  # each robot was granted the entryway exactly once
    assert queued >= 1  # while one held it, another was still waiting on this side


def test_motion_delay_keeps_a_robot_in_place():
    scenario = small(robots=2, tasks=4, level=0).with_overrides(uncertainty={"fm": 1.0})
    with simulation(scenario, "discrete") as sim:
        for _ in range(20):
            before = list(sim.world.pos)
            sim.step()
            # f_m = 1: every robot ignores every command
            assert sim.world.pos == sim.controller.fleet.pos == before
        assert any(t.assigned is not None for t in sim.controller.tasks)


def test_unknown_engine_is_bad_input():
    with pytest.raises(InputError, match="engine"):
        run(lab(), engine="warp")


@pytest.mark.slow
@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)
@given(**SMALL_WAREHOUSES)
def test_random_small_warehouses_finish_every_task_without_conflict(
    seed, robots, level, face, frequency
):
    scenario = small(robots=robots, tasks=15, level=level, seed=seed, face_cells=face)
    scenario = scenario.with_overrides(tasks={"frequency": frequency})
    result = run(scenario, engine="discrete")
    summary = result.summary
    assert summary.planner_errors == 0
    # the executor holds robots behind delayed or offline ones: the avoidance stops nobody
    assert summary.safety_stops == 0 and summary.collisions == 0
    assert summary.deadlocks == 0
    assert summary.outcome == "finished"
    assert summary.tasks_finished == 15
    assert sorted(row["task"] for row in result.tasks) == list(range(15))
    assert all(row["assigned"] != "" and row["robot"] != "" for row in result.tasks)


def test_plan_once_replans_a_robot_observed_off_its_fixed_path():
    """In SUMO the observation can put a robot one cell off the path it was given (the cell
    behind, when two fronts share one): its fixed path is planned again from there, instead
    of the run failing (it did, at 300 tasks on the paper floor)."""
    scenario = small(robots=2, tasks=4, level=0).with_overrides(planner={"rolling": False})
    with simulation(scenario, "discrete") as sim:
        controller = sim.controller
        fleet, floor, coordinator = controller.fleet, controller.floor, controller.coordinator

        def off_path(robot):
            """A road cell just behind the robot that its fixed path does not pass."""
            if fleet.state[robot] is not RobotState.TO_PICKUP or floor.is_bay[fleet.pos[robot]]:
                return None
            return next(
                (
                    c
                    for c in floor.pred[fleet.pos[robot]]
                    if not floor.is_bay[c] and c not in coordinator.fixed_path[robot]
                ),
                None,
            )

        while not any(off_path(r) is not None for r in range(2)):
            sim.step()
            assert sim.loop.step_index < 300
        robot = next(r for r in range(2) if off_path(r) is not None)
        cell = off_path(robot)
        fleet.pos[robot] = cell  # as a SUMO observation would report it
        coordinator.wanted_entryway(robot, cell, floor.sector_of[cell])
        assert coordinator.fixed_path[robot][0] == cell
        assert coordinator.fixed_path[robot][-1] == fleet.goal[robot]


def test_a_robot_that_waited_longer_than_unjam_steps_is_planned_first():
    """Priority ageing: the order is halted, in a junction, waited too long, the rest, kept
    out of a junction; a robot planned last every step would otherwise never get a window."""
    from whsumo.plan.coordination import sector_agents

    scenario = small(robots=8, tasks=8, level=0).with_overrides(planner={"unjam_steps": 20})
    with simulation(scenario, "discrete") as sim:
        controller = sim.controller
        fleet = controller.fleet
        for _ in range(6):
            sim.step()
        parts = controller.coordinator.parts
        step = sim.loop.step_index + 1
        moving = [
            r
            for r in range(fleet.n)
            if fleet.state[r] in (RobotState.TO_PICKUP, RobotState.TO_WORKING, RobotState.RETURNING)
        ]
        assert len(moving) >= 2
        old = moving[-1]
        fleet.last_progress[old] = step - 21  # no progress for 21 steps
        by_sector, _ = sector_agents(parts, step, frozenset(), frozenset(), True)
        agents = {a.id: a for agents in by_sector.values() for a in agents}
        tiers = {r: agents[r].priority[0] for r in moving}
        assert tiers[old] == 2  # aged: before every robot that is not halted or inside
        assert all(t in (1, 3, 4) for r, t in tiers.items() if r != old)
        fleet.last_progress[old] = step - 20  # exactly unjam_steps: not yet
        by_sector, _ = sector_agents(parts, step, frozenset(), frozenset(), True)
        agents = {a.id: a for agents in by_sector.values() for a in agents}
        assert agents[old].priority[0] != 2


@pytest.mark.slow
def test_sectors_planned_in_parallel_processes_decide_exactly_the_same():
    scenario = small(robots=10, tasks=20, level=2, seed=5)
    one = run(scenario, engine="discrete")
    two = run(scenario, engine="discrete", planner_workers=2)
    assert one.tasks == two.tasks
    strip = [{k: v for k, v in vars(s).items() if k != "cal_time"} for s in one.steps]
    assert strip == [{k: v for k, v in vars(s).items() if k != "cal_time"} for s in two.steps]


def test_a_run_keeps_the_cyclic_collector_out_of_its_steps_and_gives_it_back():
    before = gc.get_threshold()
    with simulation(lab(), "discrete") as sim:
        # what the run set up (floor, controller) is frozen; young collections wait longer
        assert gc.get_freeze_count() > 0
        assert gc.get_threshold()[0] == YOUNG_THRESHOLD > before[0]
        for _ in range(20):
            sim.step()
    assert gc.get_threshold() == before
    assert gc.get_freeze_count() == 0
    with pytest.raises(RuntimeError), simulation(lab(), "discrete"):
        raise RuntimeError("a run that fails half-way")
    assert gc.get_threshold() == before
    assert gc.get_freeze_count() == 0
