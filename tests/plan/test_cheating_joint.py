"""A joint planner that tries to cheat: its inputs are read-only arrays (fresh each step), its
floor a frozen dataclass of read-only arrays; every write is refused and the run's books are
those of the honest planner's run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from fieldhelp import aisles_scenario, grid_of_aisles

from whsumo.api import run
from whsumo.plan.policies import PibtJointPlanner

AISLES = grid_of_aisles(4, 3)


class CheatingJoint(PibtJointPlanner):
    """PIBT, after trying every step to move robots, unfreeze them, open closed cells and add
    moves to the floor through what it is given."""

    def __init__(self) -> None:
        super().__init__(np.random.default_rng(3))
        self.went_through: list[str] = []
        self.refused = 0

    def plan(self, step, positions, goals, frozen, closed):
        floor = self.floor
        attempts = {
            "a robot moved": lambda: positions.__setitem__(0, goals[0]),
            "unfrozen": lambda: frozen.fill(False),
            "a goal": lambda: goals.__setitem__(0, positions[0]),
            "a closed cell": lambda: closed.__setitem__(slice(None), 0),
            "a move": lambda: floor.indices.__setitem__(0, 0),
            "the floor": lambda: setattr(floor, "indptr", np.zeros(2, dtype=np.int64)),
        }
        for name, write in attempts.items():
            try:
                write()
            except (ValueError, IndexError, dataclasses.FrozenInstanceError):
                self.refused += 1
            else:
                self.went_through.append(name)
        return super().plan(step, positions, goals, frozen, closed)


@pytest.mark.slow
def test_a_cheating_joint_planner_leaves_the_books_as_the_honest_one(tmp_path: Path) -> None:
    scenario = aisles_scenario(tmp_path, AISLES, 8, level=1)
    honest = run(
        scenario, engine="discrete", joint_planner=PibtJointPlanner(np.random.default_rng(3))
    )
    cheat = CheatingJoint()
    cheated = run(scenario, engine="discrete", joint_planner=cheat)
    assert cheat.went_through == [] and cheat.refused > 100
    keys = ("outcome", "steps", "tasks_finished", "goals", "safety_stops", "planner_errors")
    assert [getattr(cheated.summary, k) for k in keys] == [getattr(honest.summary, k) for k in keys]
    assert cheated.tasks == honest.tasks
    assert honest.summary.goals == 40
