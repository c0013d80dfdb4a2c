"""The warehouse system's books: tasks, services, deliveries, goals, deadlock, termination.

The loop owns a `WarehouseSystem` beside the world (RHCR's `BasicSystem`, LoRR's
`TaskManager`): the books, kept from what the world observed and never from what a controller
believes. Each control step:

1. `open_step(sensed)`: the world's first report says where the robots start (the books
   never ask the scenario); the task model releases tasks (the paper's stream, errands
   revealed `tasks.reveal` per robot, a kiva goal for a robot that has none), and the radio
   link events the world reported are taken in (time offline is not time stuck). The
   released tasks are the `TaskNews` the controller is told with what the world sensed.
2. `take(commands, step)`: the controller's decisions are checked: an assignment of a task
   that is not waiting (or not allowed now: C3/C4), given twice, or given to a robot that
   already has a task or cannot hear, is refused and counted as a planner error, described
   like the world's (`whsumo.engine.move_check`); the robot stations robots go back to are
   noted (a robot on its way back is watched for deadlock).
3. `close_step(sensed)`: where the world saw the robots: a robot observed on its pickup or
   drop station starts its service there, which lasts `sim.service_s` and ends only while
   its link is up (the next order goes over the radio); a robot
   observed on an errand's cell counts a goal and dwells `tasks.dwell_s`; tasks are picked,
   delivered, finished; the stations and cells they held are released once the robot has
   moved off. Every robot with
   a task (or on its way back to a robot station) that made no progress for the planner's
   `deadlock_steps` while connected is deadlocked; a fleet offline as a whole that long is
   stalled. The step's `TaskEvent`s are the `TaskNews` the controller takes in with it.

What a controller answers changes what the world does, never what the books count: every
count the reports read (tasks published and finished, goals reached, waiting and finish
times, the run's outcome) is read here.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Sequence
from enum import Enum

import numpy as np

from whsumo.config import Scenario
from whsumo.layout.floor import Layout
from whsumo.plan.contract import (
    ERRAND_DONE,
    FINISHED,
    GOAL_REACHED,
    LINK_BACK,
    LINK_LOST,
    PICKED,
    REFUSED,
    RELEASED,
    SERVICE_STARTED,
    Commands,
    Sensed,
    StepStatus,
    TaskEvent,
    TaskNews,
    TaskSpec,
)
from whsumo.plan.errands import ErrandBoard, ErrandStream, KivaGoals
from whsumo.plan.robots import progress_after_offline
from whsumo.plan.tasks import Task, TaskBoard, TaskState, TaskStream

DEADLOCK_CHECK_EVERY = 10  # steps between two deadlock checks
STALL_SHARE = 0.9  # of the last deadlock_steps steps with the whole fleet offline: a stall
KEEP = 10  # refused decisions described in the summary

# planner errors of the books (beside the world's `whsumo.engine.move_check` ones)
NOT_WAITING = "task not waiting"
GIVEN_TWICE = "task given twice"
ROBOT_BUSY = "robot not free"
NOT_OFFERED = -2  # no working station: the task is not among those that may be assigned now


class Phase(Enum):
    """A robot as the books see it: what its task asks of it (or nothing)."""

    # singletons: hashed by identity (Enum's own hash is Python code, asked per robot per step)
    __hash__ = object.__hash__

    IDLE = "idle"  # no task
    RETURNING = "returning"  # no task, on its way back to a robot station
    TO_PICKUP = "to_pickup"
    PICKING = "picking"
    TO_WORKING = "to_working"
    DROPPING = "dropping"
    ERRAND = "errand"
    DWELLING = "dwelling"


SERVING = frozenset({Phase.PICKING, Phase.DROPPING})
STAYING = SERVING | {Phase.DWELLING}  # phases that count down where the robot is
NO_CELL = -1  # the goal of a robot whose task asks for no cell now


def spec_of(task: Task) -> TaskSpec:
    """What a controller is told of a released task."""
    return TaskSpec(
        task.id, task.published, task.pickup, task.working, task.working_area, task.goals
    )


class WarehouseSystem:
    """The books of one run (see module doc): the task stream and board, every robot's task
    phase, service timer and progress clock, goals reached, deadlock, stall and `done`.
    Its robots are the world's: their number and start cells come with its first report."""

    def __init__(self, scenario: Scenario, layout: Layout, task_rng: np.random.Generator) -> None:
        self.model = model = scenario.tasks.model
        robots = scenario.fleet.robots
        self.stream: TaskStream | ErrandStream | KivaGoals
        self.board: TaskBoard | ErrandBoard
        if model == "paper":
            self.stream = TaskStream(scenario.tasks, layout, task_rng)
            self.board = TaskBoard(layout)
        elif model == "errands":
            self.stream = ErrandStream(scenario.tasks, layout, task_rng, robots, scenario.source)
            self.board = ErrandBoard(exclusive=not hasattr(layout, "goal_cells"))
        else:
            self.stream = KivaGoals(layout, task_rng, scenario.source)
            self.board = ErrandBoard(exclusive=not hasattr(layout, "goal_cells"))
        self.layout = layout
        self.station_cells = [s.cell for s in layout.stations]
        self.tasks: list[Task] = []
        self._by_id: dict[int, Task] = {}
        self.n = 0  # robots: none until the world's first report (`_start`)
        self.pos: list[int] = []
        self.phase: list[Phase] = []
        self.task: list[Task | None] = []
        self.home: list[int | None] = []  # robot station a returning robot goes to
        self.goal: list[int] = []  # the cell its task (or its way back) asks for next
        self.service_left: list[int] = []
        self.last_progress: list[int] = []
        self.connected: list[bool] = []
        self._started = False
        self._offline_since: dict[int, int] = {}
        step_s = scenario.sim.control_step_s
        self.service_steps = int(np.ceil(scenario.sim.service_s / step_s - 1e-9))
        self.dwell_steps = (
            int(np.ceil(scenario.tasks.dwell_s / step_s - 1e-9)) if model == "errands" else 0
        )
        # a robot done with its errands waits where it is on a two-way floor
        self.wait_in_place = hasattr(layout, "goal_cells")
        self.goals_reached = 0  # errands (kiva goals) reached; the paper's are not counted here
        self.max_steps = scenario.sim.max_steps
        self.step = 0  # the last step closed
        self.deadlock_steps = scenario.planner.deadlock_steps
        self.deadlocked: list[int] = []
        # steps of the last deadlock_steps in which every robot was offline
        self._offline: deque[bool] = deque(maxlen=self.deadlock_steps)
        self.stalled = False
        self.vacating: dict[int, int] = {}  # robot -> working station it has yet to leave
        self.leaving_cell: dict[int, int] = {}  # robot -> held goal cell it has yet to leave
        self.moving = 0  # robots that changed cell in the last step
        self._events: list[TaskEvent] = []
        self._refused: list[TaskEvent] = []  # told with the step's outcome
        self.errors = BookErrors()

    # -- what the loop and the reports read --------------------------------------------------

    @property
    def done(self) -> bool:
        """Every task published and finished (kiva: `sim.max_steps` steps taken)."""
        if self.model == "kiva":
            return self.step >= self.max_steps
        return self.stream.exhausted and self.board.finished == len(self.tasks)

    @property
    def published(self) -> int:
        return self.stream.published

    @property
    def count(self) -> int:
        """The tasks of the run (kiva: the goals handed out so far)."""
        return self.stream.count

    def status(self, status: StepStatus) -> StepStatus:
        """The controller's `status` of the step with the books' task counts in it."""
        board = self.board
        return dataclasses.replace(
            status,
            lost=self.connected.count(False),
            tasks_waiting=len(board.waiting),
            tasks_in_progress=board.assigned - board.finished,
            tasks_finished=board.finished,
            moving=self.moving,
        )

    def describe(self, robot: int, step: int) -> dict:
        """Where a robot is and what its task asks of it (for deadlock reports)."""
        cell = self.pos[robot]
        return {
            "robot": robot,
            "state": self.phase[robot].value,
            "cell": cell,
            "x": int(self.layout.x[cell]),
            "y": int(self.layout.y[cell]),
            "goal": self._target(robot),
            "waiting_steps": step - self.last_progress[robot],
        }

    # -- 1. before the controller plans ------------------------------------------------------

    def open_step(self, sensed: Sensed) -> TaskNews:
        """Release tasks and take in link events for step `sensed.step` (the robots' start
        cells first, from the world's first report): the tasks released, the news the
        controller is told with what the world sensed."""
        if not self._started:
            self._start(sensed.cells)
        step = sensed.step
        self._events = []
        stream = self.stream
        if isinstance(stream, KivaGoals):
            for robot in range(self.n):
                if self.phase[robot] is Phase.IDLE:
                    self._give_goal(robot, step, None)
        else:
            if isinstance(stream, ErrandStream):
                published = stream.reveal(step, len(self.tasks) - self.board.finished)
            else:
                published = stream.publish(step)
            self._add(published)
            self.board.add(published)
            self._events.extend(TaskEvent(step, RELEASED, t.id, spec=spec_of(t)) for t in published)
        self._take_link_events(sensed)
        return TaskNews(tuple(self._events))

    def _start(self, cells: Sequence[int]) -> None:
        """The robots, where the world first saw them: every one idle, with no task."""
        self.pos = [int(c) for c in cells]
        n = self.n = len(self.pos)
        self.phase = [Phase.IDLE] * n
        self.task = [None] * n
        self.home = [None] * n
        self.goal = [NO_CELL] * n
        self.service_left = [0] * n
        self.last_progress = [0] * n
        self.connected = [True] * n
        self._started = True

    def _take_link_events(self, sensed: Sensed) -> None:
        step = sensed.step
        for event in sensed.faults:
            robot = event.robot
            if event.kind == LINK_BACK:
                self.connected[robot] = True
                since = self._offline_since.pop(robot, step)
                self.last_progress[robot] = progress_after_offline(
                    self.last_progress[robot], since, step
                )
            elif event.kind == LINK_LOST:
                self.connected[robot] = False
                self._offline_since[robot] = step

    # -- 2. the controller's decisions -------------------------------------------------------

    def take(self, commands: Commands, step: int) -> None:
        """Check and book the controller's decisions of step `step` (module doc)."""
        for robot, home in commands.homes.items():
            if self.phase[robot] is Phase.RETURNING:
                self.home[robot] = self.goal[robot] = home
        if not commands.assignments:
            return
        board = self.board
        # the tasks that may be assigned now, with their working stations: read in priority
        # order as far as the last one given (all of them only when one is not among them)
        wanted = {task_id for task_id, _, _ in commands.assignments}
        offers: dict[int, int] = {}
        for offer, working in board.eligible():
            offers[offer.id] = working
            wanted.discard(offer.id)
            if not wanted:
                break
        given: set[int] = set()
        for task_id, working, robot in commands.assignments:
            task = self._by_id.get(task_id)
            if task_id in given:
                reason = GIVEN_TWICE
            elif task is None or offers.get(task_id, NOT_OFFERED) != working:
                reason = NOT_WAITING
            elif not self._free(robot):
                reason = ROBOT_BUSY
            else:
                reason = ""
            if reason or task is None:
                cells = [self.pos[robot]] if 0 <= robot < self.n else []
                self.errors.record(step, robot, reason, task_id, cells)
                self._refused.append(TaskEvent(step, REFUSED, task_id, robot, reason=reason))
                continue
            given.add(task_id)
            self.home[robot] = None
            self.task[robot] = task
            if isinstance(board, ErrandBoard):
                board.assign(task, robot, step)
                self._enter(robot, Phase.ERRAND, step)
            else:
                board.assign(task, working, robot, step)
                self._enter(robot, Phase.TO_PICKUP, step)

    def _free(self, robot: int) -> bool:
        return (
            0 <= robot < self.n
            and self.phase[robot] in (Phase.IDLE, Phase.RETURNING)
            and self.connected[robot]
        )

    # -- 3. after the world moved ------------------------------------------------------------

    def close_step(self, sensed: Sensed) -> TaskNews:
        """Take in where the world saw the robots after step `sensed.step` (module doc): the
        step's task events, the news the controller takes in with what the world sensed."""
        t = sensed.step
        self._events, self._refused = self._refused, []
        cells = sensed.cells
        pos = self.pos
        movers = [r for r in range(self.n) if cells[r] != pos[r]]
        pos[:] = cells
        self.step = t
        self.moving = len(movers)
        board = self.board
        for robot in movers:
            self.last_progress[robot] = t
            station = self.vacating.pop(robot, None)
            if station is not None and isinstance(board, TaskBoard):
                board.release(station)
            cell = self.leaving_cell.pop(robot, None)
            if cell is not None and isinstance(board, ErrandBoard):
                board.release(cell)
        phase, goal = self.phase, self.goal
        for robot in range(self.n):
            now = phase[robot]
            if now is Phase.IDLE:
                continue
            if now in STAYING:
                self._serve(robot, now, t)
            elif pos[robot] == goal[robot]:
                self._arrived(robot, now, t)
        if t % DEADLOCK_CHECK_EVERY == 0:
            self.deadlocked = self._deadlocks(t)
        lost = self.connected.count(False)
        # Offline robots never count as deadlocked (no progress is expected of them), so a
        # fleet that is offline as a whole crawls on to max_steps: a fleet that was entirely
        # offline in STALL_SHARE of the last deadlock_steps steps is stalled.
        self._offline.append(lost == self.n)
        self.stalled = (
            len(self._offline) == self._offline.maxlen
            and sum(self._offline) >= STALL_SHARE * self._offline.maxlen
        )
        return TaskNews(tuple(self._events))

    def _arrived(self, robot: int, phase: Phase, t: int) -> None:
        """The world saw the robot on the cell its task (or its way back) asked for."""
        if phase is Phase.RETURNING:
            self.home[robot] = None
            self._enter(robot, Phase.IDLE, t)
        elif phase is Phase.ERRAND:
            self._errand_reached(robot, t)
        else:  # TO_PICKUP, TO_WORKING
            serving = Phase.PICKING if phase is Phase.TO_PICKUP else Phase.DROPPING
            self._enter(robot, serving, t)
            self.service_left[robot] = self.service_steps
            self._tell(t, SERVICE_STARTED, robot)

    def _serve(self, robot: int, phase: Phase, t: int) -> None:
        """One more step of the robot's service (or dwell); over with its link up, it ends."""
        if self.service_left[robot] > 0:
            self.service_left[robot] -= 1
        if self.service_left[robot] == 0 and self.connected[robot]:
            if phase is Phase.DWELLING:
                self._errand_done(robot, t)
            else:
                self._service_done(robot, t)

    def _service_done(self, robot: int, t: int) -> None:
        task = self._task(robot)
        if self.phase[robot] is Phase.PICKING:
            task.picked = t
            task.state = TaskState.PICKED
            self._enter(robot, Phase.TO_WORKING, t)
            self._tell(t, PICKED, robot)
            return
        board = self.board
        if not isinstance(board, TaskBoard) or task.working is None:
            raise RuntimeError(f"task {task.id} is delivered without a working station")
        # its working station stays held until the robot has left the bay
        board.finish(task, t, keep_working=True)
        self.vacating[robot] = task.working
        self.task[robot] = None
        self._enter(robot, Phase.RETURNING, t)
        self._tell(t, FINISHED, robot, task)

    def _errand_reached(self, robot: int, t: int) -> None:
        task = self._task(robot)
        task.errands_done += 1
        self.goals_reached += 1
        if task.picked is None:  # its first errand: what the paper calls picked up
            task.picked = t
        self._tell(t, GOAL_REACHED, robot)
        if self.dwell_steps == 0 and self.connected[robot]:
            self._errand_done(robot, t)
            return
        self._enter(robot, Phase.DWELLING, t)
        self.service_left[robot] = self.dwell_steps

    def _errand_done(self, robot: int, t: int) -> None:
        task = self._task(robot)
        board = self.board
        if not isinstance(board, ErrandBoard):
            raise RuntimeError(f"task {task.id} has errands but the paper's board")
        done = task.errands_done
        here = task.goals[done - 1]
        if board.exclusive and here not in task.goals[done:]:
            self.leaving_cell[robot] = here  # held until the robot has moved off it
        if done < len(task.goals):
            self._enter(robot, Phase.ERRAND, t)
            self._tell(t, ERRAND_DONE, robot)
            return
        board.finish(task, t)
        self.task[robot] = None
        self._tell(t, FINISHED, robot, task)
        if isinstance(self.stream, KivaGoals):
            self._give_goal(robot, t, here)
        elif self.wait_in_place:
            self._enter(robot, Phase.IDLE, t)
        else:  # a one-way floor: back to a robot station
            self._enter(robot, Phase.RETURNING, t)

    def _give_goal(self, robot: int, step: int, last: int | None) -> None:
        """Kiva: the robot's next goal, a task of its own from now."""
        board = self.board
        stream = self.stream
        if not isinstance(board, ErrandBoard) or not isinstance(stream, KivaGoals):
            raise RuntimeError("a kiva goal without kiva's stream and board")
        task = stream.next_goal(step, last, board.held)
        self._add([task])
        board.assign(task, robot, step)
        self.task[robot] = task
        self._enter(robot, Phase.ERRAND, step)
        self._events.append(TaskEvent(step, RELEASED, task.id, robot, spec=spec_of(task)))

    def _deadlocks(self, t: int) -> list[int]:
        limit = self.deadlock_steps
        return [
            r
            for r in range(self.n)
            if self.phase[r] is not Phase.IDLE
            and self.connected[r]
            and t - self.last_progress[r] > limit
        ]

    # -- helpers -----------------------------------------------------------------------------

    def _add(self, tasks: list[Task]) -> None:
        self.tasks.extend(tasks)
        for task in tasks:
            self._by_id[task.id] = task

    def _enter(self, robot: int, phase: Phase, t: int) -> None:
        """The robot's phase is `phase` from step `t` (progress), its goal cell with it."""
        self.phase[robot] = phase
        self.last_progress[robot] = t
        goal = self._target(robot)
        self.goal[robot] = NO_CELL if goal is None else goal

    def _task(self, robot: int) -> Task:
        task = self.task[robot]
        if task is None:
            raise RuntimeError(f"robot {robot} is {self.phase[robot].value} without a task")
        return task

    def _target(self, robot: int) -> int | None:
        """The cell the robot's task (or its way back) asks it to reach next."""
        phase, task = self.phase[robot], self.task[robot]
        if phase is Phase.RETURNING:
            return self.home[robot]
        if task is None:
            return None
        if phase in (Phase.TO_PICKUP, Phase.PICKING):
            return self.station_cells[task.pickup]
        if phase in (Phase.TO_WORKING, Phase.DROPPING) and task.working is not None:
            return self.station_cells[task.working]
        if phase is Phase.DWELLING:
            return task.goals[task.errands_done - 1]
        if task.goals and task.errands_done < len(task.goals):
            return task.goals[task.errands_done]
        return None

    def _tell(self, step: int, kind: str, robot: int, task: Task | None = None) -> None:
        task = task if task is not None else self._task(robot)
        self._events.append(TaskEvent(step, kind, task.id, robot))


class BookErrors:
    """The controller's decisions the books refused: a count and the first `KEEP` described
    (step, robot, what, the robot's cell, task), as the world describes the moves it
    refused."""

    def __init__(self) -> None:
        self.count = 0
        self.first: list[dict] = []

    def record(self, step: int, robot: int, what: str, task: int, cells: list[int]) -> None:
        self.count += 1
        if len(self.first) < KEEP:
            error = {"step": step, "robot": int(robot), "what": what, "cells": cells}
            self.first.append({**error, "task": int(task)})
