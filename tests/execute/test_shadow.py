"""A fresh executor beside the lock-step world (which keeps one over the run), on the shipped
controller's own plans.

Every step the plans of the connected robots go to a fresh executor with the world's motion
delays; its moves must be the world's: what a kept executor holds for connected robots is what
each step's plans say, no history of rolling plans holds a move back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from whsumo.api import simulation
from whsumo.config import load_scenario
from whsumo.execute import LOCKSTEP, Executor

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.parametrize("level", [0, 3])
def test_the_executor_makes_the_lockstep_worlds_moves_on_the_lab(level):
    scenario = load_scenario(ROOT / "scenarios" / "lab.toml")
    scenario = scenario.with_overrides(uncertainty={"level": level})
    moves = differ = 0
    with simulation(scenario, "discrete") as sim:
        for _ in range(120):
            info = sim.step()
            seen, after = info.observation.sensed, info.outcome.sensed
            before = np.asarray(seen.cells)
            connected = np.asarray(seen.connected, dtype=bool)
            executor = Executor(before, mode=LOCKSTEP, max_authority=scenario.planner.k)
            executor.set_links(connected)
            plans = {r: p for r, p in info.commands.plans.items() if connected[r]}
            assert executor.submit(seen.step, plans).refused == {}
            target = executor.moves(np.asarray(after.delayed, dtype=bool))
            world = np.where(connected, np.asarray(after.cells), before)
            mine = np.where(target >= 0, target, before)
            moves += int((world != before).sum())
            differ += int((mine != world).sum())
    assert moves > 100  # the robots did move
    assert differ == 0
