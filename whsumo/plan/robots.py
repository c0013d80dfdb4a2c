"""The robot life cycle as an explicit state machine, and the controller's per-robot state.

IDLE (parked at a robot station) -> TO_PICKUP -> PICKING -> TO_WORKING -> DROPPING -> RETURNING
-> IDLE; a robot that delivered is free at once (C5): from DROPPING it either takes its next task
(TO_PICKUP) or heads to a free robot station it reserves (RETURNING), and a RETURNING robot may
be given a task on the way. `advance` refuses any other transition, so a bookkeeping error shows
up where it happens instead of as a robot in an impossible state.

The field's task models add four states (at the end: trajectory files store the codes):
ERRAND (on its way to its task's next goal cell), DWELLING (standing on an errand's cell for
the errand's dwell), WAITING (free, with no task, where it is: a two-way floor has no robot
station to go back to; it is planned last with its own cell as goal, so it steps aside when
another robot needs the cell) and CLEARING (a waiting robot sent off a cell another robot's
errand needs). IDLE -> ERRAND -> (DWELLING ->) ERRAND ... -> WAITING (-> CLEARING -> WAITING) ->
ERRAND; on a one-way floor a robot done with its errands returns to a free robot station
(RETURNING), as the paper's do. A kiva robot goes from goal to goal, ERRAND -> ERRAND.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum

import numpy as np

from whsumo.plan.tasks import Task


class RobotState(Enum):
    # Members are singletons: hash them by identity (Enum's own hash is Python code, and the
    # step loop asks "in MOVING_STATES" of every robot several times per step).
    __hash__ = object.__hash__

    IDLE = "idle"
    TO_PICKUP = "to_pickup"
    PICKING = "picking"
    TO_WORKING = "to_working"
    DROPPING = "dropping"
    RETURNING = "returning"
    ERRAND = "errand"
    DWELLING = "dwelling"
    WAITING = "waiting"
    CLEARING = "clearing"


TRANSITIONS: dict[RobotState, frozenset[RobotState]] = {
    RobotState.IDLE: frozenset(
        {RobotState.TO_PICKUP, RobotState.ERRAND, RobotState.CLEARING, RobotState.WAITING}
    ),
    RobotState.TO_PICKUP: frozenset({RobotState.PICKING}),
    RobotState.PICKING: frozenset({RobotState.TO_WORKING}),
    RobotState.TO_WORKING: frozenset({RobotState.DROPPING}),
    RobotState.DROPPING: frozenset({RobotState.TO_PICKUP, RobotState.RETURNING}),
    RobotState.RETURNING: frozenset({RobotState.IDLE, RobotState.TO_PICKUP, RobotState.ERRAND}),
    RobotState.ERRAND: frozenset(
        {RobotState.ERRAND, RobotState.DWELLING, RobotState.WAITING, RobotState.RETURNING}
    ),
    RobotState.DWELLING: frozenset({RobotState.ERRAND, RobotState.WAITING, RobotState.RETURNING}),
    RobotState.WAITING: frozenset({RobotState.ERRAND, RobotState.CLEARING}),
    RobotState.CLEARING: frozenset({RobotState.WAITING, RobotState.ERRAND}),
}

STATE_CODES = {state: code for code, state in enumerate(RobotState)}  # trajectory file codes

FREE_STATES = frozenset(
    {RobotState.IDLE, RobotState.RETURNING, RobotState.WAITING, RobotState.CLEARING}
)
MOVING_STATES = frozenset(
    {
        RobotState.TO_PICKUP,
        RobotState.TO_WORKING,
        RobotState.RETURNING,
        RobotState.ERRAND,
        RobotState.CLEARING,
        RobotState.WAITING,
    }
)
# Planned last, with their own cell as goal: a waiting robot stays unless a robot planned
# before it needs its cell, and then steps aside (cooperative A* plans it around them).
YIELDING_STATES = frozenset({RobotState.WAITING})
SERVICE_STATES = frozenset({RobotState.PICKING, RobotState.DROPPING})
UNSEEN = -1  # the cell of a robot the world has not reported yet (`Fleet.place`)


def progress_after_offline(last_progress: int, since: int, step: int) -> int:
    """A robot's last step of progress when its link is back at `step` after going down at
    `since`: time offline is not time stuck, so a clock that stood still while it was offline
    moves on by the steps it was away."""
    return last_progress + (step - since) if last_progress < since else last_progress


class Fleet:
    """What the controller knows and has decided of every robot, in plain lists indexed by robot
    id (cheap to read in the step loop): the cell the world last reported, the life-cycle state,
    task, goal, reserved robot station, remaining service, sector route and its costs, the radio
    link as the controller sees it, the last plan it sent and the step of its last progress.
    `state_code` and `task_id` mirror `state` and `task` as numpy arrays (for the records)."""

    def __init__(self, start_cells: list[int]) -> None:
        n = len(start_cells)
        self.n = n
        self.pos = list(start_cells)
        self.state = [RobotState.IDLE] * n
        self.state_code = np.zeros(n, dtype=np.uint8)
        self.task: list[Task | None] = [None] * n
        self.task_id = np.full(n, -1, dtype=np.int32)
        self.goal: list[int | None] = [None] * n
        self.home: list[int | None] = list(start_cells)  # robot station held (parked/reserved)
        self.service_left = [0] * n
        self.route: list[list[int]] = [[] for _ in range(n)]
        self.route_cost: list[list[float]] = [[] for _ in range(n)]
        self.connected = [True] * n
        self.last_plan: list[Sequence[int]] = [[c] for c in start_cells]
        self.last_progress = [0] * n

    def place(self, cells: list[int]) -> None:
        """Each robot where the world first saw it (`cells`), holding that cell as its home;
        the lists are changed in place, so the views over them stay live."""
        if len(cells) != self.n:
            raise ValueError(f"{len(cells)} start cells for a fleet of {self.n}")
        self.pos[:] = cells
        self.home[:] = cells
        self.last_plan[:] = [[c] for c in cells]

    def advance(self, robot: int, new: RobotState, step: int) -> None:
        old = self.state[robot]
        if new not in TRANSITIONS[old]:
            raise RuntimeError(f"robot {robot}: illegal transition {old.value} -> {new.value}")
        self.state[robot] = new
        self.state_code[robot] = STATE_CODES[new]
        self.last_progress[robot] = step

    def set_task(self, robot: int, task: Task | None) -> None:
        """The task `robot` carries or heads for (None: none)."""
        self.task[robot] = task
        self.task_id[robot] = -1 if task is None else task.id

    def is_free(self, robot: int) -> bool:
        """Free for a new task: idle or on its way back, and reachable by radio."""
        return self.state[robot] in FREE_STATES and self.connected[robot]
