"""The lock-step world's `conflicts` cannot fail, so no test relies on it.

`resolve_moves` refuses every move into a claimed cell and every swap, so the vertex and swap
conflicts of the executed moves (`conflicts`, `collisions` of the lock-step world) stay 0
whatever a planner commands. What catches a planner's fault is what the world refuses:
`planner_errors` (its commands checked against the floor) and `safety_stops` (moves the
robots' own avoidance held back, at level 0 never a fault's doing). A coordinator that sends
robots into their neighbours' cells shows in those, and not in `conflicts`.
"""

from __future__ import annotations

import pytest

import whsumo
from whsumo.plan.policies import RollingCoordinator


class IntoTheNeighbour(RollingCoordinator):
    """whsumo's rolling coordinator, except that a robot next to another robot (one move
    away from its cell) is sent into that robot's cell."""

    def __init__(self) -> None:
        super().__init__(horizon=10)
        self.sent = 0  # robots sent into an occupied cell, over the run

    def plan(self, step, closed, blocked_behind):
        plans = super().plan(step, closed, blocked_behind)
        pos, succ = self.parts.fleet.pos, self.parts.floor.succ
        taken = set(pos)
        for robot, path in sorted(plans.items()):
            neighbour = next((c for c in succ[path[0]] if c in taken and c != path[0]), None)
            if neighbour is not None:
                plans[robot] = [path[0], neighbour]
                self.sent += 1
        return plans


@pytest.mark.slow
def test_a_coordinator_driving_into_its_neighbours_is_caught_and_not_by_conflicts():
    lab = whsumo.load_scenario("lab").with_overrides(sim={"max_steps": 150})
    bad = IntoTheNeighbour()
    summary = whsumo.run(lab, engine="discrete", coordinator=bad).summary
    assert bad.sent > 0
    assert summary.planner_errors > 0 or summary.safety_stops > 0
    assert not summary.safe or summary.planner_errors == 0  # planner errors: unsafe
    assert summary.conflicts == 0 and summary.collisions == 0  # forced to 0: it proves nothing
    honest = whsumo.run(lab, engine="discrete").summary
    assert (honest.planner_errors, honest.safety_stops) == (0, 0)  # level 0: none from faults
