"""The SUMO world carries plans out through the executor (strict mode, `sim.execute`): a
follower behind a delayed leader waits on it without a replan and never comes nearer than the
executor lets it, a follower rolling up to a stop line crosses behind its leader without
stopping, and a small warehouse under the paper's level 3 faults finishes every task without a
contact."""

from __future__ import annotations

import libsumo
import numpy as np
import pytest
from cosimhelp import cosim, scripted_faults, small, strip_scenario

from whsumo.api import run
from whsumo.layout import build_layout
from whsumo.layout.model import CellKind
from whsumo.plan.contract import Commands
from whsumo.sim.monitor import robot_centres

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

EXECUTE = {"sim": {"execute": True}}


def _queue(layout):
    """Two robot stations whose access cells follow each other on one lane, and four more
    lane cells after them: (follower's station, leader's station, follower's bay, leader's bay,
    the lane cells from the follower's access cell on)."""
    kind = layout.kind
    bays = {s.cell: s for s in layout.stations_of_kind("robot")}
    access = {
        bay: next(c for c in layout.graph.successors(bay) if kind[c] == CellKind.LANE)
        for bay in bays
    }
    bay_at = {cell: bay for bay, cell in access.items()}
    for bay in sorted(bays):
        lane = [access[bay]]
        while len(lane) < 6:
            after = [c for c in layout.graph.successors(lane[-1]) if kind[c] == CellKind.LANE]
            if len(after) != 1:
                break
            lane.append(after[0])
        if len(lane) == 6 and lane[1] in bay_at:
            return bays[bay].name, bays[bay_at[lane[1]]].name, bay, bay_at[lane[1]], lane
    raise AssertionError("no two robot stations one behind the other on a lane")


def test_a_follower_waits_on_a_delayed_leader_without_a_replan(tmp_path, monkeypatch):
    scenario = strip_scenario(robots=2)
    follower_at, leader_at, follower_bay, leader_bay, lane = _queue(build_layout(scenario))
    scenario = strip_scenario(robots=2, start=[follower_at, leader_at]).with_overrides(**EXECUTE)
    faults, _, delays = scripted_faults(2)
    with cosim(scenario, tmp_path, faults) as sim:
        world = sim.world
        closest = [np.inf]
        step_once = libsumo.simulationStep

        def stepped(*args):
            step_once(*args)
            centres = robot_centres(world.sim.robot_ids, scenario.robot.length_m)
            if not np.isnan(centres).any():
                closest[0] = min(closest[0], float(np.hypot(*(centres[0] - centres[1]))))

        monkeypatch.setattr(libsumo, "simulationStep", stepped)
        a, b, *rest = lane
        # planned once, the follower one step behind its leader all the way
        world.apply(
            Commands(
                plans={0: [follower_bay, follower_bay, a, b, *rest[:-1]], 1: [leader_bay, b, *rest]}
            )
        )
        cells = [list(world.pos)]
        while world.pos[1] == leader_bay:  # SUMO lets it onto the lane at a gap
            world.apply(Commands())
            cells.append(list(world.pos))
            assert len(cells) < 10, "the leader never left its bay"
        now = world.steps_done
        delays.delays = {now + t: [1] for t in range(1, 6)}  # the leader is held five steps
        for _ in range(25):
            world.apply(Commands())  # no replan: the executor holds the follower
            cells.append(list(world.pos))
        monkeypatch.undo()
        held = cells[now : now + 5]  # (cells[i] is where step i + 1 left them)
        assert all(leader == held[0][1] for _, leader in held)  # the leader stood still
        # it closed up and waited with one cell between (the one the leader's rear is over)
        follower, leader = held[-1]
        assert lane.index(leader) - lane.index(follower) == 2
        assert all(lane.index(ld) > lane.index(fw) for fw, ld in cells[1:] if fw in lane)
        assert closest[0] >= scenario.robot.length_m  # never a contact
        assert world.pos == [rest[-2], rest[-1]]  # both carried their plans out to the end
        assert world.executor.finished.all()
        assert world.diagnostics()["holds"]["executor_delayed"] >= 1  # held behind it, counted
        safety = world.safety()
        assert (safety["collisions"], safety["sumo_collisions"], safety["planner_errors"]) == (
            0,
            0,
            0,
        )
        assert world.diagnostics()["authority_overruns"] == 0


