"""Motion coordination per sector (paper, IV.B): who may move where in the next steps.

Every step each connected robot that is on its way somewhere is handed to one sector: the
sector it is in, or the sector it enters when it holds an entryway and still waits outside.
Each sector then plans its robots (`RollingCoordinator`: rolling space-time planning with
CA*/CBS, `whsumo.plan.motion`; the plan-once baseline is `whsumo.plan.plan_once`). Two rules
hold for every coordinator: robots halted in a cell closed for a disconnected robot (or that
the world could not tell apart from the robot just ahead) are planned first and stay; and a
junction is never filled (with one cell free a roundabout can always turn), so each step it
admits at most as many robots as it has room for, those waiting longest first.

`Coordinator` is the policy protocol; `ControllerParts` is what a coordinator is attached to.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from whsumo.layout.twoway import TwoWayLayout
from whsumo.plan.entryways import EntrywayReservations
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.jam_breaker import JamBreaker
from whsumo.plan.motion import Agent
from whsumo.plan.redundancy import KStepRedundancy
from whsumo.plan.robots import MOVING_STATES, YIELDING_STATES, Fleet
from whsumo.plan.routing import SectorRouting
from whsumo.plan.sector_pool import SectorJob, SectorPool, plan_jobs

NO_GOAL = -1


@dataclass(frozen=True)
class ControllerParts:
    """The controller's parts a coordinator may read: the floor, the fleet as the controller
    knows it, each robot's sector route, the entryway reservations and the K-step closures."""

    floor: FloorIndex
    fleet: Fleet
    routing: SectorRouting
    entryways: EntrywayReservations
    redundancy: KStepRedundancy


class Coordinator(Protocol):
    """The motion-coordination policy.

    `attach` is called once with the controller's parts. Every step, after allocation,
    `prepare(step)` may adjust routes (the rolling coordinator sends jammed robots another
    way); `wanted_entryway(robot, cell, sector)` says which entryway a robot asks for now (None:
    none); `plan(step, closed, blocked_behind)` returns robot -> planned cells for every robot to
    command (plan[0] = its cell, plan[1] = its next cell, the rest as far as the plan reaches),
    where `closed` are cells reserved for disconnected robots and `blocked_behind` robots that
    cannot move before the robot just ahead of them. The committed first moves must never put
    two robots in one cell or swap two. `goal_set(robot)` and `link_back(robot)` tell it a robot
    got a new goal or its radio link back. An answer of the wrong shape (not a dict of robot
    ids to non-empty lists of cell ids, an entryway that is none) is a `PolicyError`; a plan the
    floor does not allow (a move that is not an edge, a plan that starts elsewhere than the
    robot, two robots committed to one cell, a swap) is refused by the world and counted as a
    planner error.
    """

    def attach(self, parts: ControllerParts) -> None: ...

    def prepare(self, step: int) -> None: ...

    def wanted_entryway(self, robot: int, cell: int, sector: int) -> int | None: ...

    def plan(
        self, step: int, closed: frozenset[int], blocked_behind: frozenset[int]
    ) -> dict[int, list[int]]: ...

    def goal_set(self, robot: int) -> None: ...

    def link_back(self, robot: int) -> None: ...


def standing_cells(parts: ControllerParts) -> frozenset[int]:
    """Road cells of robots no sector plans (served at a drivable station, parked on a home
    cell of a two-way floor, or without a link): every plan goes round them. On the paper's
    floors these robots stand in bays or in cells closed for them, so nothing changes there."""
    fleet, is_bay = parts.fleet, parts.floor.is_bay
    return frozenset(
        cell
        for robot, cell in enumerate(fleet.pos)
        if not is_bay[cell]
        and (not fleet.connected[robot] or fleet.state[robot] not in MOVING_STATES)
    )


