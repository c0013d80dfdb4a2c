"""A controller of the field's kind: the paper's task level, every robot's move planned jointly.

`JointController` keeps the paper's task level as it is (`TaskLevel`: the same task stream and
board, nearest-free-robot allocation, errands in the order the problem gives, K-step closures
for disconnected robots, services, deadlock reports) and replaces the motion level, sector
routing and per-sector coordination, by one `JointPlanner` that decides the next cell of every
robot at once. Each step the planner sees plain, read-only arrays: every robot's cell, its goal
(its own cell when it has none), which robots are frozen, and the closed cells, which nobody
may enter. Frozen are the robots that are disconnected, served, standing or parked on their
robot station, halted by the world, sitting out a motion delay the world reported, or standing
in a cell closed for a disconnected robot. A robot waiting for a task is not frozen: its goal
is its own cell, and it stays unless it is in the way. Every robot that can hear gets a plan
[cell, next, ...] (the frozen ones stay), the shape the paper's controller sends.

`PibtJointPlanner` is the field's lifelong planner (PIBT: `whsumo.plan.pibt`): PIBT's
priorities (a robot gains one every step it is away from its goal and falls back to a fixed
fraction of its own when it reaches the goal or gets a new one), the floor's shortest distances
as guidance, closed cells held by frozen stand-ins as the jam breaker does
(`whsumo.plan.jam_breaker.stand_ins`). Two additions keep it from locking where PIBT alone
does (see `PibtJointPlanner.plan`): a robot that stood still too long gives way, and goes round
robots that do not move. With a window it plans several steps ahead (`pibt-window`: K steps,
as far as a robot whose link breaks drives on its last plan).

On a floor with one-way lanes (the paper's) PIBT moves robots only along the moves that exist
(`whsumo.plan.pibt`, `one_way`): a push runs forward along a lane, a ring round a one-way loop
rotates, and no robot enters a cell it could not leave towards its goal. A robot pushed off
its way must be able to come back, so `check_joint_floor` refuses a floor where some cell
cannot reach some other (a one-way dead end, a part cut off).

Where robots move in SUMO (`JointFloor.rotations` False) PIBT plans no ring of robots each
moving into the next one's cell, as the jam breaker does there: a kinematic robot enters a
cell only once the robot before it there has left it (`whsumo.engine.sumo_twoway`), so no
member of a ring could start. A ring's least urgent robot waits and PIBT plans the others
again (`ROTATION_TRIES` times at most; the rings left wait whole).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import networkx as nx
import numpy as np

from whsumo.config import PLANNERS, Scenario
from whsumo.errors import InputError, PolicyError
from whsumo.layout.floor import Layout
from whsumo.plan.allocation import Allocator
from whsumo.plan.answers import check_plans, shown
from whsumo.plan.contract import DELAY, Commands, Observation, StepStatus
from whsumo.plan.jam_breaker import ring_free_step, stand_ins
from whsumo.plan.pibt import (
    UNREACHABLE,
    DistanceTables,
    alternate_aisles,
    crisscross_costs,
    csr_from_successors,
    is_one_way,
    pibt_step,
)
from whsumo.plan.robots import MOVING_STATES
from whsumo.plan.task_level import TaskLevelController

PAPER = PLANNERS[0]  # the paper's motion level: sector routing and per-sector CA*/CBS
NO_GOAL = -1
# Cells the searches for robots going round the robots that stay may visit per step (one
# search of the floor each): 1,500 robots on kiva.map's 1,278 cells, 51 on warehouse_large's
# 38,586.
ROUND_BUDGET = 2_000_000
PATIENCE = 2  # steps a robot stands still away from its goal before its priority starts over
# pibt-guided: a move against its row's or column's direction costs this many moves, and a
# robot gives way after this many steps (docs/planners.md has the measurements)
GUIDED_AGAINST = 5.0
GUIDED_PATIENCE = 30


@dataclass(frozen=True)
class JointFloor:
    """What a joint planner sees of the floor: its cells and moves as compressed rows (the
    moves from cell u are `indices[indptr[u]:indptr[u + 1]]`), both arrays read-only."""

    indptr: np.ndarray
    indices: np.ndarray
    # each cell's row and column on a grid floor (row 0 at the top, as a map file's), or None
    rows: np.ndarray | None = None
    cols: np.ndarray | None = None
    # whether a ring of robots each moving into the next one's cell can be carried out (the
    # lock-step world moves it together; kinematic robots in SUMO cannot start it)
    rotations: bool = True

    @property
    def n_cells(self) -> int:
        return int(self.indptr.shape[0] - 1)


class JointPlanner(Protocol):
    """A planner of every robot's next move at once (the field's lifelong planners).

    `attach(floor)` is called once with the floor. Every step `plan(step, positions, goals,
    frozen, closed)` returns the next cell of every robot (an int array, one per robot), or
    its next w cells (an (n, w) array: the plan goes out whole, the first move is committed):
    `positions` and `goals` are cells per robot (every goal a cell: a robot without one has its
    own cell), `frozen[i]` True means robot i must stay where it is, `closed` are cells no
    robot may enter (reserved for disconnected robots). The inputs are read-only arrays. The
    answer must keep frozen robots where they are, move the others along edges or keep them,
    and never put two robots in one cell or swap two; a move the floor does not allow is
    refused by the world and counted as a planner error.
    """

    def attach(self, floor: JointFloor) -> None: ...

    def plan(
        self,
        step: int,
        positions: np.ndarray,
        goals: np.ndarray,
        frozen: np.ndarray,
        closed: np.ndarray,
    ) -> np.ndarray: ...


class PibtJointPlanner:
    """Lifelong PIBT over the whole floor (module doc); `rng` breaks ties between equally near
    cells (None: by cell id), `swap` turns on the corridor swap operation, `patience` is the
    steps a robot stands still away from its goal before it gives way and goes round;
    `against` > 1 is the crisscross guidance's cost of a move against its line's direction,
    and with `aisles` neighbouring one-cell aisles run opposite ways (`alternate_aisles`)."""

    def __init__(
        self,
        rng: np.random.Generator | None = None,
        swap: bool = False,
        patience: int = PATIENCE,
        window: int = 1,
        free_first: bool = False,
        against: float = 1.0,
        aisles: bool = False,
    ) -> None:
        if window < 1:
            raise ValueError(f"window must be at least 1, not {window}")
        if against < 1:
            raise ValueError(f"against must be at least 1, not {against}")
        self.rng = rng
        self.swap = swap
        self.patience = patience
        self.window = window
        self.free_first = free_first
        self.against = against
        self.aisles = aisles
        self.floor: JointFloor | None = None
        self.one_way = False  # the floor has one-way moves
        self.tables: DistanceTables | None = None
        self._age = np.zeros(0)  # steps each robot has been on its way to its present goal
        self._stuck = np.zeros(0)  # steps each robot has stood still away from its goal
        self._round = np.zeros(0, dtype=bool)  # robots going round the robots that stay
        self._fraction = np.zeros(0)
        self._last_goals = np.zeros(0, dtype=np.int64)
        self._last_positions = np.zeros(0, dtype=np.int64)

    def attach(self, floor: JointFloor) -> None:
        self.floor = floor
        self.one_way = is_one_way(floor.indptr, floor.indices)

    def plan(
        self,
        step: int,
        positions: np.ndarray,
        goals: np.ndarray,
        frozen: np.ndarray,
        closed: np.ndarray,
    ) -> np.ndarray:
        """Every robot's next cell, one PIBT step; with a `window` of w > 1 the next w cells
        of every robot (an (n, w) array): w PIBT steps rolled out from where the robots are,
        with the goals and frozen robots as they are now (a robot that reaches its goal stays
        there), of which only the first is committed: the next call plans from where the
        robots then are, and priorities go on from the first step alone.

        A robot that stood still `patience` steps away from its goal gives way: its priority
        starts over a random number of steps behind (its goal may be held by a robot that can
        only come out through its cell: a dead end, a corridor, which PIBT's priorities alone
        would keep so for ever), and until it reaches its goal or gets another it steers by the
        distances round the cells of frozen robots and the closed cells (the floor's distances
        lead straight into robots that do not move: a parked robot, one at its service)."""
        floor = self.floor
        if floor is None:
            raise RuntimeError("PibtJointPlanner.plan before attach")
        n = positions.shape[0]
        if self.tables is None:
            # Every robot may want its own table; memory is taken only as tables fill.
            size = max(1024, min(n + 256, floor.n_cells))
            self.tables = DistanceTables(
                floor.indptr, floor.indices, max_tables=size, costs=self._guidance(floor)
            )
            order = self.rng.permutation(n) if self.rng is not None else np.arange(n)
            self._fraction = order / max(n, 1)
            self._age = np.zeros(n)
            self._stuck = np.zeros(n)
            self._round = np.zeros(n, dtype=bool)
            self._last_goals = goals.copy()
            self._last_positions = positions.copy()
        first = self._plan_one(step, positions, goals, frozen, closed)
        if self.window == 1:
            return first
        kept = (self._age, self._stuck, self._round, self._last_goals, self._last_positions)
        cells = [first]
        for ahead in range(1, self.window):
            cells.append(self._plan_one(step + ahead, cells[-1], goals, frozen, closed))
        self._age, self._stuck, self._round, self._last_goals, self._last_positions = kept
        return np.stack(cells, axis=1)

    def _guidance(self, floor: JointFloor) -> np.ndarray | None:
        """The edge costs of the crisscross guidance (`against` > 1 on a grid floor), with
        `aisles` neighbouring one-cell aisles opposite ways (`alternate_aisles`)."""
        if self.against == 1 or floor.rows is None or floor.cols is None:
            return None
        rows, cols = floor.rows, floor.cols
        if self.aisles:
            rows, cols = alternate_aisles(rows, cols)
        return crisscross_costs(rows, cols, floor.indptr, floor.indices, self.against)

    def _plan_one(
        self,
        step: int,
        positions: np.ndarray,
        goals: np.ndarray,
        frozen: np.ndarray,
        closed: np.ndarray,
    ) -> np.ndarray:
        """One PIBT step from `positions`, priorities and giving way brought up to date."""
        n = positions.shape[0]
        renewed = (positions == goals) | (goals != self._last_goals)
        moved = positions != self._last_positions
        self._stuck = np.where(renewed | moved | frozen, 0, self._stuck + 1)
        gave_way = self._stuck >= self.patience
        self._stuck = np.where(gave_way, 0, self._stuck)
        self._age = np.where(renewed, 0.0, self._age + 1.0)
        self._round = (self._round & ~renewed) | gave_way
        if gave_way.any():
            behind = (
                self.rng.integers(0, self.patience, size=n)
                if self.rng is not None
                else (np.arange(n) + step) % self.patience
            )
            self._age = np.where(gave_way, -behind, self._age)
        self._last_goals = goals.copy()
        self._last_positions = positions.copy()
        priority = self._age + self._fraction
        # Robots sharing a cell (a world that cannot tell two apart) all stay; one of them
        # stands for the cell in the step, so nobody enters it.
        cells, first, counts = np.unique(positions, return_index=True, return_counts=True)
        if first.size == n:
            return self._step(positions, goals, frozen, closed, priority, self._round)
        frozen = frozen | np.isin(positions, cells[counts > 1])
        kept = np.sort(first)
        stay = positions.copy()
        stay[kept] = self._step(
            positions[kept], goals[kept], frozen[kept], closed, priority[kept], self._round[kept]
        )
        return stay

    def _step(
        self,
        positions: np.ndarray,
        goals: np.ndarray,
        frozen: np.ndarray,
        closed: np.ndarray,
        priority: np.ndarray,
        going_round: np.ndarray,
    ) -> np.ndarray:
        """One PIBT step of robots in distinct cells (higher `priority` first), those
        `going_round` by the distances round the frozen robots and closed cells."""
        floor, tables = self.floor, self.tables
        if floor is None or tables is None:
            raise RuntimeError("PibtJointPlanner.plan before attach")
        n = positions.shape[0]
        blocks = stand_ins(positions, closed)
        everyone = np.concatenate([positions, blocks])
        # Frozen robots and stand-ins read no table: they share the first planned robot's.
        moving = np.flatnonzero(~frozen)
        spare = goals[moving[0]] if moving.size else 0
        wanted = np.concatenate([np.where(frozen, spare, goals), np.full(blocks.size, spare)])
        still = np.concatenate([frozen, np.ones(blocks.size, dtype=bool)])
        priority = np.concatenate([priority, np.zeros(blocks.size)])
        rows = tables.rows(wanted)
        # as many robots go round per step as ROUND_BUDGET allows (a search each), by id, and
        # no more than the pool has rows this step does not use
        budget = max(16, ROUND_BUDGET // floor.n_cells)
        spare_rows = min(budget, tables.max_tables - np.unique(rows).size)
        detour = np.flatnonzero(going_round & ~frozen)[:spare_rows]
        if detour.size:
            blocked = np.zeros(floor.n_cells, dtype=bool)
            blocked[positions[frozen]] = True
            blocked[blocks] = True
            round_rows = tables.rows_avoiding(goals[detour], blocked)
            # a robot the blocked cells cut off from its goal keeps the floor's distances
            cut_off = tables.pool[round_rows, positions[detour]] >= UNREACHABLE
            rows[detour] = np.where(cut_off, rows[detour], round_rows)
        free = set(np.flatnonzero(~frozen).tolist())

        def step() -> np.ndarray:
            return pibt_step(
                floor.indptr,
                floor.indices,
                everyone,
                wanted,
                tables.pool,
                rows,
                priority,
                frozen=still,
                rng=self.rng,
                swap=self.swap,
                free_first=self.free_first,
                one_way=self.one_way,
            )

        def break_rings(rings: list[list[int]]) -> None:
            for ring in rings:  # its least urgent robot waits; PIBT plans the others again
                still[min(ring, key=lambda r: (priority[r], r))] = True

        wait = None if floor.rotations else break_rings
        return ring_free_step(step, positions.tolist(), free, wait)[:n]


def check_joint_floor(layout: Layout, scenario: Scenario, planner: str, engine: str) -> None:
    """Refuse a floor where some cell cannot reach some other: a robot a joint planner
    pushes there (a one-way dead end, a part cut off) could never come back to its goal.
    Refuse SUMO on a floor with one-way moves too: its world carries out the paper's plans
    (a robot crosses a junction only on a plan that reaches beyond it), and one-step joint
    plans lock its robots before the first junction (measured on the lab: a deadlock)."""
    graph = layout.graph
    one_way = next(((u, v) for u, v in graph.edges if not graph.has_edge(v, u)), None)
    if engine == "sumo" and one_way is not None:
        raise InputError(
            scenario.source,
            "--planner",
            f"planner {planner!r} runs on {scenario.name!r}'s one-way lanes (cell "
            f"{one_way[0]} -> {one_way[1]}) in the lock-step world only; use --engine "
            f"discrete, or --planner {PAPER} in SUMO",
        )
    if graph.number_of_nodes() == 0 or nx.is_strongly_connected(graph):
        return
    main = max(nx.strongly_connected_components(graph), key=lambda part: (len(part), -min(part)))
    trap = min(set(graph.nodes) - main)
    home = min(main)
    if nx.has_path(graph, trap, home):
        cut = f"cell {trap} cannot be reached from cell {home}"
    else:
        cut = f"cell {home} cannot be reached from cell {trap}"
    raise InputError(
        scenario.source,
        "--planner",
        f"planner {planner!r} needs a floor where every cell reaches every other (a robot "
        f"pushed aside must find its way back), and on {scenario.name!r} {cut}; "
        f"use --planner {PAPER}",
    )


class JointController(TaskLevelController):
    """The paper's task level with a joint planner for the motion level (module doc);
    `rotations` False tells the planner its world cannot carry out a ring (SUMO)."""

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        planner: JointPlanner,
        *,
        allocator: Allocator | None = None,
        rotations: bool = True,
    ) -> None:
        super().__init__(scenario, layout, allocator, through_stations=True)
        floor = self.floor
        # Steps of motion delay each robot has still to sit out, from the delay events the
        # world reported (a delay of d steps holds the robot in its cell d steps).
        self.delay_left = np.zeros(self.fleet.n, dtype=np.int64)
        self.planner = planner
        indptr, indices = csr_from_successors(floor.succ)
        x, y = layout.x.astype(np.int64), layout.y.astype(np.int64)
        rows, cols = y.max() - y, x - x.min()  # a map's rows count from the top
        for array in (indptr, indices, rows, cols):
            array.flags.writeable = False
        planner.attach(JointFloor(indptr, indices, rows, cols, rotations))

    def plan(self, observation: Observation) -> Commands:
        """The task level as the paper's controller runs it, then one joint step."""
        step = observation.step
        task_level, fleet = self.task_level, self.fleet
        task_level.publish(observation)
        task_level.take_link_events(observation)
        task_level.heat_maps()  # the heat the step's status reports
        task_level.allocate(step)
        closed = task_level.redundancy.closed_cells()
        positions = np.array(fleet.pos, dtype=np.int64)
        halted = self._halted(positions, closed, observation.sensed.blocked_behind)
        halted |= self.delay_left > 0
        states = MOVING_STATES
        frozen = np.array(
            [
                halted[r] or not fleet.connected[r] or fleet.state[r] not in states
                for r in range(fleet.n)
            ],
            dtype=bool,
        )
        goals = np.array([NO_GOAL if g is None else g for g in fleet.goal], dtype=np.int64)
        goals = np.where(goals < 0, positions, goals)
        closed_cells = np.array(sorted(closed), dtype=np.int64)
        for array in (positions, goals, frozen, closed_cells):
            array.flags.writeable = False
        answer = self.planner.plan(step, positions, goals, frozen, closed_cells)
        rows = self._rows(answer)
        plans: dict[int, list[int]] = {}
        for robot in range(fleet.n):
            if fleet.connected[robot]:
                plans[robot] = [fleet.pos[robot], *rows[robot]]
        checked = check_plans(self.planner, plans, fleet.n, self.floor.layout.n_cells)
        plans = {robot: list(path) for robot, path in checked.items()}
        last_plan = fleet.last_plan
        for robot, path in plans.items():
            last_plan[robot] = path
        return self.decided(plans)

    def _rows(self, answer: object) -> list[list[int]]:
        """The planner's answer, checked for shape: per robot its next cell or cells."""
        n = self.fleet.n
        ahead = np.asarray(answer) if isinstance(answer, np.ndarray | list | tuple) else None
        if (
            ahead is None
            or ahead.ndim not in (1, 2)
            or ahead.shape[0] != n
            or ahead.size == 0
            or not np.issubdtype(ahead.dtype, np.integer)
        ):
            raise PolicyError(
                self.planner,
                "plan",
                shown(answer),
                f"an int array of {n} next cells (or {n} rows of next cells)",
            )
        return ahead.reshape(n, -1).tolist()

    def update(self, outcome: Observation) -> StepStatus:
        """Take in the world after the step: delays, arrivals, services, deadlocks."""
        left = self.delay_left
        sensed = outcome.sensed
        for event in sensed.faults:
            if event.kind == DELAY:
                left[event.robot] += event.duration
        left[np.asarray(sensed.delayed, dtype=bool) & (left > 0)] -= 1
        return self.task_level.update(outcome)

    def close(self) -> None:
        """Nothing to let go of."""

    def _halted(
        self, positions: np.ndarray, closed: frozenset[int], blocked_behind: frozenset[int]
    ) -> np.ndarray:
        """Robots that may not move this step: in a closed cell, behind a robot the world
        cannot tell them apart from, or sharing a cell (all of them: nobody else may enter
        it while more than one robot is there)."""
        halted = np.isin(positions, np.array(sorted(closed), dtype=np.int64))
        halted[sorted(blocked_behind)] = True
        cells, counts = np.unique(positions, return_counts=True)
        if (counts > 1).any():
            halted |= np.isin(positions, cells[counts > 1])
        return halted


