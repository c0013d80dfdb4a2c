"""The data that passes between a world and a controller, and nothing else does.

A world (the lock-step floor, or SUMO) tells the controller what it can see in an
`Observation`; the controller answers with `Commands`. Neither reads the other's state: the
controller never looks into SUMO, the world never looks at tasks, routes or reservations.

- `Observation`: per robot the cell it is in (its front's cell on a lane, its bay when parked),
  its radio link, whether a motion delay held it during the last step, whether it could not be
  told apart from the robot just ahead of it (so it cannot move before that one does), and, for
  robots whose link has just broken, the cells they may still drive through on what they were
  last told (their movement authority); plus the fault events since the last observation and
  the moves the robots' own collision avoidance refused in the last step; and, for a person
  watching (trajectories), every robot's centre in floor metres and its heading.
- `Commands`: per robot the cells planned for it over the horizon (`plans[r][0]` is the cell
  the controller saw it in, `plans[r][1]` where it is to be after this step), the entryway it
  holds into the next sector (for the record: the plans already keep a robot out of a sector
  it holds no entryway into, so no world acts on it), and, for the SUMO-routing baseline
  only, a station to drive to by the world's own routing. A robot without a command keeps
  doing what it was last told; a robot whose link is down receives nothing.
- `TaskEvent`: what happened to a task, as the warehouse system that keeps the books
  (`whsumo.engine.books`) tells the controller in its observation (`Observation.task_events`):
  a task released (published, revealed, or a kiva goal given to its robot), a service
  started or finished, an errand's cell reached, a task finished, an assignment refused. The
  controller answers with decisions in its `Commands` (`assignments`: which robot takes which
  task; `homes`: the robot station a robot goes back to), which the books check.
- `StepStatus`: what the controller reports of each carried-out step to the loop, whose
  observers (metrics, trajectory) record it: heat, fault and task counts, every robot's
  life-cycle state and task.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

LINK_LOST = "link_lost"
LINK_BACK = "link_back"
DELAY = "delay"

# What happened to a task (`TaskEvent.kind`), as the books tell the controller.
RELEASED = "released"  # published or revealed (robot -1), or a kiva goal given to `robot`
SERVICE_STARTED = "service_started"  # the robot stands at its pickup or drop station
PICKED = "picked"  # the pickup's service is over: on to the working station
GOAL_REACHED = "goal_reached"  # an errand's cell reached (its dwell, if any, starts)
ERRAND_DONE = "errand_done"  # an errand's dwell is over, and the task has more errands
FINISHED = "finished"  # the task is done: delivered, or its last errand's dwell is over
REFUSED = "refused"  # an assignment the books refused (a planner error)


@dataclass(frozen=True)
class FaultEvent:
    """A fault that struck one robot: `kind` is `link_lost`, `link_back` or `delay` (a motion
    delay of `duration` control steps starting at `step`)."""

    step: int
    robot: int
    kind: str
    duration: int = 0


@dataclass(frozen=True)
class TaskSpec:
    """A released task as the controller learns of it: stations (paper) or goal cells
    (errands, kiva). The controller makes its own record of it; the books keep theirs."""

    id: int
    published: int
    pickup: int
    working: int | None
    working_area: str | None = None
    goals: tuple[int, ...] = ()


@dataclass(frozen=True)
class TaskEvent:
    """What happened to task `task` in step `step` (`kind`: RELEASED, SERVICE_STARTED, ...),
    with `robot` (-1 for a task released to nobody yet), the task itself when released, and
    the reason an assignment was refused."""

    step: int
    kind: str
    task: int
    robot: int = -1
    spec: TaskSpec | None = None
    reason: str = ""


@dataclass(frozen=True)
class Observation:
    """What the controller sees of the fleet (see module doc); arrays indexed by robot id.

    `step` is the control step about to be planned (from `World.observe`) or just carried out
    (from `World.apply`). `safety_stops` counts the moves the robots' own collision avoidance
    held back this step, None where the world cannot count them (in SUMO that avoidance is its
    car-following, which reports no such events; its emergency stops and brakes are safety
    counts of their own).
    """

    step: int
    cells: Sequence[int]
    connected: Sequence[bool]
    delayed: np.ndarray
    blocked_behind: frozenset[int] = frozenset()
    authority: Mapping[int, Sequence[int]] = field(default_factory=dict)
    events: tuple[FaultEvent, ...] = ()
    safety_stops: int | None = 0
    positions: np.ndarray | None = None  # (n, 2) robot centres, metres
    headings: np.ndarray | None = None  # radians, counter-clockwise from +x
    task_events: tuple[TaskEvent, ...] = ()  # from the books, in robot order (see TaskEvent)


@dataclass(frozen=True)
class Commands:
    """What the controller tells the robots this step (see module doc)."""

    plans: Mapping[int, Sequence[int]] = field(default_factory=dict)
    entryways: Mapping[int, int] = field(default_factory=dict)  # robot -> held entryway cell
    park_at: Mapping[int, int] = field(default_factory=dict)
    # the controller's decisions on tasks, checked by the books: (task id, working station,
    # robot) for each task given this step; robot -> the robot station it returns to
    assignments: tuple[tuple[int, int, int], ...] = ()
    homes: Mapping[int, int] = field(default_factory=dict)


@dataclass(frozen=True)
class StepStatus:
    """What the controller reports of one control step (the loop's observers record it)."""

    step: int
    heat: np.ndarray
    delayed: int
    lost: int
    tasks_waiting: int
    tasks_in_progress: int
    tasks_finished: int
    moving: int
    safety_stops: int | None
    states: np.ndarray  # per robot: life-cycle state code (whsumo.plan.robots.STATE_CODES)
    tasks: np.ndarray  # per robot: the id of its task, -1 for none