def junction_admission(parts: ControllerParts) -> dict[int, frozenset[int]]:
    """Robots that may not enter a junction this step, with that junction's cells.

    A roundabout is never filled: with one cell free it can always turn, so it cannot lock (a
    crossing without a cycle inside may fill: nobody waits in it). Each step a junction admits
    at most as many robots as it has room for, those waiting longest first.
    """
    fleet, floor = parts.fleet, parts.floor
    inside: dict[int, int] = defaultdict(int)
    waiting: dict[int, list[int]] = defaultdict(list)
    junction_of_cell, approach_of_cell = floor.junction_of_cell, floor.approach_of_cell
    for robot, cell in enumerate(fleet.pos):
        junction = junction_of_cell.get(cell)
        if junction is not None:
            inside[junction] += 1
            continue
        junction = approach_of_cell.get(cell)
        if junction is not None and fleet.state[robot] in MOVING_STATES:
            waiting[junction].append(robot)
    for robot, cells in parts.redundancy.closures.items():
        # A disconnected robot may still drive into a junction on its last plan.
        if junction_of_cell.get(fleet.pos[robot]) is None:
            heading = {junction_of_cell[c] for c in cells if c in junction_of_cell}
            for junction in heading:
                inside[junction] += 1
    barred: dict[int, frozenset[int]] = {}
    junctions = floor.layout.junctions
    for junction, robots in waiting.items():
        junction_cells = frozenset(junctions[junction].cells)
        room = max(0, floor.junction_room[junction] - inside[junction])
        robots.sort(key=lambda r: (fleet.last_progress[r], r))
        for robot in robots[room:]:
            barred[robot] = junction_cells
    return barred


def sector_agents(
    parts: ControllerParts,
    step: int,
    closed: frozenset[int],
    blocked_behind: frozenset[int],
    with_local_goals: bool,
) -> tuple[dict[int, list[Agent]], dict[int, list[int]]]:
    """The robots each sector plans now, and the robots leaving each sector through an
    entryway they hold (they are planned by the sector they enter, and the sector they are
    still in keeps their cell for them).

    An agent's goal is its local goal (`SectorRouting.local_goal`) when `with_local_goals`,
    else NO_GOAL. Halted robots go first (they stay), then robots inside junctions (they must
    move), then robots that have waited longer than `unjam_steps` (priority ageing: a robot
    that is always planned last, e.g. in a bay whose lane cell is a busy exit-way, would
    otherwise never get a window), then the rest nearest-to-goal first; robots kept out of a
    junction this step go last, so their later plans never hold up the robots let in.
    """
    fleet, floor = parts.fleet, parts.floor
    holding = parts.entryways.holding
    by_sector: dict[int, list[Agent]] = defaultdict(list)
    leaving: dict[int, list[int]] = defaultdict(list)
    barred = junction_admission(parts)
    sector_of, junction_cells = floor.sector_of, floor.junction_cells
    ageing = parts.routing.unjam_steps
    last_progress = fleet.last_progress
    for robot in range(fleet.n):
        if not fleet.connected[robot] or fleet.state[robot] not in MOVING_STATES:
            continue
        cell = fleet.pos[robot]
        sector = sector_of[cell]
        if robot in holding and cell != holding[robot]:
            target_sector = sector_of[holding[robot]]
            leaving[sector].append(robot)
            sector = target_sector
        goal = parts.routing.local_goal(robot, sector) if with_local_goals else NO_GOAL
        dist = floor.dist(goal).get(cell) if goal >= 0 else None
        halted = cell in closed or robot in blocked_behind
        no_enter = barred.get(robot, frozenset())
        if halted:
            tier = 0
        elif fleet.state[robot] in YIELDING_STATES:
            tier = 5  # a robot with no task: last, it stays unless it is in the way
        elif cell in junction_cells:
            tier = 1
        elif no_enter:
            tier = 4
        else:
            tier = 2 if step - last_progress[robot] > ageing else 3
        priority = (tier, dist if dist is not None else 1 << 20, robot)
        by_sector[sector].append(Agent(robot, cell, goal, priority, halted, no_enter))
    return by_sector, leaving


