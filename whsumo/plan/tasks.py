"""Tasks: the online stream, each task's life cycle, and the C3/C4 waiting rule.

A task is published -> assigned -> picked -> finished (delivered); each instant is recorded in
control steps. `TaskStream` publishes `frequency` tasks per step (fractions accumulate, so 0.5
means one task every other step) with random pickup and working stations from its own seeded
generator, or replays a fixed list. `TaskBoard` keeps the unassigned list in priority order
(publish time, then id) and applies C3/C4: a task whose pickup or working station is used by an
unfinished assigned task waits until that task is done.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from enum import Enum

import numpy as np

from whsumo.config import TasksConfig
from whsumo.layout.floor import Layout


class TaskState(Enum):
    PUBLISHED = "published"
    ASSIGNED = "assigned"
    PICKED = "picked"
    FINISHED = "finished"


@dataclass(eq=False)  # a task is itself: identity, not field-by-field equality
class Task:
    """One transport task; `working_area` is set when the task names an area, not a station.

    A task of the field's models (`whsumo.plan.errands`) names `goals`, cells in order, and
    no stations; `errands_done` counts the goals its robot has reached."""

    id: int
    published: int
    pickup: int  # station index into layout.stations
    working: int | None  # station index; None until chosen from `working_area`
    working_area: str | None = None
    state: TaskState = TaskState.PUBLISHED
    assigned: int | None = None
    picked: int | None = None
    finished: int | None = None
    robot: int | None = None
    goals: tuple[int, ...] = ()
    errands_done: int = 0


class TaskStream:
    """Publishes tasks step by step: random ones at `frequency` per step, or a fixed list."""

    def __init__(
        self,
        config: TasksConfig,
        layout: Layout,
        rng: np.random.Generator,
        count: int | None = None,
        frequency: float | None = None,
    ) -> None:
        self.layout = layout
        self.rng = rng
        self.count = config.count if count is None else count
        self.frequency = config.frequency if frequency is None else frequency
        self.task_stations = [i for i, s in enumerate(layout.stations) if s.kind == "task"]
        self.working_stations = [i for i, s in enumerate(layout.stations) if s.kind == "working"]
        index = {s.name: i for i, s in enumerate(layout.stations)}
        self.fixed: list[tuple[int, int, int | None, str | None]] = []
        working_areas = {s.area for s in layout.stations if s.kind == "working"}
        for spec in config.fixed:
            if spec.working in working_areas:
                self.fixed.append((spec.publish, index[spec.pickup], None, spec.working))
            else:
                self.fixed.append((spec.publish, index[spec.pickup], index[spec.working], None))
        if self.fixed:
            self.fixed.sort(key=lambda f: f[0])
            self.count = len(self.fixed) if count is None else min(count, len(self.fixed))
        self.published = 0
        self._credit = 0.0

    @property
    def exhausted(self) -> bool:
        return self.published >= self.count

    def publish(self, step: int) -> list[Task]:
        """The tasks published at `step`."""
        out = []
        if self.fixed:
            while self.published < self.count and self.fixed[self.published][0] <= step:
                publish, pickup, working, area = self.fixed[self.published]
                out.append(Task(self.published, step, pickup, working, area))
                self.published += 1
            return out
        self._credit += self.frequency
        n = min(int(self._credit + 1e-9), self.count - self.published)
        self._credit -= int(self._credit + 1e-9)
        if n <= 0:
            return out
        pickups = self.rng.integers(0, len(self.task_stations), size=n)
        workings = self.rng.integers(0, len(self.working_stations), size=n)
        for p, w in zip(pickups, workings, strict=True):
            out.append(
                Task(
                    self.published, step, self.task_stations[int(p)], self.working_stations[int(w)]
                )
            )
            self.published += 1
        return out


class TaskBoard:
    """The unassigned list in priority order and the stations held by unfinished tasks (C3)."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        self.waiting: list[Task] = []
        self.busy_stations: set[int] = set()
        self.assigned = 0  # tasks ever assigned, and ever finished: in progress = the difference
        self.finished = 0
        self.area_stations: dict[str, list[int]] = {}
        for i, s in enumerate(layout.stations):
            if s.kind == "working":
                self.area_stations.setdefault(s.area, []).append(i)

    def add(self, tasks: list[Task]) -> None:
        # Tasks arrive in publish order with increasing ids: appending keeps the priority order.
        self.waiting.extend(tasks)

    def eligible(self) -> Iterator[tuple[Task, int]]:
        """Yield (task, working station) for waiting tasks C3 allows now, in priority order.

        A task naming a working area gets the first free station of that area. Safe to assign
        while iterating.
        """
        claimed: set[int] = set()
        for task in list(self.waiting):
            if task.pickup in self.busy_stations or task.pickup in claimed:
                continue
            working = task.working
            if task.working_area is not None:
                working = next(
                    (
                        w
                        for w in self.area_stations[task.working_area]
                        if w not in self.busy_stations and w not in claimed
                    ),
                    None,
                )
                if working is None:
                    continue
            elif working is None:  # each task names a working station or area (TaskStream)
                raise ValueError(f"task {task.id} has neither a working station nor an area")
            elif working in self.busy_stations or working in claimed:
                continue
            claimed.update((task.pickup, working))
            yield task, working

    def assign(self, task: Task, working: int, robot: int, step: int) -> None:
        task.working = working
        task.state = TaskState.ASSIGNED
        task.assigned = step
        task.robot = robot
        self.assigned += 1
        self.busy_stations.update((task.pickup, working))
        self.waiting.remove(task)

    def finish(self, task: Task, step: int, keep_working: bool = False) -> None:
        """The task is delivered. With `keep_working` its working station stays held until
        `release` (the robot that delivered is still standing in it)."""
        task.state = TaskState.FINISHED
        task.finished = step
        self.finished += 1
        self.busy_stations.discard(task.pickup)
        if not keep_working:
            self.busy_stations.discard(task.working)

    def release(self, station: int) -> None:
        """A station held after its task finished is free again."""
        self.busy_stations.discard(station)
