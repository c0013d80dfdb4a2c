"""The data that passes between a world, the books, a controller and the loop, and nothing else.

A world (the lock-step floor, or SUMO) reports what its robots sense in `Sensed`; the books
(`whsumo.engine.books`) report what happened to tasks in `TaskNews`; the loop hands both to
the controller as one `Observation`, and the controller answers with `Commands`. Nobody reads
another's state: the controller never looks into SUMO or the books, the world never looks at
tasks, routes or reservations, and the books read only what the world sensed.

A world reports twice per control step, each report holding what was sensed since the one
before (so every field means something in every report): `observe()` before the step's moves
(the radio links, drawn between steps, have changed; nothing has moved), `apply(commands)`
after them (the robots moved; motion delays held some).

- `Sensed`: the control step; per robot the cell it is in (its front's cell on a lane, its
  bay when parked), its radio link, whether a motion delay held it in the last step carried
  out, whether it could not be told apart from the robot just ahead of it (so it cannot move
  before that one does); the fault events since the last report (link losses and
  reconnections before the moves, motion delays in them) and, for the robots whose link broke
  since then, the cells they may still drive through on what they were last told (their
  movement authority); the moves the robots' own collision avoidance refused since the last
  report (`Uncounted`, None, where the world cannot count them: in SUMO that avoidance is its
  car-following, which reports no such events); and, for a person watching (trajectories),
  every robot's centre in floor metres and its heading. The world's first report (before
  step 1 is planned) is where the robots start: the controller and the books learn the start
  cells from it, never from the scenario.
- `TaskNews`: what happened to tasks since the books' last news (`TaskEvent`s): before the
  moves the tasks released (published, revealed, or a kiva goal given to its robot); after
  them the services started and finished, errands' cells reached, tasks finished, and the
  assignments the books refused.
- `Observation`: what the controller is told, one message per report: `sensed` and `tasks`,
  each meaningful in every message.
- `Commands`: per robot the cells planned for it over the horizon (`plans[r][0]` is the cell
  the controller saw it in, `plans[r][1]` where it is to be after this step), the entryway it
  holds into the next sector (for the record: the plans already keep a robot out of a sector
  it holds no entryway into, so no world acts on it), and, for the SUMO-routing baseline
  only, a station to drive to by the world's own routing. A robot without a command keeps
  doing what it was last told; a robot whose link is down receives nothing. The controller's
  decisions on tasks go with them (`assignments`: which robot takes which task; `homes`: the
  robot station a robot goes back to), which the books check.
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

# What happened to a task (`TaskEvent.kind`), as the books tell the controller (`TaskNews`).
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


# The count of something a world cannot count (SUMO's car-following holds robots back
# without reporting it): None, never a 0 that would read as "nothing happened".
Uncounted = None


@dataclass(frozen=True)
class Sensed:
    """What the robots sensed since the world's last report (see module doc); per-robot
    sequences and arrays are indexed by robot id.

    `step` is the control step the report is of: from `World.observe` the step about to be
    planned, from `World.apply` the step just carried out (the same number). `delayed`: held
    by a motion delay in the last step carried out (none before the first). `faults`: link
    losses and reconnections (reported before a step's moves) and motion delays (reported
    after them). `authority`: robot whose link broke since the last report -> the cells it
    may still drive through (empty after the moves: links change only between steps).
    `safety_stops`: moves the robots' own collision avoidance refused since the last report
    (0 before the moves: nothing moved), `Uncounted` where the world cannot count them.
    `positions`: (n, 2) robot centres in metres; `headings`: radians, counter-clockwise
    from +x.
    """

    step: int
    cells: Sequence[int]
    connected: Sequence[bool]
    delayed: np.ndarray
    blocked_behind: frozenset[int]
    faults: tuple[FaultEvent, ...]
    authority: Mapping[int, Sequence[int]]
    safety_stops: int | None
    positions: np.ndarray
    headings: np.ndarray


@dataclass(frozen=True)
class TaskNews:
    """What happened to tasks since the books' last news, in the order it happened (robot by
    robot after the moves; see `TaskEvent`)."""

    events: tuple[TaskEvent, ...] = ()


@dataclass(frozen=True)
class Observation:
    """What the controller is told, after each of the world's reports: what the robots
    sensed and what the books say happened to tasks (see module doc)."""

    sensed: Sensed
    tasks: TaskNews

    @property
    def step(self) -> int:
        """The control step (`Sensed.step`)."""
        return self.sensed.step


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
