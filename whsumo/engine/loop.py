"""The lifelong loop: one controller, one world, the system's books, observers that record.

Every control step reads like the method: observe -> plan -> command -> step -> record.

    sensed = world.observe()                        # robots, link faults
    observation = Observation(sensed, books.open_step(sensed))  # + the tasks released
    commands = controller.plan(observation)         # task level, then motion level
    books.take(commands, step)                      # assignments checked and booked
    moved = world.apply(commands)                   # motion, delays
    outcome = Observation(moved, books.close_step(moved))  # + services, deliveries
    status = controller.update(outcome)             # the controller takes it in
    observer.on_step(StepInfo(...))                 # metrics, trajectories, progress

The world reports only what its robots sensed (`Sensed`), the books only what happened to
tasks (`TaskNews`): the loop puts the two together into what the controller is told.

The books (`whsumo.engine.books.WarehouseSystem`) decide when the run ends: when every task
is finished, on a deadlock (a robot with a task and a link that made no progress for the
planner's `deadlock_steps`), on a stall (every robot offline that long), or after
`max_steps`; the step's task counts come from them too. The controller's time (plan +
update) is what the paper calls AveCalTime; the world's and the books' time is not in it.
Observers are anything with `on_step(info)` (Mesa's DataCollector in spirit): the loop knows
nothing of what they write, so this layer imports no metrics code.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from whsumo.engine.books import WarehouseSystem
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


@dataclass(frozen=True)
class StepInfo:
    """One control step as the observers see it."""

    status: StepStatus
    cal_time: float  # controller seconds (plan + update)
    observation: Observation  # what the controller was told at the start of the step
    commands: Commands
    outcome: Observation  # and after it
    safety: Mapping[str, int]  # the world's counts so far


class Observer(Protocol):
    def on_step(self, info: StepInfo) -> None: ...


class Loop:
    """Steps `controller` with `world`, `books` keeping the books (see module doc)."""

    def __init__(
        self,
        controller: Controller,
        world: World,
        books: WarehouseSystem,
        observers: Sequence[Observer] = (),
        max_steps: int = 20000,
    ) -> None:
        self.controller = controller
        self.world = world
        self.books = books
        self.observers = list(observers)
        self.max_steps = max_steps
        self.step_index = 0
        self.outcome: str | None = None

    def step(self) -> StepInfo:
        """One control step."""
        controller, world, books = self.controller, self.world, self.books
        sensed = world.observe()
        observation = Observation(sensed, books.open_step(sensed))
        started = time.perf_counter()
        commands = controller.plan(observation)
        cal_time = time.perf_counter() - started
        books.take(commands, sensed.step)
        moved = world.apply(commands)
        outcome = Observation(moved, books.close_step(moved))
        started = time.perf_counter()
        status = controller.update(outcome)
        cal_time += time.perf_counter() - started
        status = books.status(status)
        self.step_index = outcome.step
        info = StepInfo(status, cal_time, observation, commands, outcome, self.safety())
        for observer in self.observers:
            observer.on_step(info)
        return info

    def safety(self) -> dict[str, int]:
        """The world's safety counts, with the decisions the books refused among the planner
        errors (beside the moves the world refused)."""
        safety = dict(self.world.safety())
        refused = self.books.errors.count
        if refused:
            safety["planner_errors"] = safety.get("planner_errors", 0) + refused
        return safety

    def run(self) -> str:
        """Step until every task is finished, a deadlock, or `max_steps`; the outcome."""
        books = self.books
        while not books.done:
            if self.step_index >= self.max_steps:
                self.outcome = MAX_STEPS
                return self.outcome
            self.step()
            if books.deadlocked:
                self.outcome = DEADLOCK
                return self.outcome
            if books.stalled:
                self.outcome = STALL
                return self.outcome
        self.outcome = FINISHED
        return self.outcome
