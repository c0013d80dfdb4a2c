"""The executor: carries rolling plans out through a temporal plan graph.

Between the controller and a world. Every control step the controller submits new plans for
the robots whose link is up (`submit`); the executor rebuilds the graph over every robot's
remaining nodes (`whsumo.execute.plan_graph`) and releases to each robot the cells it may
enter now: its movement authority, the longest prefix of its remaining plan whose nodes have
every dependency done, never more than `max_authority` (K) cells (`release`). The world
reports the nodes robots reach (`advance`, or `observe` for the whole fleet at once).

Two modes:

- `lockstep` (unit steps, all robots move at once): a robot may also follow into a cell its
  previous visitor leaves in the same step, and a ring of three or more robots may rotate
  (`moves`); so a collision-free plan runs as planned when nobody is delayed.
- `strict` (kinematic worlds, SUMO): a robot enters a cell only after its previous visitor
  reached its next cell; a planned rotation is a cycle and is refused.

A kinematic world may name `junctions`: cells a robot crosses in one movement, never stopping
inside, and whose crossings a rule of its own guards (SUMO's junction connections). Their
visits are not ordered (no dependency, no cycle through them) and an authority that would end
in one ends before it: a crossing is released whole, up to the cell beyond, or not at all.

A disconnected robot (`set_links`) gets nothing new: it drives on the authority it last
received (in lock-step mode with the released nodes not yet due, entered at their planned
step), stopping at the first exit-way in it (`exitways`), and the others wait on it. A robot
heard for an instant only (its link back and lost again at once, `hear`) resumes the plan it
was cut from and gets a fresh authority on it, as it would had it lost its link there. A new
plan that would close a dependency cycle is refused for the robots on the cycle, which keep
their remaining plan (`SubmitReport.refused`: a planner error for the books). Visits already
released, and the robot in a cell, keep their place first in the cell's order, so a replan
never takes back a cell a robot may be driving into. No SUMO here: numpy and scipy's graph
routines (`whsumo.execute.plan_graph`).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from whsumo.execute.plan_graph import (
    NONE,
    RANK_OCCUPANT,
    RANK_PLANNED,
    RANK_RELEASED,
    Rows,
    cyclic_robots,
    order_visits,
    routes_from_plans,
    select,
)

LOCKSTEP = "lockstep"
STRICT = "strict"
MODES = (LOCKSTEP, STRICT)
# the granted cells a connected robot keeps through a replan, by mode (see _still_released)
COMMITTED = {LOCKSTEP: 0, STRICT: 1}

# why a submitted plan was refused (SubmitReport.refused)
UNKNOWN_ROBOT = "no such robot"
DISCONNECTED = "the robot's link is down"
EMPTY_PLAN = "empty plan"
STARTS_ELSEWHERE = "the plan starts elsewhere than the robot"
CYCLE = "it closes a dependency cycle"


class ExecutionError(ValueError):
    """A world reported a robot somewhere its movement authority did not let it go."""


@dataclass(frozen=True)
class SubmitReport:
    """What `Executor.submit` did: the plans it refused (robot -> reason) and how many times a
    dependency cycle made it refuse some; `unresolved` names robots on a cycle no refusal could
    break (empty while the executor's invariants hold)."""

    refused: Mapping[int, str] = field(default_factory=dict)
    cycles: int = 0
    unresolved: tuple[int, ...] = ()


class Executor:
    """Rolling plans over a temporal plan graph (see module doc), robots at `start_cells`."""

    def __init__(
        self,
        start_cells: Sequence[int],
        *,
        mode: str = LOCKSTEP,
        max_authority: int = 3,
        exitways: Collection[int] = (),
        junctions: Collection[int] = (),
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r}: expected one of {', '.join(MODES)}")
        if max_authority < 1:
            raise ValueError(f"max_authority {max_authority}: expected at least 1")
        self.mode = mode
        self.max_authority = max_authority
        self.exitways = np.array(sorted(exitways), dtype=np.int64)
        # cells whose visits are not ordered and where no authority ends (module doc)
        self.junctions = np.array(sorted(junctions), dtype=np.int64)
        start = np.asarray(start_cells, dtype=np.int64)
        self.n = start.size
        self.rows = Rows(
            start[:, None].copy(), np.zeros((self.n, 1), np.int64), np.ones(self.n, np.int64)
        )
        self.pred_robot = np.full((self.n, 1), NONE, dtype=np.int64)
        self.pred_col = np.full((self.n, 1), NONE, dtype=np.int64)
        self.pos = np.zeros(self.n, dtype=np.int64)  # the column of the node each robot is at
        self.granted = np.zeros(self.n, dtype=np.int64)  # the last column it may reach
        # lock-step: the last column it may reach on its own clock (see `set_links`)
        self.promised = np.zeros(self.n, dtype=np.int64)
        self.connected = np.ones(self.n, dtype=bool)
        self.now = 0  # the control step of the last submit
        # robot -> the nodes of its plan cut off when its link broke (see `hear`)
        self.tails: dict[int, list[tuple[int, int]]] = {}  # (cell, planned arrival) each
        self._robots = np.arange(self.n)

    # ---- what the executor knows -------------------------------------------------------

    @property
    def cells(self) -> np.ndarray:
        """Every robot's current cell (the node it last reached)."""
        return self.rows.cells[self._robots, self.pos]

    def remaining(self, robot: int) -> list[int]:
        """The cells `robot` is still to visit, its current one first."""
        return self.rows.cells[robot, self.pos[robot] : self.rows.length[robot]].tolist()

    def authority(self, robot: int) -> list[int]:
        """The cells `robot` may enter now, in order (as of the last `release`)."""
        return self.rows.cells[robot, self.pos[robot] + 1 : self.granted[robot] + 1].tolist()

    @property
    def finished(self) -> np.ndarray:
        """Per robot: it stands at the last node of its plan."""
        return self.pos == self.rows.length - 1

    # ---- the controller's side ---------------------------------------------------------

    def set_links(self, connected: Sequence[bool] | np.ndarray) -> None:
        """Which robots hear the executor: a disconnected one keeps its last authority, cut
        after the first exit-way in it (a robot that loses its link stops at its sector's
        exit-way, as K-step redundancy says), and its plan ends there: it drives no farther
        until it is heard again, so the cells of its plan beyond keep nobody waiting for it
        (the graph is rebuilt without them at the next `submit`; `hear` resumes them).

        In lock-step mode the authority a robot takes with it also holds the nodes released
        to it but not yet due (every dependency done, its planned step still ahead): on the
        lock-step floor's common clock it keeps its plan's times by itself (`moves`), so it
        follows its last plan through its waits, as K-step redundancy says, instead of
        standing at the first wait until its link is back."""
        connected = np.asarray(connected, dtype=bool).copy()
        lost = np.nonzero(self.connected & ~connected)[0]
        self.connected = connected
        self.granted[lost] = np.maximum(self.granted[lost], self.promised[lost])
        if lost.size and self.exitways.size:
            width = self.rows.cells.shape[1]
            column = self.pos[lost, None] + np.arange(self.max_authority + 1)[None, :]
            ahead = self.rows.cells[lost[:, None], np.minimum(column, width - 1)]
            exit_here = np.isin(ahead, self.exitways) & (column <= self.granted[lost, None])
            first = np.where(exit_here.any(axis=1), np.argmax(exit_here, axis=1), width)
            self.granted[lost] = np.minimum(self.granted[lost], self.pos[lost] + first)
        if lost.size:
            for robot in lost.tolist():
                cut = slice(self.granted[robot] + 1, self.rows.length[robot])
                cells, keys = self.rows.cells[robot, cut], self.rows.keys[robot, cut]
                self.tails[robot] = list(zip(cells.tolist(), keys.tolist(), strict=True))
            self.rows.length[lost] = np.minimum(self.rows.length[lost], self.granted[lost] + 1)

    def hear(self, step: int, robots: Collection[int]) -> None:
        """`robots`, disconnected, hear the executor for an instant before control step `step`
        (a link that came back and broke again at once): each resumes the plan it was cut
        from when its link broke (its remaining nodes, then the cut ones, at their planned
        steps or, late, at once) and receives a fresh authority on it, cut as a link loss
        cuts it. Without this a robot whose link keeps flickering would stand for good. A
        resumed plan that would close a dependency cycle is dropped (the robot keeps what it
        has); it is no planner's error."""
        robots = sorted(r for r in set(robots) if 0 <= r < self.n and not self.connected[r])
        if not robots:
            return
        tails = {r: self.tails.pop(r, []) for r in robots}
        plans = {r: self._timed(r, step, tails[r]) for r in robots}
        self.connected[robots] = True
        report = self.submit(step, plans)
        for robot in report.refused:
            self.tails[robot] = tails[robot]
        self.release(step)
        connected = self.connected.copy()
        connected[robots] = False
        self.set_links(connected)

    def _timed(self, robot: int, step: int, tail: Sequence[tuple[int, int]]) -> list[int]:
        """`robot`'s remaining nodes and then `tail` as a plan submitted at `step`: each node
        at its planned arrival, or the step after the one before it if that is later."""
        at = slice(self.pos[robot] + 1, self.rows.length[robot])
        cells, keys = self.rows.cells[robot, at].tolist(), self.rows.keys[robot, at].tolist()
        plan = [int(self.cells[robot])]
        for cell, key in [*zip(cells, keys, strict=True), *tail]:
            plan += [plan[-1]] * max(0, key - step - len(plan))
            plan.append(cell)
        return plan

    def submit(
        self,
        step: int,
        plans: Mapping[int, Sequence[int]],
        committed: np.ndarray | None = None,
        early: np.ndarray | None = None,
    ) -> SubmitReport:
        """Replace the remaining plans of the robots in `plans` and rebuild the graph.

        `plans[r][0]` must be the cell the robot is in and `plans[r][t]` where it is to be `t`
        steps after `step`. Robots without a new plan keep the rest of their last one.
        `committed` (per robot, optional) is how many of its granted cells a replanned robot
        keeps when the mode's default (`COMMITTED`) is not enough: a kinematic world whose
        robot's body is already over its next cell knows it cannot stop short of the one
        after. `early` (per robot, optional) is how many cells at the head of a plan are a
        prefix behind where the planner saw the robot (a kinematic body whose front is one
        node ahead of the node its rear is over): `plans[r][early[r]]` is where the robot is
        at `step`, so its planned arrivals are that many steps earlier than their places in
        the plan say. The visits of a cell are then ordered by the planner's own times, not
        by times one step late for every robot whose body spans two cells.
        """
        refused: dict[int, str] = {}
        unknown = [r for r in plans if not 0 <= r < self.n or len(plans[r]) == 0]
        if unknown:
            for robot in unknown:
                refused[robot] = EMPTY_PLAN if 0 <= robot < self.n else UNKNOWN_ROBOT
            plans = {r: p for r, p in plans.items() if r not in refused}
        robots, fresh = routes_from_plans(step, plans)
        if early is not None and robots.size:
            shift = np.asarray(early, dtype=np.int64)[robots]
            inside = np.arange(fresh.keys.shape[1])[None, :] < fresh.length[:, None]
            fresh.keys[:] = np.where(inside, fresh.keys - shift[:, None], fresh.keys)
        offline = ~self.connected[robots]
        elsewhere = fresh.cells[:, 0] != self.cells[robots]
        for robot in robots[offline].tolist():
            refused[robot] = DISCONNECTED
        for robot in robots[elsewhere & ~offline].tolist():
            refused[robot] = STARTS_ELSEWHERE
        use = ~offline & ~elsewhere
        kept = self._kept_rows()
        cycles = 0
        while True:
            released = self._still_released(kept, robots[use], select(fresh, use), committed)
            rows, rank = self._merge(kept, robots[use], select(fresh, use), released)
            unordered = np.isin(rows.cells, self.junctions) if self.junctions.size else None
            pred_robot, pred_col = order_visits(rows, rank, unordered)
            cyclic = cyclic_robots(rows, pred_robot, pred_col, self.mode == LOCKSTEP)
            if cyclic.size == 0:
                break
            cycles += 1
            retry = np.isin(robots, cyclic) & use
            if not retry.any():
                break  # nothing left to refuse: reported, the robots on it wait
            for robot in robots[retry].tolist():
                refused[robot] = CYCLE
            use &= ~retry
        self.rows, self.pred_robot, self.pred_col = rows, pred_robot, pred_col
        for robot in robots[use].tolist():
            self.tails.pop(robot, None)  # a new plan replaces the one its link cut
        self.now = step
        self.pos = np.zeros(self.n, dtype=np.int64)
        self.granted = released
        self.promised = released.copy()
        return SubmitReport(refused, cycles, tuple(cyclic.tolist()))

    def _kept_rows(self) -> Rows:
        """The remaining nodes of every robot, shifted so its current node is column 0."""
        width = self.rows.cells.shape[1]
        column = self.pos[:, None] + np.arange(width)[None, :]
        length = self.rows.length - self.pos
        inside = np.arange(width)[None, :] < length[:, None]
        column = np.minimum(column, width - 1)
        cells = np.where(inside, self.rows.cells[self._robots[:, None], column], NONE)
        keys = np.where(inside, self.rows.keys[self._robots[:, None], column], NONE)
        return Rows(cells, keys, length)

    def _still_released(
        self, kept: Rows, robots: np.ndarray, fresh: Rows, committed: np.ndarray | None = None
    ) -> np.ndarray:
        """Per robot the last column (of its new row) still released: what it was granted, cut
        where a fresh plan leaves the granted cells, and for a robot with a fresh plan cut to
        what the mode commits (`COMMITTED`: nothing on the lock-step floor, where a robot
        moves only when told; one cell in a kinematic world, which may be unable to stop
        short of it)."""
        released = self.granted - self.pos
        if robots.size == 0:
            return released
        keep = COMMITTED[self.mode]
        if committed is not None:
            keep = np.maximum(keep, np.asarray(committed, dtype=np.int64)[robots])
        released[robots] = np.minimum(released[robots], keep)
        width = min(kept.cells.shape[1], fresh.cells.shape[1])
        same = fresh.cells[:, :width] == kept.cells[robots, :width]
        same &= np.arange(width)[None, :] <= released[robots, None]
        agree = np.where(same.all(axis=1), width, np.argmin(same, axis=1)) - 1
        released[robots] = np.minimum(released[robots], agree)
        return released

    def _merge(
        self, kept: Rows, robots: np.ndarray, fresh: Rows, released: np.ndarray
    ) -> tuple[Rows, np.ndarray]:
        """Kept rows with the fresh plans of `robots` in their place, and every node's rank."""
        width = max(kept.cells.shape[1], fresh.cells.shape[1])
        cells = np.full((self.n, width), NONE, dtype=np.int64)
        keys = np.full((self.n, width), NONE, dtype=np.int64)
        cells[:, : kept.cells.shape[1]] = kept.cells
        keys[:, : kept.keys.shape[1]] = kept.keys
        length = kept.length.copy()
        cells[robots] = NONE
        cells[robots, : fresh.cells.shape[1]] = fresh.cells
        keys[robots, : fresh.keys.shape[1]] = fresh.keys
        length[robots] = fresh.length
        width = int(length.max())  # no wider than the longest remaining plan
        cells, keys = cells[:, :width], keys[:, :width]
        column = np.arange(width)[None, :]
        rank = np.where(column <= released[:, None], RANK_RELEASED, RANK_PLANNED).astype(np.int8)
        rank[:, 0] = RANK_OCCUPANT
        return Rows(cells, keys, length), rank

    # ---- the world's side --------------------------------------------------------------

    def release(self, step: int | None = None, front: np.ndarray | None = None) -> np.ndarray:
        """Per robot how many cells ahead it may enter now (its authority; `authority(r)`
        lists them) during control step `step` (the last submitted one by default). A
        disconnected robot keeps what it was last granted.

        A node is released when every dependency is done and the robot, driving on without a
        wait, would not reach it before its planned step: a robot never runs ahead of its
        plan, whose waits may be meant (a service, an entryway not yet granted); a robot
        behind its plan drives on. `front` (per robot, optional, a kinematic world's) is how
        many nodes ahead of its node a robot's front already is (its body over two cells):
        it reaches the nodes ahead that much sooner (never more than it really is: it would
        run ahead of its plan).
        """
        now = self.now if step is None else step
        column = np.arange(self.rows.cells.shape[1])[None, :]
        lead = np.maximum(self.pred_robot, 0)
        done = (self.pred_robot < 0) | (self.pos[lead] >= self.pred_col + 1)
        # a robot's own earlier visit of the cell: its plan's order has it left by then
        done |= self.pred_robot == self._robots[:, None]
        done &= column < self.rows.length[:, None]
        ahead = self.pos if front is None else self.pos + np.asarray(front, dtype=np.int64)
        due = self.rows.keys <= now + column - ahead[:, None]
        reach = self._reach(done & due)
        if self.mode == LOCKSTEP:  # what a robot takes with it if its link breaks now
            self.promised = np.maximum(reach, self._reach(done))
        # a cell once granted stays granted (it keeps its place first in the cell's order): a
        # kinematic robot may already be unable to stop short of it
        self.granted = np.maximum(self.granted, np.where(self.connected, reach, self.pos))
        return self.granted - self.pos

    def _reach(self, ok: np.ndarray) -> np.ndarray:
        """Per robot the last column of the run of `ok` nodes after its own, at most
        `max_authority` ahead, never inside a junction (cut before it)."""
        column = np.arange(ok.shape[1])[None, :]
        ok = ok | (column <= self.pos[:, None])
        ok = np.concatenate([ok, np.zeros((self.n, 1), dtype=bool)], axis=1)
        reach = np.minimum(np.argmin(ok, axis=1) - 1, self.pos + self.max_authority)
        if self.junctions.size:
            stop = ~np.isin(self.rows.cells, self.junctions) | (column <= self.pos[:, None])
            reach = np.where(stop & (column <= reach[:, None]), column, 0).max(axis=1)
        return reach

    def moves(self, held: np.ndarray | None = None, step: int | None = None) -> np.ndarray:
        """Lock-step: per robot the cell it moves to in control step `step` (the last
        submitted one by default), `-1` to stay.

        `held` marks robots that cannot move this step (motion delays). A robot moves to its
        next node when that node is released to it (a disconnected one in lock-step mode not
        before the node's planned step: see `set_links`); in `lockstep` mode a connected robot also
        follows into a cell whose occupant leaves it in the same step (not a swap), chains and
        rotations of three or more at once.
        """
        now = self.now if step is None else step
        self.release(now)
        free = np.ones(self.n, dtype=bool) if held is None else ~np.asarray(held, dtype=bool)
        nxt = self.pos + 1
        has_next = nxt < self.rows.length
        nxt = np.minimum(nxt, self.rows.cells.shape[1] - 1)
        base = free & has_next & (self.granted >= self.pos + 1)
        go = base
        if self.mode == LOCKSTEP:
            due = self.rows.keys[self._robots, nxt] <= now + 1
            base &= due | self.connected  # offline, a robot keeps its plan's times itself
            candidate = free & has_next & due & ~base & self.connected
            go = base | self._followers(candidate, nxt, base)
        self.granted = np.where(go, np.maximum(self.granted, self.pos + 1), self.granted)
        return np.where(go, self.rows.cells[self._robots, nxt], NONE)

    def _followers(self, candidate: np.ndarray, nxt: np.ndarray, base: np.ndarray) -> np.ndarray:
        """The candidates that follow their cell's occupant out in this step (greatest fixed
        point: chains behind a mover, and rings of three or more)."""
        leader = self.pred_robot[self._robots, nxt]
        leader_col = self.pred_col[self._robots, nxt]
        safe_leader = np.maximum(leader, 0)
        leader_next = np.minimum(leader_col + 1, self.rows.cells.shape[1] - 1)
        candidate = (
            candidate
            & (leader >= 0)
            & (self.pos[safe_leader] == leader_col)  # the leader is in the cell now
            & (leader_col + 1 < self.rows.length[safe_leader])  # and has somewhere to go
            & (self.rows.cells[safe_leader, leader_next] != self.cells)  # that is not a swap
        )
        go = candidate.copy()
        while True:
            moving = base | go
            still = candidate & moving[safe_leader]
            if np.array_equal(still, go):
                return go
            go = still

    def advance(self, robot: int, cell: int) -> None:
        """`robot` reached `cell`, a node of its authority (or stays where it is)."""
        start, end = self.pos[robot], self.granted[robot]
        ahead = self.rows.cells[robot, start : end + 1]
        hit = np.nonzero(ahead == cell)[0]
        if hit.size == 0:
            raise ExecutionError(
                f"robot {robot} reported in cell {cell}, outside its authority {ahead.tolist()}"
            )
        self.pos[robot] = start + hit[0]

    def observe(
        self, cells: Sequence[int] | np.ndarray, straddling: np.ndarray | None = None
    ) -> None:
        """Every robot's cell as the world senses it: advance those that reached a node of
        their authority (the first such node), as `advance` does robot by robot. A robot
        marked `straddling` (a kinematic body whose front is in `cells` while its rear is
        still over the node before) is advanced to that node before only: it has not left it.
        """
        cells = np.asarray(cells, dtype=np.int64)
        moved = np.nonzero(cells != self.cells)[0]
        if moved.size == 0:
            return
        width = self.rows.cells.shape[1]
        span = self.granted[moved] - self.pos[moved]
        column = self.pos[moved, None] + 1 + np.arange(max(int(span.max()), 1))[None, :]
        inside = column <= self.granted[moved, None]
        ahead = self.rows.cells[moved[:, None], np.minimum(column, width - 1)]
        hit = inside & (ahead == cells[moved, None])
        found = hit.any(axis=1)
        if not found.all():
            robot = int(moved[np.argmin(found)])
            self.advance(robot, int(cells[robot]))  # raises, naming the robot
        reached = column[np.arange(moved.size), np.argmax(hit, axis=1)]
        if straddling is not None:
            reached -= np.asarray(straddling, dtype=bool)[moved]
        self.pos[moved] = reached

    def place(self, robot: int, cell: int) -> None:
        """The world found `robot` in `cell`, which its authority did not let it reach (a
        kinematic world's fault, for the caller to count): its remaining plan becomes that
        cell alone, and the robots planned after it there wait until the next `submit`."""
        self.rows.cells[robot, 0] = cell
        self.rows.keys[robot, 0] = self.now
        self.rows.length[robot] = 1
        self.pred_robot[robot] = NONE
        self.pred_col[robot] = NONE
        self.pos[robot] = 0
        self.granted[robot] = 0
        self.promised[robot] = 0
