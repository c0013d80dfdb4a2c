"""`--controller sumo`: the "what if we just used SUMO" baseline controller.

Tasks are published, allocated to the nearest free robot and serviced exactly as by the
paper's controller (the same `TaskLevel`), but a robot with a goal is simply told to drive to
its station and park there by the world's own routing: no sectors, no heat-map routing, no
entryway reservations, no rolling coordination, no junction guard. In SUMO that is SUMO's
fastest route, car-following and right-of-way; the run may collide (counted) and lock up
(reported as a deadlock): that is its point. Only a world with its own routing (SUMO) can
carry out its commands.
"""

from __future__ import annotations

from whsumo.config import Scenario
from whsumo.layout.floor import Layout
from whsumo.plan.allocation import Allocator
from whsumo.plan.contract import Commands, Observation, StepStatus
from whsumo.plan.robots import MOVING_STATES
from whsumo.plan.task_level import TaskLevelController


class SumoRoutingController(TaskLevelController):
    """The task level of the paper; motion left to the world's own routing."""

    name = "sumo"

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        *,
        allocator: Allocator | None = None,
    ) -> None:
        super().__init__(scenario, layout, allocator)

    def plan(self, observation: Observation) -> Commands:
        """Take in the released tasks and link events, heat (recorded, not used), allocate;
        then every connected robot on its way somewhere is told its goal station."""
        step = observation.step
        task_level = self.task_level
        task_level.publish(observation)
        task_level.take_link_events(observation)
        task_level.heat_maps()
        task_level.allocate(step)
        fleet = self.fleet
        return self.decided(
            park_at={
                r: goal
                for r in range(fleet.n)
                if fleet.connected[r]
                and fleet.state[r] in MOVING_STATES
                and (goal := fleet.goal[r]) is not None
            }
        )

    def close(self) -> None:
        return None

    def update(self, outcome: Observation) -> StepStatus:
        return self.task_level.update(outcome)
