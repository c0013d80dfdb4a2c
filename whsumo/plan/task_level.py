"""The task level (paper, IV.A): the controller's beliefs of tasks and fleet, allocation, heat.

The warehouse system keeps the books (`whsumo.engine.books`): it releases the tasks, times the
services, records pickups, deliveries and goals, and decides deadlock and the run's end. The
task level learns what happened to tasks from the `TaskEvent`s in what it observes and keeps
its own record of them (the task board as it believes it, every robot's life-cycle state);
it decides only what a warehouse control system decides. Once per control step, centrally:
the released tasks go onto its task board (C3/C4 decide which may be assigned), the radio
link events the world reported are taken in (K-step closures), the heat map h and the
abnormal-robot map l are computed from where the robots are, and every task the allocation
policy assigns goes to its robot (and to the books, as a decision they check). After the
world has moved, the robots whose service started, ended or whose task finished go on as the
books say (C5: a robot that delivered takes its next task or returns to a free robot
station, which it tells the books). Where the robots start it learns from the world's first
report, as the books do: the scenario says it to the world's builder alone.

The scenario's task model (`tasks.model`) says what a task is. "paper": the above. "errands"
(the League of Robot Runners): tasks are ordered goal cells, revealed `tasks.reveal` per robot
at once (one more when one finishes) and allocated like the paper's, with no station held; a
robot reaching its errand's cell counts a goal, stays `tasks.dwell_s`, and goes on to the next
errand, or waits where it is once its task is done. "kiva" (RHCR): every robot always has a
next goal of its own, drawn at random (`whsumo.plan.errands.KivaGoals`), and the run is done at
`sim.max_steps`. Goals reached are counted apart from tasks finished (`goals_reached`).

Both controllers (the paper's `HierarchicalController` and the SUMO-routing baseline) share
this part; they differ in how robots are brought to their goals (`set_goal`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from whsumo.config import Scenario
from whsumo.layout.endpoints import goal_cells
from whsumo.layout.floor import Layout
from whsumo.plan.allocation import Allocator, NearestFreeRobot
from whsumo.plan.answers import checked_allocations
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
    Observation,
    StepStatus,
    TaskEvent,
    TaskSpec,
)
from whsumo.plan.errands import ErrandBoard
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.heat import abnormal_map, heat_map
from whsumo.plan.make_way import Ways
from whsumo.plan.redundancy import KStepRedundancy
from whsumo.plan.robots import (
    MOVING_STATES,
    UNSEEN,
    Fleet,
    RobotState,
    progress_after_offline,
)
from whsumo.plan.tasks import Task, TaskBoard, TaskState
from whsumo.plan.views import TaskView

# robots of the field's models that stand still where they are (see `standing_cells`)
STANDING_STATES = frozenset({RobotState.IDLE, RobotState.DWELLING})


def task_of(spec: TaskSpec) -> Task:
    """The controller's own record of a task the books released."""
    return Task(
        spec.id, spec.published, spec.pickup, spec.working, spec.working_area, goals=spec.goals
    )


