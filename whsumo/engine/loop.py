"""The lifelong loop: one controller, one world, observers that record.

Every control step reads like the method: observe -> plan -> command -> step -> record.

    observation = world.observe()           # where the robots are, link faults
    commands = controller.plan(observation) # task level, then motion level
    outcome = world.apply(commands)         # delays, motion
    status = controller.update(outcome)     # arrivals, services, releases
    observer.on_step(StepInfo(...))         # metrics, trajectories, progress

A run ends when every task is finished, on a deadlock (a robot with a task and a link that
made no progress for the planner's `deadlock_steps`), on a stall (every robot offline that
long), or after `max_steps`. The controller's
time (plan + update) is what the paper calls AveCalTime; the world's time is not in it.
Observers are anything with `on_step(info)` (Mesa's DataCollector in spirit): the loop knows
nothing of what they write, so this layer imports no metrics code.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from whsumo.engine.world import World
from whsumo.plan.contract import Commands, Observation, StepStatus

FINISHED = "finished"
DEADLOCK = "deadlock"
STALL = "stall"
MAX_STEPS = "max_steps"


class Controller(Protocol):
    """What the loop needs of a controller (`HierarchicalController`, `SumoRoutingController`)."""

    name: str

    def plan(self, observation: Observation) -> Commands: ...

    def update(self, outcome: Observation) -> StepStatus: ...

    def close(self) -> None: ...

    @property
    def done(self) -> bool: ...

    @property
    def deadlocked(self) -> list[int]: ...

    @property
    def stalled(self) -> bool: ...


@dataclass(frozen=True)
class StepInfo:
    """One control step as the observers see it."""

    status: StepStatus
    cal_time: float  # controller seconds (plan + update)
    observation: Observation  # the fleet at the start of the step
    commands: Commands
    outcome: Observation  # the fleet after it
    safety: Mapping[str, int]  # the world's counts so far


class Observer(Protocol):
    def on_step(self, info: StepInfo) -> None: ...


class Loop:
    """Steps `controller` with `world` (see module doc)."""

    def __init__(
        self,
        controller: Controller,
        world: World,
        observers: Sequence[Observer] = (),
        max_steps: int = 20000,
    ) -> None:
        self.controller = controller
        self.world = world
        self.observers = list(observers)
        self.max_steps = max_steps
        self.step_index = 0
        self.outcome: str | None = None

    def step(self) -> StepInfo:
        """One control step."""
        controller, world = self.controller, self.world
        observation = world.observe()
        started = time.perf_counter()
        commands = controller.plan(observation)
        cal_time = time.perf_counter() - started
        outcome = world.apply(commands)
        started = time.perf_counter()
        status = controller.update(outcome)
        cal_time += time.perf_counter() - started
        self.step_index = outcome.step
        info = StepInfo(status, cal_time, observation, commands, outcome, world.safety())
        for observer in self.observers:
            observer.on_step(info)
        return info

    def run(self) -> str:
        """Step until every task is finished, a deadlock, or `max_steps`; the outcome."""
        while not self.controller.done:
            if self.step_index >= self.max_steps:
                self.outcome = MAX_STEPS
                return self.outcome
            self.step()
            if self.controller.deadlocked:
                self.outcome = DEADLOCK
                return self.outcome
            if self.controller.stalled:
                self.outcome = STALL
                return self.outcome
        self.outcome = FINISHED
        return self.outcome
