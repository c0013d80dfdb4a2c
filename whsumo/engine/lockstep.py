"""The lock-step world: the paper's own model, robots move cell to cell, all at once.

Plans are carried out through the execution layer (`whsumo.execute`): one `Executor` in
lock-step mode, kept over the run, holds every robot's remaining plan as a temporal plan graph
and each control step says which robots move (`Executor.moves`): a robot enters a cell only
after every robot planned to pass it earlier has left it (or leaves it in the same step, not a
swap). A motion delay holds a robot; the robots planned behind it wait on it, without a
replan. The authorities are sent again at the end of every step (cells vacated in it
included); a robot whose link is down receives nothing: it drives on the last authority it
received (at most K cells, cut at the first exit-way: K-step redundancy; the released cells,
each entered at its planned step), reported with the link loss, and the others wait on it
where their plans pass after it. A robot whose link comes back and breaks again in one draw
hears the executor for that instant (`Executor.hear`): it takes a fresh authority along the
plan it was following, as it would have, had it lost its link there.

Every command is checked against the floor first (`whsumo.engine.move_check`): an illegal one (a
plan that starts elsewhere, a move that is not an edge, two robots committed to one cell, a
swap) is a planner error, and the robot stays (a plan is cut before its first move that is not
an edge); so is a new plan the executor refuses as closing a dependency cycle when its first
move meets another robot's move of the step (a swap with a robot keeping its plan). Other cycles
lie later in the plans' horizon, which a rolling planner replans before it comes: the robot
keeps its remaining plan (`plans_held` counts them). The robots' onboard collision avoidance is
`resolve_moves`, behind the executor: a robot moves into a cell only if the cell is free or its
occupant leaves it in the same step (chains and full rotations move together); two robots
heading for one cell, or a swap, stop (`safety_stops`). With the executor in front it refuses
nothing; it stays as the world's backstop. The world's independent collision monitor is
`count_conflicts`: after every step it compares the cells the robots were in with the cells they
are in now, whatever moved them, and counts vertex conflicts (two robots in one cell) and swaps
(two robots trading cells) as `collisions`. This module never imports SUMO.
"""

from __future__ import annotations

import numpy as np

from whsumo.engine.faults import FaultInjector
from whsumo.engine.move_check import CYCLE, MoveCheck
from whsumo.execute import LOCKSTEP, Executor
from whsumo.execute.executor import CYCLE as EXECUTOR_CYCLE
from whsumo.layout.floor import Layout
from whsumo.plan.contract import LINK_BACK, LINK_LOST, Commands, FaultEvent, Sensed


def resolve_moves(pos: list[int], target: dict[int, int]) -> tuple[int, list[int]]:
    """Apply the moves robot -> target cell to `pos` in place; returns (stops, movers).

    `stops` counts the moves the robots' own collision avoidance refused.
    """
    target = dict(target)
    occupant = {cell: robot for robot, cell in enumerate(pos)}
    stops = 0
    claimed: set[int] = set()
    for robot in sorted(target):
        if target[robot] in claimed:  # two robots heading for one cell: the later one stops
            del target[robot]
            stops += 1
        else:
            claimed.add(target[robot])
    changed = True
    while changed:
        changed = False
        for robot in sorted(target):
            other = occupant.get(target[robot])
            if other is None or other == robot:
                continue
            if other not in target or target[other] == pos[robot]:
                del target[robot]  # the cell ahead is not being vacated (or a swap)
                stops += 1
                changed = True
    for robot, cell in target.items():
        pos[robot] = cell
    return stops, sorted(target)


def count_conflicts(before: list[int], after: list[int]) -> int:
    """Vertex conflicts (robots sharing a cell after the step) plus swaps (two robots that
    traded cells in it), from the cells alone: `after` is what was executed."""
    vertex = len(after) - len(set(after))
    where = {cell: robot for robot, cell in enumerate(before)}
    swaps = sum(
        1
        for robot, cell in enumerate(after)
        if cell != before[robot]
        and where.get(cell) is not None
        and after[where[cell]] == before[robot]
        and where[cell] > robot
    )
    return vertex + swaps


