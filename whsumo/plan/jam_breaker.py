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
it as any plan.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.pibt import DistanceTables, csr_from_successors, pibt_step
from whsumo.plan.robots import MOVING_STATES, Fleet


def stand_ins(positions: np.ndarray | list[int], closed: Collection[int]) -> np.ndarray:
    """The closed cells no robot stands in, ascending: each gets a frozen stand-in robot in
    a PIBT step, so nobody enters it (a robot standing in a closed cell is frozen itself)."""
    cells = np.fromiter(closed, dtype=np.int64, count=len(closed))
    return np.setdiff1d(cells, np.asarray(positions, dtype=np.int64))


class JamBreaker:
    """See the module doc; `after` is the number of steps without progress that makes a jam."""

    def __init__(self, floor: FloorIndex, after: int) -> None:
        self.after = after
        self.indptr, self.indices = csr_from_successors(floor.succ)
        self.tables = DistanceTables(self.indptr, self.indices, max_tables=1024)
        self.until: dict[int, int] = {}  # robot of the jam -> the last step it stays in it
        self.goal_since: dict[int, tuple[int | None, int]] = {}  # robot -> (goal, step set)
        self.moved = 0  # robots moved by the jam breaker, over the run

    def jam(self, fleet: Fleet, step: int, plans: dict[int, list[int]]) -> list[int]:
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
        fleet: Fleet,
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
            if robot in is_free and goal is not None:  # a robot of the jam has a goal
                goals[robot] = goal
            elif robot in next_of:
                fixed[robot] = next_of[robot]
            else:
                frozen[robot] = True
        priority = np.zeros(len(positions))
        for robot in free:
            priority[robot] = step - self.goal_since[robot][1] + 1.0 - robot / (n + 1)
        rows = self.tables.rows(goals)
        nxt = pibt_step(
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
        out = dict(plans)
        for robot in free:
            cell = int(nxt[robot])
            out[robot] = [pos[robot], cell]
            self.moved += cell != pos[robot]
        return out
