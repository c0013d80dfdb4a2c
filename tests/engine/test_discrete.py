"""The discrete engine end to end: the lab's tasks, determinism, faults, entryways, properties."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import pytest
from cosimhelp import SMALL_WAREHOUSES, small
from hypothesis import HealthCheck, given, settings

from whsumo.config import load_scenario
from whsumo.engine.discrete import DiscreteEngine, run_options
from whsumo.engine.robots import RobotState
from whsumo.engine.run import run
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.plan.redundancy import k_step_reach
from whsumo.plan.tasks import Task

ROOT = Path(__file__).resolve().parents[2]


def lab():
    return load_scenario(ROOT / "scenarios" / "lab.toml")


def test_lab_finishes_all_twelve_tasks_safely():
    result = run(lab(), engine="discrete")
    summary = result.summary
    assert summary["outcome"] == "finished"
    assert summary["tasks_finished"] == summary["tasks_published"] == 12
    assert summary["conflicts"] == 0
    assert summary["deadlocks"] == 0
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


def _engine(scenario):
    layout = build_layout(scenario)
    return DiscreteEngine(scenario, layout, run_options(scenario)), layout


def test_disconnected_robot_moves_at_most_k_cells_then_resumes():
    scenario = small(robots=1, tasks=1, level=0).with_overrides(planner={"k": 3})
    engine, layout = _engine(scenario)
    fleet = engine.fleet
    while not (fleet.state[0] is RobotState.TO_WORKING and len(set(fleet.last_plan[0])) > 4
               and not layout.kind[fleet.pos[0]] == 2):
        engine.step()
        assert engine.step_index < 500
    # the link drops now and does not come back by chance (f_c ~ 0; with one robot no other
    # link can fail): the robot keeps its last plan, the coordinator closes its reach
    engine.options = dataclasses.replace(engine.options, fc=1e-12)
    start = fleet.pos[0]
    sector = engine.sector_of[start]
    fleet.connected[0] = False
    fleet.moves_offline[0] = 0
    reach = k_step_reach(fleet.last_plan[0], start, 3, engine.exitways[sector])
    engine.closures[0] = reach
    seen = [start]
    for _ in range(8):
        engine.step()
        seen.append(fleet.pos[0])
    moves = sum(1 for a, b in zip(seen, seen[1:], strict=False) if a != b)
    assert 1 <= moves <= 3
    assert set(seen) <= set(reach)
    assert seen[-1] == seen[-2] == seen[-3]  # it stopped by itself
    fleet.connected[0] = True
    del engine.closures[0]
    engine.options = dataclasses.replace(engine.options, fc=1.0)
    while not engine.done:
        engine.step()
        assert engine.step_index < 800
    assert engine.tasks[0].finished is not None and engine.conflicts == 0


def _contended_entryway():
    """An engine with three robots parked in one sector, each sent to a task station of the
    same neighbouring sector by the direct sector route: they contend for one entryway."""
    scenario = small(robots=3, tasks=0, level=0)
    layout = build_layout(scenario)
    for a in range(len(layout.sectors)):
        robots = [s for s in layout.stations_of_kind("robot") if layout.sector_of[s.cell] == a]
        for b in sorted(layout.sector_graph().successors(a)):
            tasks = [s for s in layout.stations_of_kind("task") if layout.sector_of[s.cell] == b]
            if len(robots) < 3 or len(tasks) < 3:
                continue
            engine = DiscreteEngine(scenario, layout, run_options(scenario))
            fleet = engine.fleet
            for robot in range(3):
                fleet.pos[robot] = fleet.home[robot] = robots[robot].cell
            index = {st.cell: i for i, st in enumerate(layout.stations)}
            working = index[layout.stations_of_kind("working")[0].cell]
            for robot in range(3):
                fleet.advance(robot, RobotState.TO_PICKUP, 0)
                fleet.home[robot] = None
                fleet.task[robot] = Task(robot, 0, index[tasks[robot].cell], working)
                engine._set_goal(robot, tasks[robot].cell)
            if all(fleet.route[r] == [a, b] for r in range(3)):
                return engine, a, b, [t.cell for t in tasks[:3]]
    raise AssertionError("no sector pair with three robots and three task stations")


def test_entryway_is_held_by_one_robot_at_a_time_and_all_pass():
    engine, a, b, targets = _contended_entryway()
    fleet = engine.fleet
    exitway, entryway = engine.crossing[(a, b)]
    holders, queued, arrived = [], 0, set()
    for _ in range(80):
        engine.step()
        holder = engine.entry_holder.get(entryway)
        holders.append(holder)
        if holder is not None:
            assert fleet.pos[holder] in (exitway, entryway)
            # whoever is not the holder never stands in the entryway
            assert all(fleet.pos[r] != entryway for r in range(3) if r != holder)
            queued = max(queued, sum(1 for r in range(3) if r != holder
                                     and engine.sector_of[fleet.pos[r]] == a))
        arrived |= {r for r in range(3) if fleet.pos[r] == targets[r]}
        if len(arrived) == 3:
            break
    assert arrived == {0, 1, 2}
    grants = [h for i, h in enumerate(holders) if h is not None and (i == 0 or holders[i - 1] != h)]
    assert sorted(grants) == [0, 1, 2]  # each robot was granted the entryway exactly once
    assert queued >= 1  # while one held it, another was still waiting on this side
    assert engine.conflicts == 0


def test_motion_delay_keeps_a_robot_in_place(monkeypatch):
    scenario = small(robots=2, tasks=4, level=0).with_overrides(uncertainty={"fm": 1.0})
    engine, _ = _engine(scenario)
    for _ in range(20):
        before = list(engine.fleet.pos)
        engine.step()
        assert engine.fleet.pos == before  # f_m = 1: every robot ignores every command
    assert any(t.assigned is not None for t in engine.tasks)


def test_unknown_engine_is_bad_input():
    with pytest.raises(InputError, match="engine"):
        run(lab(), engine="warp")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          database=None)
@given(**SMALL_WAREHOUSES)
def test_random_small_warehouses_finish_every_task_without_conflict(seed, robots, level, face,
                                                                  frequency):
    scenario = small(robots=robots, tasks=15, level=level, seed=seed, face_cells=face)
    scenario = scenario.with_overrides(tasks={"frequency": frequency})
    result = run(scenario, engine="discrete")
    summary = result.summary
    assert summary["conflicts"] == 0
    assert summary["deadlocks"] == 0
    assert summary["outcome"] == "finished"
    assert summary["tasks_finished"] == 15
    assert sorted(row["task"] for row in result.tasks) == list(range(15))
    assert all(row["assigned"] != "" and row["robot"] != "" for row in result.tasks)
