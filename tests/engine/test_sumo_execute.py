"""The SUMO world carries plans out through the executor (strict mode, `sim.execute`): a
follower behind a delayed leader waits on it without a replan and never comes nearer than the
executor lets it, and a small warehouse under the paper's level 3 faults finishes every task
without a contact."""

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