class RollingCoordinator:
    """Rolling planning (paper, IV.B): every step every robot of a sector is planned over
    `horizon` steps towards its local goal (CA* with plan reuse, CBS for what CA* cannot place)
    and committed to its first move only.

    With `reanchor_plans` (robots that lag behind their plans: continuous motion in SUMO),
    last step's plan is kept from where the robot really is when that is still valid and as
    fast; on the lock-step floor robots are where their plans put them or have not moved.
    On a two-way floor robots stuck for `jam_steps` (0: never) are moved jointly by one PIBT
    step (`whsumo.plan.jam_breaker`): the jams across sector borders no sector sees.
    """

    parts: ControllerParts  # given by attach(), before the first step

    def __init__(
        self, horizon: int, reanchor_plans: bool = False, workers: int = 1, jam_steps: int = 0
    ) -> None:
        self.horizon = horizon
        self.reanchor_plans = reanchor_plans
        self.workers = workers
        self.jam_steps = jam_steps
        self.pool: SectorPool | None = None
        self.jam_breaker: JamBreaker | None = None

    def attach(self, parts: ControllerParts) -> None:
        self.parts = parts
        if self.jam_steps and isinstance(parts.floor.layout, TwoWayLayout):
            self.jam_breaker = JamBreaker(
                parts.floor, self.jam_steps, rotations=not self.reanchor_plans
            )
        if self.workers > 1:
            self.pool = SectorPool(parts.floor, self.workers)

    def close(self) -> None:
        """Stop the planning processes, if any."""
        if self.pool is not None:
            self.pool.close()
            self.pool = None

    def prepare(self, step: int) -> None:
        self.parts.routing.standing = standing_cells(self.parts)
        self.parts.routing.unjam(step)

    def wanted_entryway(self, robot: int, cell: int, sector: int) -> int | None:
        """The entryway of the next sector on the robot's route, once it stands at the exit-way."""
        parts = self.parts
        if parts.routing.local_goal(robot, sector) != cell:
            return None
        route = parts.fleet.route[robot]  # after local_goal: it may have routed it again
        if len(route) == 1:
            return None
        return parts.floor.entry_of_exit.get((cell, route[1]))

    def plan(
        self, step: int, closed: frozenset[int], blocked_behind: frozenset[int]
    ) -> dict[int, list[int]]:
        """Every sector's robots, sector by sector (in parallel with `workers` > 1)."""
        fleet = self.parts.fleet
        by_sector, leaving = sector_agents(
            self.parts, step, closed, blocked_behind, with_local_goals=True
        )
        blocked = closed | standing_cells(self.parts)
        if self.jam_breaker is not None:
            blocked |= self.jam_breaker.kept_cells(fleet)
        jobs: list[SectorJob] = [
            (
                sector,
                by_sector[sector],
                [(r, fleet.pos[r]) for r in leaving.get(sector, ())],
                {a.id: self._previous_plan(a.id, a.start) for a in by_sector[sector]},
            )
            for sector in sorted(by_sector)
        ]
        if self.pool is not None:
            plans = self.pool.plan(jobs, blocked, self.horizon)
        else:
            plans = plan_jobs(self.parts.floor, jobs, blocked, self.horizon)
        if self.jam_breaker is None:
            return plans
        halted = blocked_behind | {r for r in plans if fleet.pos[r] in closed}
        return self.jam_breaker.break_jam(fleet, step, plans, closed, halted)

    def _previous_plan(self, robot: int, start: int) -> Sequence[int]:
        """Last step's plan, as the planner's plan reuse expects it (index 1 = where the robot
        is now when it made its first move)."""
        plan = self.parts.fleet.last_plan[robot]
        if not self.reanchor_plans or start not in plan:
            return plan
        # Re-anchored where the robot really is: SUMO robots lag their plans (following gaps,
        # braking, leaving bays) or, now and then, get a cell further. Not moved: the same plan
        # one step late, no longer than it was (an all-wait plan must still run out before the
        # horizon, or it would be kept for ever).
        k = plan.index(start)
        return plan[k - 1 :] if k > 0 else [start, *plan[:-1]]

    def goal_set(self, robot: int) -> None:
        return None

    def link_back(self, robot: int) -> None:
        return None
