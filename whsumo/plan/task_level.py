"""The task level (paper, IV.A): tasks, the fleet's life cycle, allocation, the heat map.

Once per control step, centrally: new tasks are published onto the task board (C3/C4 decide
which may be assigned), the radio link events the world reported are taken in (K-step
closures), the heat map h and the abnormal-robot map l are computed from where the robots are,
and every task the allocation policy assigns goes to its robot. After the world has moved, the
robots that reached their goals start their service (pick, drop), robots done with a service
go on (C5: a robot that delivered takes its next task or returns to a free robot station), and
robots that made no progress for `deadlock_steps` while connected are reported as deadlocked.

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

from collections import deque
from collections.abc import Callable

import numpy as np

from whsumo.config import Scenario
from whsumo.layout.endpoints import goal_cells, start_cells
from whsumo.layout.floor import Layout
from whsumo.plan.allocation import Allocator, NearestFreeRobot
from whsumo.plan.answers import checked_allocations
from whsumo.plan.contract import LINK_BACK, LINK_LOST, Observation, StepStatus
from whsumo.plan.errands import ErrandBoard, ErrandStream, KivaGoals
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.heat import abnormal_map, heat_map
from whsumo.plan.make_way import Ways
from whsumo.plan.redundancy import KStepRedundancy
from whsumo.plan.robots import MOVING_STATES, SERVICE_STATES, Fleet, RobotState
from whsumo.plan.tasks import Task, TaskBoard, TaskState, TaskStream

# the states `_field_arrival` takes in after a move (WAITING robots have nothing to take in)
FIELD_STATES = frozenset(
    {RobotState.ERRAND, RobotState.DWELLING, RobotState.CLEARING, RobotState.WAITING}
)
# robots of the field's models that stand still where they are (see `standing_cells`)
STANDING_STATES = frozenset({RobotState.IDLE, RobotState.DWELLING})
DEADLOCK_CHECK_EVERY = 10  # steps between two deadlock checks
STALL_SHARE = 0.9  # of the last deadlock_steps steps with the whole fleet offline: a stall


class TaskLevel:
    """Task stream and board, the fleet's state, allocation, services and the heat map."""

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        floor: FloorIndex,
        task_rng: np.random.Generator,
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
        self.leaving_cell: dict[int, int] = {}  # robot -> held goal cell it has yet to leave
        self.tasks: list[Task] = []
        self.fleet = Fleet(start_cells(layout, scenario))
        step_s = scenario.sim.control_step_s
        # errands stay on their cells this long; kiva goals have no dwell
        self.dwell_steps = (
            int(np.ceil(scenario.tasks.dwell_s / step_s - 1e-9)) if model == "errands" else 0
        )
        self.goals_reached = 0  # errands (kiva goals) reached; the paper's are not counted here
        self.max_steps = scenario.sim.max_steps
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
        self.service_steps = int(
            np.ceil(scenario.sim.service_s / scenario.sim.control_step_s - 1e-9)
        )
        self.deadlock_steps = scenario.planner.deadlock_steps
        self.delayed_prev = np.zeros(self.fleet.n, dtype=bool)
        self.deadlocked: list[int] = []
        # Steps of the last deadlock_steps in which every robot was offline (see `update`).
        self._offline: deque[bool] = deque(maxlen=self.deadlock_steps)
        self.stalled = False
        self.heat = np.zeros(floor.n_sectors)
        self.lost_map = np.zeros(floor.n_sectors)
        self.vacating: dict[int, int] = {}  # robot -> working station it has yet to leave
        self._taken: np.ndarray | None = None  # see `_taken_stations`
        self.set_goal: Callable[[int, int], None] = self._goal_only
        self.link_back: Callable[[int], None] = lambda robot: None

    @property
    def done(self) -> bool:
        """Every task published and finished (kiva: `sim.max_steps` steps taken)."""
        if self.model == "kiva":
            return self.step >= self.max_steps
        return self.stream.exhausted and self.board.finished == len(self.tasks)

    # -- before the move ---------------------------------------------------------------------

    def publish(self, step: int) -> None:
        """New tasks: the paper's stream, the errands revealed, or a first kiva goal for each
        robot that has none yet."""
        stream = self.stream
        if isinstance(stream, KivaGoals):
            fleet = self.fleet
            for robot in range(fleet.n):
                if fleet.state[robot] is RobotState.IDLE:
                    goal = stream.next_goal(step, None, self._held_cells())
                    self._give_goal(robot, goal, step)
            return
        if isinstance(stream, ErrandStream):
            if self.wait_in_place and not self._waiting_set:  # in the aisles: they make way
                self._waiting_set = True
                for robot in range(self.fleet.n):
                    if self.fleet.state[robot] is RobotState.IDLE:
                        self._wait(robot, step)
            published = stream.reveal(step, len(self.tasks) - self.board.finished)
        else:
            published = stream.publish(step)
        self.tasks.extend(published)
        self.board.add(published)

    def take_link_events(self, observation: Observation) -> None:
        """Reconnections and link losses the world reported, in the order they happened."""
        step = observation.step
        fleet = self.fleet
        for event in observation.events:
            robot = event.robot
            if event.kind == LINK_BACK:
                fleet.connected[robot] = True
                # time offline is not time stuck: the clock of its progress stood still meanwhile
                since = self.redundancy.back(robot, step)
                if fleet.last_progress[robot] < since:
                    fleet.last_progress[robot] += step - since
                self.link_back(robot)
            elif event.kind == LINK_LOST:
                fleet.connected[robot] = False
                self.redundancy.lost(
                    robot,
                    step,
                    fleet.last_plan[robot],
                    fleet.pos[robot],
                    observation.authority.get(robot, ()),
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
        offered: dict[int, tuple[Task, int]] = {}

        def offers():
            for task, working in self.board.eligible():
                offered[task.id] = (task, working)
                yield task, working

        answer = self.allocator.allocate(offers(), free_at, self.floor)
        for task, working, robot in checked_allocations(
            self.allocator, answer, offered, fleet.n, fleet.is_free
        ):
            board = self.board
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

    def _held_cells(self) -> set[int]:
        """Goal cells held on a one-way floor (kiva draws its next goal elsewhere)."""
        board = self.board
        return board.held if isinstance(board, ErrandBoard) else set()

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
        """Take in where the world moved the robots in step `outcome.step`: releases (through
        `release`, with the new cells), arrivals, services, deadlocks."""
        step = outcome.step
        fleet = self.fleet
        cells = outcome.cells
        pos = fleet.pos
        movers = [r for r in range(fleet.n) if cells[r] != pos[r]]
        pos[:] = cells
        self.step = step
        if release is not None:
            release(pos)
        self._arrivals_and_service(step, movers)
        active = np.array([s is not RobotState.IDLE for s in fleet.state])
        self.delayed_prev = outcome.delayed & active
        if step % DEADLOCK_CHECK_EVERY == 0:
            self.deadlocked = self._deadlocks(step)
        lost = sum(1 for c in fleet.connected if not c)
        # Offline robots never count as deadlocked (no progress is expected of them), so a
        # fleet that is offline as a whole crawls on to max_steps: a fleet that was entirely
        # offline in STALL_SHARE of the last deadlock_steps steps is stalled.
        self._offline.append(lost == fleet.n)
        self.stalled = (
            len(self._offline) == self._offline.maxlen
            and sum(self._offline) >= STALL_SHARE * self._offline.maxlen
        )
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
            safety_stops=outcome.safety_stops,
            states=fleet.state_code.copy(),
            tasks=fleet.task_id.copy(),
        )

    def _arrivals_and_service(self, t: int, movers: list[int]) -> None:
        self._arrivals(t, movers)
        if self.model == "errands" and self.wait_in_place:
            self._clear_errand_cells(t)

    def _arrivals(self, t: int, movers: list[int]) -> None:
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
            if state in FIELD_STATES:
                self._field_arrival(robot, state, t)
                continue
            if state in MOVING_STATES and fleet.pos[robot] == fleet.goal[robot]:
                if state is RobotState.TO_PICKUP:
                    fleet.advance(robot, RobotState.PICKING, t)
                    fleet.service_left[robot] = self.service_steps
                elif state is RobotState.TO_WORKING:
                    fleet.advance(robot, RobotState.DROPPING, t)
                    fleet.service_left[robot] = self.service_steps
                else:
                    fleet.advance(robot, RobotState.IDLE, t)
                    fleet.goal[robot] = None
            elif state in SERVICE_STATES:
                if fleet.service_left[robot] > 0:
                    fleet.service_left[robot] -= 1
                if fleet.service_left[robot] == 0 and fleet.connected[robot]:
                    self._service_done(robot, t)

    def _field_arrival(self, robot: int, state: RobotState, t: int) -> None:
        """A robot of the field's task models after the move: an errand's cell reached, a
        dwell counted down, a cell cleared."""
        fleet = self.fleet
        if state is RobotState.WAITING:
            if fleet.pos[robot] != fleet.goal[robot]:  # it made way: it waits where it is now
                self.set_goal(robot, fleet.pos[robot])
        elif state is RobotState.DWELLING:
            if fleet.service_left[robot] > 0:
                fleet.service_left[robot] -= 1
            if fleet.service_left[robot] == 0 and fleet.connected[robot]:
                self._errand_done(robot, t)
        elif fleet.pos[robot] == fleet.goal[robot]:
            if state is RobotState.ERRAND:
                self._errand_reached(robot, t)
            else:  # CLEARING: off the cell an errand needs, it waits here
                self._wait(robot, t)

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

    def _errand_reached(self, robot: int, t: int) -> None:
        """The robot stands on its errand's cell: a goal reached; it stays for the dwell (and
        until its link is back: the next errand is sent over the radio)."""
        fleet = self.fleet
        task = fleet.task[robot]
        if task is None:
            raise RuntimeError(f"robot {robot} reaches an errand without a task")
        task.errands_done += 1
        self.goals_reached += 1
        if task.picked is None:  # its first errand: what the paper calls picked up
            task.picked = t
        if self.dwell_steps == 0 and fleet.connected[robot]:
            self._errand_done(robot, t)
            return
        fleet.advance(robot, RobotState.DWELLING, t)
        fleet.service_left[robot] = self.dwell_steps

    def _errand_done(self, robot: int, t: int) -> None:
        """On to the task's next errand; after its last the task is finished, and the robot
        takes its next kiva goal or waits where it is."""
        fleet = self.fleet
        task = fleet.task[robot]
        if task is None:
            raise RuntimeError(f"robot {robot} ends an errand without a task")
        board = self.board
        if not isinstance(board, ErrandBoard):
            raise RuntimeError(f"task {task.id} has errands but the paper's board")
        done = task.errands_done
        here = task.goals[done - 1]
        if board.exclusive and here not in task.goals[done:]:
            self.leaving_cell[robot] = here  # held until the robot has moved off it
        if done < len(task.goals):
            fleet.advance(robot, RobotState.ERRAND, t)
            self.set_goal(robot, task.goals[done])
            return
        board.finish(task, t)
        fleet.set_task(robot, None)
        if isinstance(self.stream, KivaGoals):
            self._give_goal(robot, self.stream.next_goal(t, here, self._held_cells()), t)
            return
        if self.wait_in_place:
            self._wait(robot, t)
            return
        # a one-way floor: a robot left on a lane would block it; back to a robot station
        self._return_home(robot, t)

    def _service_done(self, robot: int, t: int) -> None:
        fleet = self.fleet
        task = fleet.task[robot]
        if task is None:
            raise RuntimeError(f"robot {robot} ends a service without a task")
        working = task.working
        if working is None:  # chosen from its working area when the task was assigned
            raise RuntimeError(f"task {task.id} is served without a working station")
        if fleet.state[robot] is RobotState.PICKING:
            task.picked = t
            task.state = TaskState.PICKED
            fleet.advance(robot, RobotState.TO_WORKING, t)
            self.set_goal(robot, self.floor.station_cells[working])
            return
        # The next task for this working station may not be sent here before this robot has
        # left the bay: a robot waiting at the bay's lane cell would lock it in.
        board = self.board
        if not isinstance(board, TaskBoard):
            raise RuntimeError(f"task {task.id} is delivered on an errand board")
        board.finish(task, t, keep_working=True)
        self.vacating[robot] = working
        fleet.set_task(robot, None)
        self._return_home(robot, t)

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

    def _deadlocks(self, t: int) -> list[int]:
        fleet = self.fleet
        limit = self.deadlock_steps
        return [
            r
            for r in range(fleet.n)
            if fleet.state[r] is not RobotState.IDLE
            and fleet.state[r] is not RobotState.WAITING
            and fleet.state[r] is not RobotState.CLEARING
            and fleet.connected[r]
            and t - fleet.last_progress[r] > limit
        ]

    def describe(self, robot: int, step: int) -> dict:
        """Where a robot is and what it is doing (for deadlock reports)."""
        fleet = self.fleet
        cell = fleet.pos[robot]
        return {
            "robot": robot,
            "state": fleet.state[robot].value,
            "cell": cell,
            "x": int(self.layout.x[cell]),
            "y": int(self.layout.y[cell]),
            "goal": fleet.goal[robot],
            "waiting_steps": step - fleet.last_progress[robot],
        }


class TaskLevelReadout:
    """What the loop and a run's report read of a controller that has a `task_level`: whether
    every task is done, who is deadlocked, the tasks, and a robot's description."""

    task_level: TaskLevel

    @property
    def done(self) -> bool:
        return self.task_level.done

    @property
    def tasks(self) -> list[Task]:
        return self.task_level.tasks

    @property
    def board(self) -> TaskBoard | ErrandBoard:
        return self.task_level.board

    @property
    def deadlocked(self) -> list[int]:
        return self.task_level.deadlocked

    @property
    def stalled(self) -> bool:
        return self.task_level.stalled

    @property
    def published(self) -> int:
        return self.task_level.stream.published

    def describe(self, robot: int, step: int) -> dict:
        return self.task_level.describe(robot, step)
