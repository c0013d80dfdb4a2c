"""The field's task models: errand tasks (League of Robot Runners) and kiva goals (RHCR).

An errand task is an ordered list of goal cells (`Task.goals`); an errand is done the first
step its robot stands on its cell (plus the dwell), the task after its last errand. There is
no station exclusivity: any task may be given to any free robot at any time. `ErrandStream`
holds the tasks in order, read from a LoRR task file (locations mapped to cells by the floor)
or drawn at random (`count` tasks of `errands` goals each, every goal another endpoint cell
than the one before it), and reveals them as LoRR does: `reveal` tasks per robot at once,
one more each time one finishes. `ErrandBoard` is the list of revealed, unassigned tasks in
reveal order. `KivaGoals` is RHCR's kiva model: every robot always has a next goal, drawn
uniformly from the endpoint cells and different from its last one; each goal is a task of
one errand, so goals and tasks are counted alike. Every draw comes from the task stream's
seeded generator.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from whsumo.config import Scenario, TasksConfig
from whsumo.errors import InputError
from whsumo.layout.endpoints import cell_of, goal_cells, location_cells, map_size
from whsumo.layout.floor import Layout
from whsumo.layout.lorr import read_task_file
from whsumo.plan.tasks import Task, TaskState

NO_STATION = -1  # an errand task's pickup: it names cells, not stations


def errand_task(task_id: int, step: int, goals: tuple[int, ...]) -> Task:
    """A task of errands to `goals` (cells, in order), published at `step`."""
    return Task(task_id, step, NO_STATION, None, goals=goals)


def _endpoints(layout: Layout, source: str, key: str, need: int) -> np.ndarray:
    cells = goal_cells(layout)
    if len(cells) < need:
        raise InputError(
            source,
            key,
            f"needs at least {need} endpoint cells (task or working cells) on the floor, "
            f"it has {len(cells)}",
        )
    return np.array(cells, dtype=np.int64)


def _draw_other(rng: np.random.Generator, cells: np.ndarray, last: int | None) -> int:
    """A cell drawn uniformly from `cells` other than `last` (all of them if `last` is none
    of them): one draw over the others, so the stream never loops."""
    if last is None or len(cells) < 2:
        return int(cells[rng.integers(0, len(cells))])
    where = int(np.searchsorted(cells, last))
    if where >= len(cells) or cells[where] != last:
        return int(cells[rng.integers(0, len(cells))])
    pick = int(rng.integers(0, len(cells) - 1))
    return int(cells[pick + (pick >= where)])


class ErrandStream:
    """The errand tasks of a run, in order, revealed `reveal` per robot at once."""

    def __init__(
        self,
        config: TasksConfig,
        layout: Layout,
        rng: np.random.Generator,
        robots: int,
        source: str = "<scenario>",
    ) -> None:
        self.rng = rng
        self.window = max(1, int(config.reveal * robots))  # revealed, unfinished tasks at most
        self.file_tasks: list[tuple[int, ...]] | None = None
        if config.file:
            self.file_tasks = _file_tasks(config.file, layout, config)
            self.count = len(self.file_tasks)
        else:
            self.cells = _endpoints(layout, source, "tasks.model", 2)
            self.count = config.count
            self.errands = config.errands
        self.published = 0

    @property
    def exhausted(self) -> bool:
        return self.published >= self.count

    def reveal(self, step: int, unfinished: int) -> list[Task]:
        """The tasks revealed at `step` while `unfinished` revealed tasks are not finished."""
        n = min(self.window - unfinished, self.count - self.published)
        out = []
        for _ in range(max(0, n)):
            out.append(errand_task(self.published, step, self._goals(self.published)))
            self.published += 1
        return out

    def _goals(self, index: int) -> tuple[int, ...]:
        if self.file_tasks is not None:
            return self.file_tasks[index]
        goals: list[int] = []
        for _ in range(self.errands):
            goals.append(_draw_other(self.rng, self.cells, goals[-1] if goals else None))
        return tuple(goals)


def _file_tasks(path: str, layout: Layout, config: TasksConfig) -> list[tuple[int, ...]]:
    """The tasks of LoRR task file `path` as cells of `layout`."""
    cells, size = location_cells(layout), map_size(layout)
    if cells is None or size is None:
        raise InputError(
            path, "", "a LoRR task file names map locations: it needs a floor read from a map"
        )
    tasks = []
    for number, locations in enumerate(read_task_file(path), start=2):
        if not locations:
            raise InputError(path, f"line {number}", "a task names at least one errand")
        where = f"line {number}"
        tasks.append(tuple(cell_of(cells, size, loc, path, where) for loc in locations))
    if not tasks:
        raise InputError(path, "", "the task file holds no tasks")
    return tasks


def check_task_inputs(layout: Layout, scenario: Scenario) -> None:
    """Read what the task model reads from files against the floor (errands of a LoRR task
    file, enough endpoint cells), as a run would: an `InputError` for the first problem,
    before anything runs (`whsumo validate`, which reads the fleet's start file itself)."""
    tasks = scenario.tasks
    rng = np.random.default_rng(0)  # nothing is drawn: the streams are only built
    if tasks.model == "errands":
        ErrandStream(tasks, layout, rng, scenario.fleet.robots, scenario.source)
    elif tasks.model == "kiva":
        KivaGoals(layout, rng, scenario.source)


class ErrandBoard:
    """The revealed, unassigned errand tasks in reveal order.

    On a two-way floor no cell is ever held (the field's rule). With `exclusive` (a one-way
    floor, whose endpoints are bays) a task holds its goal cells from its assignment until
    its robot has left each for the last time (`release`), and a task waits while another
    holds one of its cells: a robot waiting on a bay's lane cell for the robot inside to
    leave would lock it in (the paper's C3/C4, for cells)."""

    def __init__(self, exclusive: bool = False) -> None:
        self.waiting: list[Task] = []
        self.busy_stations: set[int] = set()  # errands hold no station
        self.exclusive = exclusive
        self.held: set[int] = set()  # goal cells held (exclusive only)
        self.assigned = 0
        self.finished = 0

    def add(self, tasks: list[Task]) -> None:
        self.waiting.extend(tasks)

    def eligible(self) -> Iterator[tuple[Task, int]]:
        """The waiting tasks that may be assigned now, in reveal order: (task, NO_STATION)."""
        claimed: set[int] = set()
        for task in list(self.waiting):
            if self.exclusive:
                if any(c in self.held or c in claimed for c in task.goals):
                    continue
                claimed.update(task.goals)
            yield task, NO_STATION

    def assign(self, task: Task, robot: int, step: int) -> None:
        task.state = TaskState.ASSIGNED
        task.assigned = step
        task.robot = robot
        self.assigned += 1
        if task in self.waiting:  # a kiva goal is its robot's at once, never waiting
            self.waiting.remove(task)
        if self.exclusive:
            self.held.update(task.goals)

    def release(self, cell: int) -> None:
        """A goal cell its robot has left for the last time is free again."""
        self.held.discard(cell)

    def finish(self, task: Task, step: int) -> None:
        task.state = TaskState.FINISHED
        task.finished = step
        self.finished += 1


class KivaGoals:
    """RHCR's kiva model: the next goal of each robot, uniformly from the endpoint cells and
    different from its last one; each goal is a task of one errand, given to its robot."""

    def __init__(self, layout: Layout, rng: np.random.Generator, source: str) -> None:
        self.rng = rng
        self.cells = _endpoints(layout, source, "tasks.model", 2)
        self.published = 0

    @property
    def count(self) -> int:
        """Goals handed out so far (the kiva stream never runs out)."""
        return self.published

    @property
    def exhausted(self) -> bool:
        return False

    def next_goal(
        self, step: int, last: int | None, held: set[int] | frozenset[int] = frozenset()
    ) -> Task:
        """The next goal of a robot whose last goal was `last` (None: it had none yet), none
        of the `held` cells (a one-way floor's bays other robots head for or stand in) when
        any other is left."""
        cells = self.cells
        if held:
            free = cells[~np.isin(cells, np.fromiter(held, dtype=np.int64, count=len(held)))]
            if len(free) > (0 if last is None or last not in free else 1):
                cells = free
        task = errand_task(self.published, step, (_draw_other(self.rng, cells, last),))
        self.published += 1
        return task
