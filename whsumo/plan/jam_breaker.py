"""Jams across sector borders on two-way floors, broken by one joint PIBT step.

The paper's coordination plans every sector on its own. On a two-way grid floor robots can
wait on each other across a sector border: two meet head-on in a one-cell-wide aisle, or a
robot needs to pass the cell another waits in for its own goal, and no sector sees the whole
jam (each sector's plan, its CBS too, keeps its robots waiting: a window of all waits is
conflict-free). The paper's remedy, routing round the jam (`SectorRouting.unjam`), cannot help
where the aisle is the only way.

`JamBreaker` moves such robots jointly. A robot that has made no progress for `after` steps
joins the jam and stays in it for `after` steps more (or until it reaches its goal); each step
the robots of the jam are planned together by one step of priority inheritance with
backtracking (`whsumo.plan.pibt`) over the whole floor, by PIBT's priorities (the longest on
their way to their present goal first: a robot's priority never falls while it waits), each
towards its goal by the floor's shortest distances, pushing other robots of the jam out of the
way. Every other robot keeps the first move its sector planned; robots nobody plans stay, and
the cells closed for disconnected robots are never entered. The answer keeps the step's
guarantees (no two robots in one cell, no swap, every move an edge), so the world's checks see
it as any plan. A robot of the jam waiting for a task heads for the cell its sector planned
for it (making way) and goes last. For kinematic robots (SUMO) two rules more: no ring of
robots each moving into the next one's cell (none of them could start), and the cell a robot
was moved to is kept for it until it is there (the sectors plan round it).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence

import numpy as np

from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.pibt import DistanceTables, csr_from_successors, pibt_step
from whsumo.plan.robots import MOVING_STATES, YIELDING_STATES
from whsumo.plan.views import FleetView

ROTATION_TRIES = 8  # PIBT steps tried for one step's jam before a ring of robots waits


def stand_ins(positions: np.ndarray | list[int], closed: Collection[int]) -> np.ndarray:
    """The closed cells no robot stands in, ascending: each gets a frozen stand-in robot in
    a PIBT step, so nobody enters it (a robot standing in a closed cell is frozen itself)."""
    cells = np.fromiter(closed, dtype=np.int64, count=len(closed))
    return np.setdiff1d(cells, np.asarray(positions, dtype=np.int64))


class JamBreaker:
    """See the module doc; `after` is the number of steps without progress that makes a jam;
    without `rotations` (kinematic robots, SUMO: each enters a cell only once its robot has
    left, so a ring of robots each moving into the next one's cell never starts) no robot of
    the jam is moved round a ring."""

    def __init__(self, floor: FloorIndex, after: int, rotations: bool = True) -> None:
        self.after = after
        self.rotations = rotations
        self.indptr, self.indices = csr_from_successors(floor.succ)
        self.tables = DistanceTables(self.indptr, self.indices, max_tables=1024)
        self.until: dict[int, int] = {}  # robot of the jam -> the last step it stays in it
        self.goal_since: dict[int, tuple[int | None, int]] = {}  # robot -> (goal, step set)
        self.pending: dict[int, tuple[int, int]] = {}  # robot -> (from, to) of its last move
        self.moved = 0  # moves the jam breaker commanded, over the run

    def kept_cells(self, fleet: FleetView) -> frozenset[int]:
        """Cells robots of the jam were moved to and have not reached yet (kinematic robots
        take more than a step over a move): the sectors plan round them, or a robot stuck
        by a busy crossing would lose the cell it was given to the next robot every step."""
        if self.rotations:
            return frozenset()
        pos, connected = fleet.pos, fleet.connected
        self.pending = {
            r: move
            for r, move in self.pending.items()
            if pos[r] == move[0] and r in self.until and connected[r]
        }
        return frozenset(to for _, to in self.pending.values())

    def jam(self, fleet: FleetView, step: int, plans: dict[int, list[int]]) -> list[int]:
        """The robots of the jam this step: planned, connected, moving and with a goal, that
        either waited `after` steps or joined within the last `after` steps."""
        until, since = self.until, self.goal_since
        for robot in plans:
            goal = fleet.goal[robot]
            if since.get(robot, (None, 0))[0] != goal:
                since[robot] = (goal, step)
        for robot in list(until):
            if step > until[robot] or fleet.pos[robot] == fleet.goal[robot]:
                del until[robot]
        for robot in plans:
            if robot not in until and step - fleet.last_progress[robot] >= self.after:
                until[robot] = step + self.after
        return sorted(
            r
            for r in until
            if r in plans
            and fleet.connected[r]
            and fleet.state[r] in MOVING_STATES
            and fleet.goal[r] is not None
        )

    def break_jam(
        self,
        fleet: FleetView,
        step: int,
        plans: dict[int, list[int]],
        closed: Collection[int],
        halted: Collection[int] = (),
    ) -> dict[int, list[int]]:
        """`plans` with the robots of the jam planned one step by PIBT (see the module doc);
        `halted` robots (in a closed cell, or behind a robot they cannot be told apart from)
        keep their plans."""
        jam = [r for r in self.jam(fleet, step, plans) if r not in halted]
        if not jam:
            return plans
        pos = list(fleet.pos)
        if len(set(pos)) < len(pos):
            # a world that sees two robots in one cell (SUMO: a follower's centre past the
            # border of a braked leader's cell) has no PIBT step: the sectors' plans stand
            return plans
        n = len(pos)
        next_of = {r: p[1] if len(p) > 1 else p[0] for r, p in plans.items()}
        # A robot of the jam that a planned robot moves into the cell of must keep its own
        # plan: the sector planned that move out of its way.
        entered = {c for r, c in next_of.items() if c != pos[r]}
        free = [r for r in jam if pos[r] not in entered]
        if not free:
            return plans
        # Closed cells no robot stands in hold a frozen stand-in, so nobody enters them.
        blocks = stand_ins(pos, closed).tolist()
        positions = np.array(pos + blocks, dtype=np.int64)
        # Only the free robots' goals are read: the others share one table.
        goals = np.full(len(positions), fleet.goal[free[0]], dtype=np.int64)
        fixed = np.full(len(positions), -1, dtype=np.int64)
        frozen = np.ones(len(positions), dtype=bool)
        frozen[:n] = False
        is_free = set(free)
        for robot in range(n):
            goal = fleet.goal[robot]
            if robot in is_free and fleet.state[robot] in YIELDING_STATES:
                # A robot waiting for a task heads where its sector planned it (making way),
                # and goes last: it moves further only when pushed.
                goals[robot] = next_of[robot]
            elif robot in is_free and goal is not None:  # a robot of the jam has a goal
                goals[robot] = goal
            elif robot in next_of:
                fixed[robot] = next_of[robot]
            else:
                frozen[robot] = True
        priority = np.zeros(len(positions))
        for robot in free:
            waits = fleet.state[robot] in YIELDING_STATES
            priority[robot] = (0 if waits else step - self.goal_since[robot][1] + 1.0) - robot / (
                n + 1
            )
        nxt = self._step(pos, positions, goals, fixed, frozen, priority, is_free)
        out = dict(plans)
        for robot in free:
            cell = int(nxt[robot])
            out[robot] = [pos[robot], cell]
            if cell != pos[robot]:
                self.moved += 1
                self.pending[robot] = (pos[robot], cell)
        return out

    def _step(self, pos, positions, goals, fixed, frozen, priority, free) -> np.ndarray:
        """One PIBT step; without `rotations`, one with no ring among the `free` robots."""
        rows = self.tables.rows(goals)

        def step() -> np.ndarray:
            return pibt_step(
                self.indptr,
                self.indices,
                positions,
                goals,
                self.tables.pool,
                rows,
                priority,
                fixed=fixed,
                frozen=frozen,
            )

        def break_rings(rings: list[list[int]]) -> None:
            nonlocal rows
            taken = set(positions.tolist()) | set(fixed[fixed >= 0].tolist())
            for ring in rings:
                # its least urgent robot with a free cell beside it steps aside there (the
                # ring becomes a chain behind it); with none, its least urgent robot waits;
                # PIBT plans the others again
                aside = self._aside(ring, positions, priority, taken)
                if aside is None:
                    frozen[min(ring, key=lambda r: priority[r])] = True
                else:
                    goals[aside[0]] = aside[1]
                    taken.add(aside[1])
            rows = self.tables.rows(goals)

        return ring_free_step(step, pos, free, None if self.rotations else break_rings)

    def _aside(
        self, ring: list[int], positions: np.ndarray, priority: np.ndarray, taken: set[int]
    ) -> tuple[int, int] | None:
        """(robot, cell): the least urgent robot of `ring` with a cell beside it that no robot
        stands in or is bound for (`taken`), and the first such cell; None when none has."""
        for robot in sorted(ring, key=lambda r: (priority[r], r)):
            here = int(positions[robot])
            for cell in self.indices[self.indptr[here] : self.indptr[here + 1]].tolist():
                if cell not in taken:
                    return robot, cell
        return None


def ring_free_step(
    step: Callable[[], np.ndarray],
    pos: Sequence[int],
    robots: Collection[int],
    break_rings: Callable[[list[list[int]]], None] | None,
) -> np.ndarray:
    """`step()`, one PIBT step (its first `len(pos)` entries the robots' next cells), and
    where it plans a ring among `robots`, `break_rings(rings)` and the step again, at most
    `ROTATION_TRIES` times; the rings of the last try wait whole (every cell of a ring is the
    next cell of one of its robots). With `break_rings` None rings are kept: one step."""
    if break_rings is None:
        return step()
    n = len(pos)
    for _ in range(ROTATION_TRIES):
        nxt = step()
        rings = rotations(pos, nxt[:n], robots)
        if not rings:
            return nxt
        break_rings(rings)
    for robot in (r for ring in rings for r in ring):
        nxt[robot] = pos[robot]
    return nxt


def rotations(pos: Sequence[int], nxt: np.ndarray, robots: Collection[int]) -> list[list[int]]:
    """The rings among `robots`: robots each moving into the cell of the next, the last into
    the first's (a swap is no ring here: PIBT makes none)."""
    occupant = {cell: robot for robot, cell in enumerate(pos)}
    ahead: dict[int, int] = {}
    for mover in robots:
        other = occupant.get(int(nxt[mover]))
        if other is not None and other != mover and other in robots:
            ahead[mover] = other
    rings: list[list[int]] = []
    done: set[int] = set()
    for start in ahead:
        path: list[int] = []
        robot: int | None = start
        while robot is not None and robot not in done and robot not in path:
            path.append(robot)
            robot = ahead.get(robot)
        if robot is not None and robot in path:
            rings.append(path[path.index(robot) :])
        done.update(path)
    return rings