def tie_stream(seed: int) -> np.random.Generator:
    """The joint planner's tie-break stream: the fourth child of the run's root seed (the
    first three are the task, delay and link streams of `whsumo.config.random_streams`, which
    stay as they were)."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[3])


# The joint planners by name (`whsumo run --planner`, `whsumo.config.PLANNERS`), each made
# from the scenario and its tie-break stream. PIBT's swap operation (`swap=True`) is not
# among them: on the test floors it finished fewer errands than plain PIBT (docs/planners.md).
JOINT_PLANNERS: dict[str, Callable[[Scenario, np.random.Generator], JointPlanner]] = {
    "pibt": lambda scenario, rng: PibtJointPlanner(rng),
    # plans as far ahead as a robot whose link breaks drives on them (K moves)
    "pibt-window": lambda scenario, rng: PibtJointPlanner(rng, window=scenario.planner.k),
    # crisscross guidance (neighbouring aisles opposite ways), free cells first among
    # equals, and a long patience
    "pibt-guided": lambda scenario, rng: PibtJointPlanner(
        rng, free_first=True, against=GUIDED_AGAINST, patience=GUIDED_PATIENCE, aisles=True
    ),
}
if set(JOINT_PLANNERS) != set(PLANNERS[1:]):
    raise RuntimeError("whsumo.config.PLANNERS and JOINT_PLANNERS name different planners")