class TaskLevel:
    """The task board and the fleet as the controller believes them, allocation, the
    robots' life cycle as the books' task events drive it, and the heat map."""

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        floor: FloorIndex,
        allocator: Allocator | None = None,
        *,
        through_stations: bool = False,
    ) -> None:
        self.floor = floor
        # Robots drive through robot stations on their way (a joint planner's routes go
        # through any cell): a station only a robot on its way stands in is not taken.
        self.through_stations = through_stations
        self.layout = layout
        self.model = model = scenario.tasks.model
        self.board: TaskBoard | ErrandBoard
        if model == "paper":
            self.board = TaskBoard(layout)
        else:
            self.board = ErrandBoard(exclusive=not hasattr(layout, "goal_cells"))
        self.assignments: list[tuple[int, int, int]] = []  # this step's: for the books
        self.leaving_cell: dict[int, int] = {}  # robot -> held goal cell it has yet to leave
        self.tasks: list[Task] = []
        # where the robots are is known from the world's first report (`publish`)
        self.fleet = Fleet([UNSEEN] * scenario.fleet.robots)
        self._placed = False
        self.goals_reached = 0  # errands (kiva goals) reached, as the books told
        self.step = 0  # the last step taken in (`update`)
        # Where a robot done with its errands goes: nowhere on a two-way floor (it waits, and
        # moves aside when an errand needs its cell), a robot station on a one-way one.
        self.wait_in_place = hasattr(layout, "goal_cells")
        self.stands_in_aisles = self.wait_in_place and model != "paper"
        self._waiting_set = False  # errands on a two-way floor: the fleet starts WAITING
        self._endpoint_cells = frozenset(goal_cells(layout)) if model != "paper" else frozenset()
        self._ways = Ways(floor.succ) if self.stands_in_aisles else None
        self.allocator = allocator if allocator is not None else NearestFreeRobot()
        self.redundancy = KStepRedundancy(floor.exitways, floor.sector_of, scenario.planner.k)
        self.delayed_prev = np.zeros(self.fleet.n, dtype=bool)
        self.heat = np.zeros(floor.n_sectors)
        self.lost_map = np.zeros(floor.n_sectors)
        self.vacating: dict[int, int] = {}  # robot -> working station it has yet to leave
        self._taken: np.ndarray | None = None  # see `_taken_stations`
        self.set_goal: Callable[[int, int], None] = self._goal_only
        self.link_back: Callable[[int], None] = lambda robot: None

    # -- before the move ---------------------------------------------------------------------

    def publish(self, observation: Observation) -> None:
        """The tasks the books released at the start of the step: onto the board, or, a
        kiva goal, to its robot at once. The first observation places the fleet: each robot
        starts where the world first saw it."""
        step = observation.step
        if not self._placed:
            self._place(observation.sensed.cells)
        self.assignments = []
        if self.model == "errands" and self.wait_in_place and not self._waiting_set:
            self._waiting_set = True  # in the aisles: they make way
            for robot in range(self.fleet.n):
                if self.fleet.state[robot] is RobotState.IDLE:
                    self._wait(robot, step)
        published = []
        for event in observation.tasks.events:
            if event.kind != RELEASED or event.spec is None:
                continue
            task = task_of(event.spec)
            if event.robot >= 0:  # kiva: the robot's own goal
                self._give_goal(event.robot, task, step)
            else:
                published.append(task)
        self.tasks.extend(published)
        self.board.add(published)

    def _place(self, cells: Sequence[int]) -> None:
        """The fleet where the world first saw it (each robot holds the cell it starts in)."""
        fleet = self.fleet
        if len(cells) != fleet.n:
            raise ValueError(
                f"the world reports {len(cells)} robots, the scenario has {fleet.n} (fleet.robots)"
            )
        fleet.place([int(c) for c in cells])
        self._placed = True

    def homes(self) -> dict[int, int]:
        """The robot station each robot on its way back is to park in (for the books)."""
        fleet = self.fleet
        return {
            r: home
            for r, (state, home) in enumerate(zip(fleet.state, fleet.home, strict=True))
            if state is RobotState.RETURNING and home is not None
        }

    def take_link_events(self, observation: Observation) -> None:
        """Reconnections and link losses the world reported, in the order they happened."""
        step = observation.step
        fleet = self.fleet
        sensed = observation.sensed
        for event in sensed.faults:
            robot = event.robot
            if event.kind == LINK_BACK:
                fleet.connected[robot] = True
                since = self.redundancy.back(robot, step)
                fleet.last_progress[robot] = progress_after_offline(
                    fleet.last_progress[robot], since, step
                )
                self.link_back(robot)
            elif event.kind == LINK_LOST:
                fleet.connected[robot] = False
                self.redundancy.lost(
                    robot,
                    step,
                    fleet.last_plan[robot],
                    fleet.pos[robot],
                    sensed.authority.get(robot, ()),
                )

    def heat_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """(h, l): robots per sector (idle ones excluded) and abnormal robots per sector, each
        over the sector's capacity."""
        fleet = self.fleet
        sectors = self.floor.sector_of_np[np.array(fleet.pos)]
        counted = np.array([s is not RobotState.IDLE for s in fleet.state])
        abnormal = self.delayed_prev | ~np.array(fleet.connected)
        capacity = self.floor.capacity
        self.heat = heat_map(sectors, counted, capacity)
        self.lost_map = abnormal_map(sectors, abnormal, capacity)
        return self.heat, self.lost_map

    def allocate(self, step: int) -> None:
        """Give the tasks C3 allows to free robots, as the allocation policy decides."""
        if self.model == "kiva":  # every robot has its own goal, always
            return
        fleet = self.fleet
        free_at = {fleet.pos[r]: r for r in range(fleet.n) if fleet.is_free(r)}
        offered: dict[int, tuple[TaskView, int, Task]] = {}

        def offers():
            # A frozen view of each task: the allocator answers with it, the board's task
            # stays the controller's to change.
            for task, working in self.board.eligible():
                view = TaskView.of(task)
                offered[task.id] = (view, working, task)
                yield view, working

        answer = self.allocator.allocate(offers(), free_at, self.floor)
        for task, working, robot in checked_allocations(
            self.allocator, answer, offered, fleet.n, fleet.is_free
        ):
            board = self.board
            self.assignments.append((task.id, working, robot))
            if isinstance(board, ErrandBoard):
                board.assign(task, robot, step)
                self._start_errands(robot, task, step)
                continue
            board.assign(task, working, robot, step)
            fleet.home[robot] = None  # leaves (or gives up) its robot station
            fleet.set_task(robot, task)
            fleet.advance(robot, RobotState.TO_PICKUP, step)
            self.set_goal(robot, self.floor.station_cells[task.pickup])

    def standing_cells(self) -> frozenset[int]:
        """The cells of robots that stand still on a two-way floor (idle, dwelling): the
        motion level plans around them (a waiting robot is planned, last: it makes way). On
        the paper's floors robots stand still only in bays, which no path passes."""
        if not self.stands_in_aisles:
            return frozenset()
        fleet = self.fleet
        return frozenset(fleet.pos[r] for r in range(fleet.n) if fleet.state[r] in STANDING_STATES)

    def _give_goal(self, robot: int, task: Task, step: int) -> None:
        """Kiva: `task`, the robot's next goal, is its own from now."""
        board = self.board
        if not isinstance(board, ErrandBoard):
            raise RuntimeError("a kiva goal on the paper's board")
        self.tasks.append(task)
        board.assign(task, robot, step)
        self._start_errands(robot, task, step)

    def _start_errands(self, robot: int, task: Task, step: int) -> None:
        fleet = self.fleet
        fleet.home[robot] = None
        fleet.set_task(robot, task)
        fleet.advance(robot, RobotState.ERRAND, step)
        self.set_goal(robot, task.goals[0])

    def _goal_only(self, robot: int, goal: int) -> None:
        self.fleet.goal[robot] = goal

    # -- after the move ----------------------------------------------------------------------

    def update(
        self, outcome: Observation, release: Callable[[list[int]], None] | None = None
    ) -> StepStatus:
        """Take in where the world moved the robots in step `outcome.step` and what the books
        say happened to their tasks: releases (through `release`, with the new cells),
        services started and ended, errands, tasks finished; then robots in the way of an
        errand make way."""
        step = outcome.step
        sensed = outcome.sensed
        fleet = self.fleet
        cells = sensed.cells
        pos = fleet.pos
        movers = [r for r in range(fleet.n) if cells[r] != pos[r]]
        pos[:] = cells
        self.step = step
        if release is not None:
            release(pos)
        news: dict[int, list[TaskEvent]] = {}
        for event in outcome.tasks.events:
            if event.robot >= 0 and event.kind != REFUSED:
                news.setdefault(event.robot, []).append(event)
        self._arrivals(step, movers, news)
        if self.model == "errands" and self.wait_in_place:
            self._clear_errand_cells(step)
        active = np.array([s is not RobotState.IDLE for s in fleet.state])
        self.delayed_prev = sensed.delayed & active
        lost = sum(1 for c in fleet.connected if not c)
        board = self.board
        return StepStatus(
            step=step,
            heat=self.heat,
            delayed=int(self.delayed_prev.sum()),
            lost=lost,
            tasks_waiting=len(board.waiting),
            tasks_in_progress=board.assigned - board.finished,
            tasks_finished=board.finished,
            moving=len(movers),
            safety_stops=sensed.safety_stops,
            states=fleet.state_code.copy(),
            tasks=fleet.task_id.copy(),
        )

    def _arrivals(self, t: int, movers: list[int], news: dict[int, list[TaskEvent]]) -> None:
        """Robot by robot, in id order: what the books told of its task (`news`), or, for a
        robot without one, where it got to."""
        fleet = self.fleet
        self._taken = None  # robot stations taken: found at the step's first delivery
        board = self.board
        for robot in movers:
            fleet.last_progress[robot] = t
            station = self.vacating.pop(robot, None)
            if station is not None and isinstance(board, TaskBoard):
                board.release(station)
            cell = self.leaving_cell.pop(robot, None)
            if cell is not None and isinstance(board, ErrandBoard):
                board.release(cell)
        for robot in range(fleet.n):
            state = fleet.state[robot]
            told = news.get(robot)
            if told is not None:
                self._told(robot, told, t)
            elif state is RobotState.WAITING:
                if fleet.pos[robot] != fleet.goal[robot]:  # it made way: it waits where it is
                    self.set_goal(robot, fleet.pos[robot])
            elif state is RobotState.CLEARING or state is RobotState.RETURNING:
                if fleet.pos[robot] == fleet.goal[robot]:
                    if state is RobotState.CLEARING:  # off the cell an errand needs: it waits
                        self._wait(robot, t)
                    else:
                        fleet.advance(robot, RobotState.IDLE, t)
                        fleet.goal[robot] = None

    def _told(self, robot: int, told: list[TaskEvent], t: int) -> None:
        """The robot's task events of the step, in order."""
        fleet = self.fleet
        for i, event in enumerate(told):
            kind = event.kind
            if kind == SERVICE_STARTED:
                state = fleet.state[robot]
                serving = (
                    RobotState.PICKING if state is RobotState.TO_PICKUP else RobotState.DROPPING
                )
                fleet.advance(robot, serving, t)
            elif kind == PICKED:
                self._picked(robot, t)
            elif kind == GOAL_REACHED:
                self._errand_reached(robot, t, dwells=i == len(told) - 1)
            elif kind == ERRAND_DONE:
                self._next_errand(robot, t)
            elif kind == FINISHED:
                if fleet.state[robot] is RobotState.DROPPING:
                    self._delivered(robot, t)
                else:
                    self._errands_finished(robot, t)
            elif kind == RELEASED and event.spec is not None:  # kiva: its next goal
                self._give_goal(robot, task_of(event.spec), t)

    def _clear_errand_cells(self, t: int) -> None:
        """Free robots standing where another robot's errand needs them gone move aside
        (`whsumo.plan.make_way`): on a two-way floor a robot waits where it finished."""
        fleet = self.fleet
        state = fleet.state
        free = (RobotState.WAITING, RobotState.IDLE)
        free_standing = {fleet.pos[r]: r for r in range(fleet.n) if state[r] in free}
        if not free_standing:
            return
        moving = (RobotState.ERRAND, RobotState.CLEARING)
        goal = fleet.goal
        movers = [
            (fleet.pos[r], g, fleet.last_progress[r])
            for r in range(fleet.n)
            if state[r] in moving and (g := goal[r]) is not None
        ]
        ways = self._ways
        if ways is None:
            raise RuntimeError("robots make way only where they stand in the aisles")
        standing = self.standing_cells()
        blockers, needed = ways.in_the_way(free_standing, standing, movers, t)
        if not blockers:
            return
        taken = set(fleet.pos)
        taken.update(
            g
            for r in range(fleet.n)
            if state[r] is RobotState.CLEARING and (g := goal[r]) is not None
        )
        starts = [fleet.pos[robot] for robot in blockers]
        cells = ways.aside(starts, taken, needed, self._endpoint_cells, standing)
        for robot, cell in zip(blockers, cells, strict=True):
            if cell is None:
                continue
            fleet.advance(robot, RobotState.CLEARING, t)
            self.set_goal(robot, cell)

    def _wait(self, robot: int, t: int) -> None:
        """The robot has no task: it waits where it is, and makes way when it is in the way."""
        self.fleet.advance(robot, RobotState.WAITING, t)
        self.set_goal(robot, self.fleet.pos[robot])

    def _errand_reached(self, robot: int, t: int, dwells: bool) -> None:
        """The robot stands on its errand's cell: a goal reached; unless the books end the
        errand at once, it stays for the dwell (and until its link is back: the next errand
        is sent over the radio)."""
        task = self._task(robot)
        task.errands_done += 1
        self.goals_reached += 1
        if task.picked is None:  # its first errand: what the paper calls picked up
            task.picked = t
        if dwells:
            self.fleet.advance(robot, RobotState.DWELLING, t)

    def _leaving(self, robot: int, task: Task) -> None:
        """The goal cell the robot stands on stays held (one-way floors) until it leaves."""
        board = self.board
        if not isinstance(board, ErrandBoard):
            raise RuntimeError(f"task {task.id} has errands but the paper's board")
        done = task.errands_done
        here = task.goals[done - 1]
        if board.exclusive and here not in task.goals[done:]:
            self.leaving_cell[robot] = here  # held until the robot has moved off it

    def _next_errand(self, robot: int, t: int) -> None:
        """On to the task's next errand."""
        task = self._task(robot)
        self._leaving(robot, task)
        self.fleet.advance(robot, RobotState.ERRAND, t)
        self.set_goal(robot, task.goals[task.errands_done])

    def _errands_finished(self, robot: int, t: int) -> None:
        """After its last errand the task is finished: the robot takes its next kiva goal
        (the books' next event of it), or waits where it is, or goes back to a robot
        station."""
        task = self._task(robot)
        self._leaving(robot, task)
        board = self.board
        if isinstance(board, ErrandBoard):
            board.finish(task, t)
        self.fleet.set_task(robot, None)
        if self.model == "kiva":
            return
        if self.wait_in_place:
            self._wait(robot, t)
            return
        # a one-way floor: a robot left on a lane would block it; back to a robot station
        self._return_home(robot, t)

    def _picked(self, robot: int, t: int) -> None:
        task = self._task(robot)
        working = task.working
        if working is None:  # chosen from its working area when the task was assigned
            raise RuntimeError(f"task {task.id} is served without a working station")
        task.picked = t
        task.state = TaskState.PICKED
        self.fleet.advance(robot, RobotState.TO_WORKING, t)
        self.set_goal(robot, self.floor.station_cells[working])

    def _delivered(self, robot: int, t: int) -> None:
        # The next task for this working station may not be sent here before this robot has
        # left the bay: a robot waiting at the bay's lane cell would lock it in.
        task = self._task(robot)
        board = self.board
        if not isinstance(board, TaskBoard) or task.working is None:
            raise RuntimeError(f"task {task.id} is delivered on an errand board")
        board.finish(task, t, keep_working=True)
        self.vacating[robot] = task.working
        self.fleet.set_task(robot, None)
        self._return_home(robot, t)

    def _task(self, robot: int) -> Task:
        task = self.fleet.task[robot]
        if task is None:
            raise RuntimeError(f"robot {robot} is told of a task it does not have")
        return task

    def _return_home(self, robot: int, t: int) -> None:
        """Send the robot back to the free robot station nearest it, taken for it from now."""
        fleet = self.fleet
        taken = self._taken_stations()
        home = self._free_robot_station(fleet.pos[robot], taken)
        taken[np.searchsorted(self.floor.robot_station_array, home)] = True
        fleet.home[robot] = home
        fleet.advance(robot, RobotState.RETURNING, t)
        self.set_goal(robot, home)

    def _taken_stations(self) -> np.ndarray:
        """Which robot stations are taken, as a mask over `floor.robot_station_array`: reserved,
        or a robot still stands in it. Found once per step, at its first delivery, and kept up to
        date as the step's returning robots reserve theirs (nothing else changes within the
        step: a delivering robot holds no station). Found at every delivery instead, it cost
        two walks over the fleet per delivery: the fleet's square per step."""
        if self._taken is None:
            floor, fleet = self.floor, self.fleet
            stations = floor.robot_station_array
            cells = [h for h in fleet.home if h is not None]
            station_cells = floor.robot_station_cells
            if self.through_stations:
                cells += [
                    p
                    for p, state in zip(fleet.pos, fleet.state, strict=True)
                    if p in station_cells and state not in MOVING_STATES
                ]
            else:
                cells += [p for p in fleet.pos if p in station_cells]
            held = np.array(cells, dtype=np.int64)
            index = np.minimum(np.searchsorted(stations, held), len(stations) - 1)
            self._taken = np.zeros(len(stations), dtype=bool)
            self._taken[index[stations[index] == held]] = True
        return self._taken

    def _free_robot_station(self, cell: int, taken: np.ndarray) -> int:
        """The free robot station nearest to `cell` (C5: where a robot that delivered goes).

        Nearest by floor distance (|dx| + |dy|), ties to the lowest cell, over all robot
        stations with numpy each time: a road search per delivery cost more than the rest of the
        step at 1000 robots, and an order kept per working station held 1.5 GB at 10,000; a
        returning robot is free for the next task anyway, so the choice is not critical.
        `taken` masks the stations reserved or occupied.
        """
        x, y = self.layout.x, self.layout.y
        stations = self.floor.robot_station_array
        distance = (np.abs(x[stations] - x[cell]) + np.abs(y[stations] - y[cell])).astype(float)
        distance[taken] = np.inf
        nearest = int(np.argmin(distance))  # the first of equals: stations are sorted by cell
        if distance[nearest] == np.inf:
            raise RuntimeError(f"no free robot station for robot leaving cell {cell}")
        return int(stations[nearest])