class LockstepWorld:
    """The paper's discrete floor (see module doc), starting with robots in `start_cells`;
    a robot whose link is down drives on at most `k` cells of its authority."""

    name = "discrete"

    def __init__(
        self, layout: Layout, start_cells: list[int], k: int, faults: FaultInjector
    ) -> None:
        self.layout = layout
        self.k = k
        self.faults = faults
        self.pos = list(start_cells)
        n = len(self.pos)
        exitways = {cell for sector in layout.sectors for cell in sector.exitways}
        self.executor = Executor(self.pos, mode=LOCKSTEP, max_authority=k, exitways=exitways)
        self.collisions = 0  # the executed moves' vertex and swap conflicts (module doc)
        self.plans_held = 0  # new plans the executor held: they cross later in their horizon
        self.check = MoveCheck(layout.graph)
        self.steps_done = 0
        self.centres = np.stack(
            [(layout.x + 0.5) * layout.cell_m, (layout.y + 0.5) * layout.cell_m], axis=1
        )
        self.headings = np.zeros(n)  # the direction of each robot's last move
        self._delayed = np.zeros(n, dtype=bool)
        self._link_step = 0  # the step whose link faults have been drawn
        self._link_events: list[FaultEvent] = []
        self._authority: dict[int, list[int]] = {}  # of the robots whose link just broke

    def observe(self) -> Sensed:
        step = self.steps_done + 1
        if self._link_step < step:
            self._link_events = self.faults.links(step)
            self._link_step = step
            connected = self.faults.connected
            back = {e.robot for e in self._link_events if e.kind == LINK_BACK}
            self.executor.hear(step, [r for r in sorted(back) if not connected[r]])
            self.executor.set_links(connected)
            self._authority = {
                e.robot: self.executor.authority(e.robot)
                for e in self._link_events
                if e.kind == LINK_LOST
            }
        return Sensed(
            step=step,
            cells=list(self.pos),
            connected=list(self.faults.connected),
            delayed=self._delayed,
            blocked_behind=frozenset(),  # robots are told apart by their cells here
            faults=tuple(self._link_events),
            authority=self._authority,
            safety_stops=0,  # nothing has moved since the last report
            positions=self.centres[self.pos],
            headings=self.headings.copy(),
        )

    def apply(self, commands: Commands) -> Sensed:
        if commands.park_at:
            raise ValueError(
                "the lock-step world has no routing of its own: the SUMO-routing "
                "baseline needs the SUMO world"
            )
        self.observe()  # the step's link faults come first, observed or not
        step = self.steps_done + 1
        connected = self.faults.connected
        delayed, delay_events = self.faults.delays(step)
        pos = self.pos
        plans = {r: commands.plans[r] for r in sorted(commands.plans) if connected[r]}
        refused = self.check.refuse_commands(step, pos, plans)
        legal = self.check.legal_plans(step, {r: p for r, p in plans.items() if r not in refused})
        for robot in refused:  # an illegal command is not carried out, nor followed later
            legal[robot] = [pos[robot]]
        report = self.executor.submit(step, legal)
        cyclic = [r for r, why in report.refused.items() if why == EXECUTOR_CYCLE]
        meets = self._meets_now(step, legal, cyclic) if cyclic else set()
        for robot, reason in sorted(report.refused.items()):
            if reason == EXECUTOR_CYCLE and robot not in meets:
                # its first move meets nobody's: the plans cross later in their horizon,
                # which a rolling planner replans before it comes: held, not a planner error
                self.plans_held += 1
                continue
            what = CYCLE if reason == EXECUTOR_CYCLE else reason
            self.check.record(step, robot, what, [pos[robot], *legal[robot][1:2]])
        planned = self.executor.moves(delayed, step)
        held = delayed.tolist()  # the world's own faults hold a robot, whatever it was told
        target = {
            r: int(c)
            for r, c in enumerate(planned.tolist())
            if c >= 0 and c != pos[r] and not held[r]
        }
        before = list(pos)
        stops, movers = resolve_moves(pos, target)
        self.executor.observe(pos)
        # the authorities sent with the step's end, for the next step: what a robot whose link
        # breaks before then drives on (cells vacated in this step included)
        self.executor.release(step + 1)
        self.collisions += count_conflicts(before, self.pos)
        if movers:
            dx, dy = (
                self.centres[[pos[r] for r in movers]] - self.centres[[before[r] for r in movers]]
            ).T
            self.headings[movers] = np.arctan2(dy, dx)
        self.steps_done = step
        self._delayed = delayed
        return Sensed(
            step=step,
            cells=list(pos),
            connected=list(connected),
            delayed=delayed,
            blocked_behind=frozenset(),
            faults=tuple(delay_events),
            authority={},  # links change only between steps
            safety_stops=stops,
            positions=self.centres[pos],
            headings=self.headings.copy(),
        )

    def _meets_now(self, step: int, legal: dict, cyclic: list[int]) -> set[int]:
        """The `cyclic` robots whose new plan's first move meets another robot's move of this
        step (into the cell another robot moves to or keeps, or a swap): the cycle is in what
        this step commits. The others' moves are their new plans' or, kept, the executor's."""
        rows, pos = self.executor.rows, self.pos
        now = [
            int(rows.cells[r, 1]) if rows.length[r] > 1 and rows.keys[r, 1] <= step + 1 else pos[r]
            for r in range(len(pos))
        ]
        for robot in cyclic:  # refused: what the planner asked of it
            now[robot] = int(legal[robot][1]) if len(legal[robot]) > 1 else pos[robot]
        meets = set()
        for robot in cyclic:
            here, there = pos[robot], now[robot]
            for other, cell in enumerate(now):
                if other != robot and (cell == there or (cell == here and pos[other] == there)):
                    meets.add(robot)
                    break
        return meets

    def safety(self) -> dict[str, int]:
        """`collisions`: vertex and swap conflicts of the executed moves (`conflicts`, its
        earlier name, is the same count); `planner_errors`: commands refused."""
        return {
            "conflicts": self.collisions,
            "collisions": self.collisions,
            "planner_errors": self.check.count,
        }

    def planner_errors(self) -> list[dict]:
        """The first planner errors (`whsumo.engine.move_check`), described."""
        return list(self.check.first)

    def describe(self, robot: int) -> dict:
        """What the executor holds for `robot`: the cells it may enter now."""
        return {"authority": self.executor.authority(robot)}