def test_a_small_warehouse_finishes_every_task_at_level_3_without_a_contact():
    scenario = small(robots=8, tasks=15, level=3, seed=5).with_overrides(**EXECUTE)
    summary = run(scenario, engine="sumo").summary
    assert summary.outcome == "finished" and summary.tasks_finished == 15
    assert (summary.collisions, summary.sumo_collisions, summary.teleports) == (0, 0, 0)
    assert (summary.deadlocks, summary.emergency_brakes, summary.planner_errors) == (0, 0, 0)


def _platoon(layout):
    """Two robot stations one behind the other on a lane (as `_queue`) and, from the
    follower's access cell, the cells on to the second lane cell beyond the first junction
    ahead: (follower's station, leader's station, follower's bay, leader's bay, the cells)."""
    follower_at, leader_at, follower_bay, leader_bay, lane = _queue(layout)
    cells = lane[:2]
    while layout.kind[cells[-1]] != CellKind.JUNCTION:
        after = [c for c in layout.graph.successors(cells[-1]) if layout.kind[c] != CellKind.BAY]
        cells.append(after[0])
    while layout.kind[cells[-1]] == CellKind.JUNCTION:  # straight on, or the first way out
        after = sorted(layout.graph.successors(cells[-1]), key=lambda c: -layout.kind[c])
        cells.append(next(c for c in after if c not in cells))
    after = [c for c in layout.graph.successors(cells[-1]) if layout.kind[c] == CellKind.LANE]
    return follower_at, leader_at, follower_bay, leader_bay, [*cells, after[0]]


def test_a_follower_rolling_up_to_a_stop_line_crosses_behind_its_leader_without_stopping(
    tmp_path, monkeypatch
):
    # the leader crosses the junction just ahead; its rear leaves the exit cell while the
    # follower is still rolling up to the stop line: the follower is granted the crossing
    # between two SUMO steps and drives on, it does not stop at the line first (before
    # 53224b6 only a robot standing at its line asked mid-step, and this one stood 0.75 s)
    scenario = strip_scenario(robots=2)
    follower_at, leader_at, follower_bay, leader_bay, cells = _platoon(build_layout(scenario))
    scenario = strip_scenario(robots=2, start=[follower_at, leader_at]).with_overrides(**EXECUTE)
    with cosim(scenario, tmp_path) as sim:
        world = sim.world
        speeds: list[tuple[str, float]] = []
        step_once = libsumo.simulationStep

        def stepped(*args):
            step_once(*args)
            vid = world.sim.robot_ids[0]
            speeds.append((libsumo.vehicle.getLaneID(vid), libsumo.vehicle.getSpeed(vid)))

        monkeypatch.setattr(libsumo, "simulationStep", stepped)
        a, b, *rest = cells
        # the follower leaves its bay two steps after the leader: it reaches its stop line as
        # the leader's rear leaves the exit cell (one step later it would stop there first)
        plans = {0: [follower_bay] * 3 + [a, b, *rest[:-1]], 1: [leader_bay, b, *rest]}
        world.apply(Commands(plans=plans))
        for _ in range(len(cells) + 12):
            world.apply(Commands())
        monkeypatch.undo()
        assert world.pos == [cells[-2], cells[-1]]  # both plans carried out to their ends
        lanes = [lane for lane, _ in speeds]
        inside = next(i for i, lane in enumerate(lanes) if lane.startswith(":"))
        moving = next(i for i, (lane, v) in enumerate(speeds) if lane and v > 0.5)
        assert min(v for _, v in speeds[moving:inside]) > 0.05  # never stood on the way
        safety = world.safety()
        assert (safety["collisions"], safety["sumo_collisions"]) == (0, 0)