class TaskLevelController:
    """What every controller of whsumo's shares (the paper's, the joint one, the SUMO-routing
    baseline): the floor index, the task level and its fleet, and its decisions on tasks as
    the books receive them (`decided`)."""

    name = "whsumo"

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        allocator: Allocator | None = None,
        *,
        through_stations: bool = False,
    ) -> None:
        self.floor = floor = FloorIndex(layout)
        self.task_level = TaskLevel(
            scenario, layout, floor, allocator, through_stations=through_stations
        )
        self.fleet = self.task_level.fleet

    @property
    def tasks(self) -> list[Task]:
        """The tasks as the controller believes them (the books' are `WarehouseSystem.tasks`)."""
        return self.task_level.tasks

    @property
    def board(self) -> TaskBoard | ErrandBoard:
        """The task board as the controller believes it."""
        return self.task_level.board

    def decided(
        self,
        plans: Mapping[int, Sequence[int]] | None = None,
        entryways: Mapping[int, int] | None = None,
        park_at: Mapping[int, int] | None = None,
    ) -> Commands:
        """The step's commands, with the task level's decisions for the books in them."""
        return Commands(
            plans=plans if plans is not None else {},
            entryways=entryways if entryways is not None else {},
            park_at=park_at if park_at is not None else {},
            assignments=tuple(self.task_level.assignments),
            homes=self.task_level.homes(),
        )
