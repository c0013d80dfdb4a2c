"""The lock-step world: the paper's own model, robots move cell to cell, all at once.

Each control step every robot either follows its command (the next cell of its plan), or,
with its radio link down, the last plan it received for at most K moves, stopping early at
its sector's exit-way (K-step redundancy on the robot's side), or, held by a motion delay,
stays. Every command and every offline move is checked against the floor first
(`whsumo.engine.move_check`): an illegal one (a plan that starts elsewhere, a move that is not
an edge, two robots committed to one cell, a swap) is a planner error, and the robot stays.
The robots' onboard collision avoidance is `resolve_moves`: a robot moves into a cell only if
the cell is free or its occupant leaves it in the same step (chains and full rotations move
together); two robots heading for one cell, or a swap, stop (`safety_stops`: at level 0 they
are planner bugs too, since nothing delays a robot). The world's independent collision
monitor is `count_conflicts`: after every step it compares the cells the robots were in with
the cells they are in now, whatever moved them, and counts vertex conflicts (two robots in one
cell) and swaps (two robots trading cells) as `collisions`. With a sound `resolve_moves` the
count is 0; it exists so that a fault of the avoidance, or of whatever else moves a robot,
shows. This module never imports SUMO.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from whsumo.engine.faults import FaultInjector
from whsumo.engine.move_check import NOT_AN_EDGE, MoveCheck
from whsumo.layout.floor import Layout
from whsumo.plan.contract import LINK_LOST, Commands, FaultEvent, Observation
from whsumo.plan.redundancy import next_move_disconnected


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
    """The paper's discrete floor (see module doc), starting with robots in `start_cells`."""

    name = "discrete"

    def __init__(
        self, layout: Layout, start_cells: list[int], k: int, faults: FaultInjector
    ) -> None:
        self.layout = layout
        self.k = k
        self.faults = faults
        self.pos = list(start_cells)
        n = len(self.pos)
        self.last_plan: list[Sequence[int]] = [[c] for c in self.pos]
        self.moves_offline = [0] * n
        self.exitways = [frozenset(s.exitways) for s in layout.sectors]
        self.sector_of = layout.sector_of.tolist()
        self.collisions = 0  # the executed moves' vertex and swap conflicts (module doc)
        self.check = MoveCheck(layout.graph)
        self.steps_done = 0
        self.centres = np.stack(
            [(layout.x + 0.5) * layout.cell_m, (layout.y + 0.5) * layout.cell_m], axis=1
        )
        self.headings = np.zeros(n)  # the direction of each robot's last move
        self._delayed = np.zeros(n, dtype=bool)
        self._link_step = 0  # the step whose link faults have been drawn
        self._link_events: list[FaultEvent] = []

    def observe(self) -> Observation:
        step = self.steps_done + 1
        if self._link_step < step:
            self._link_events = self.faults.links(step)
            self._link_step = step
            for event in self._link_events:
                if event.kind == LINK_LOST:
                    self.moves_offline[event.robot] = 0
        return Observation(
            step=step,
            cells=list(self.pos),
            connected=list(self.faults.connected),
            delayed=self._delayed,
            events=tuple(self._link_events),
            positions=self.centres[self.pos],
            headings=self.headings.copy(),
        )

    def apply(self, commands: Commands) -> Observation:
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
        plans = commands.plans
        refused = self.check.refuse_commands(
            step, pos, {r: plans[r] for r in sorted(plans) if connected[r]}
        )
        target = {}
        for robot in range(len(pos)):
            if connected[robot]:
                plan = plans.get(robot)
                if plan is None:
                    nxt = pos[robot]
                elif robot in refused:
                    nxt = pos[robot]  # an illegal command is not carried out, nor followed later
                    self.last_plan[robot] = [pos[robot]]
                else:
                    nxt = plan[1] if len(plan) > 1 else plan[0]
                    self.last_plan[robot] = plan
            else:
                nxt = next_move_disconnected(
                    self.last_plan[robot],
                    pos[robot],
                    self.moves_offline[robot],
                    self.k,
                    self.exitways[self.sector_of[pos[robot]]],
                )
                if not self.check.legal(pos[robot], nxt):
                    # Offline, it follows its last plan, which jumps here: it stops instead.
                    self.check.record(step, robot, NOT_AN_EDGE, [pos[robot], nxt])
                    self.last_plan[robot] = [pos[robot]]
                    nxt = pos[robot]
            if delayed[robot]:
                nxt = pos[robot]
            if nxt != pos[robot]:
                target[robot] = nxt
        before = list(pos)
        stops, movers = resolve_moves(pos, target)
        self.collisions += count_conflicts(before, self.pos)
        for robot in movers:
            if not connected[robot]:
                self.moves_offline[robot] += 1
        if movers:
            dx, dy = (
                self.centres[[pos[r] for r in movers]] - self.centres[[before[r] for r in movers]]
            ).T
            self.headings[movers] = np.arctan2(dy, dx)
        self.steps_done = step
        self._delayed = delayed
        return Observation(
            step=step,
            cells=list(pos),
            connected=list(connected),
            delayed=delayed,
            events=tuple(delay_events),
            safety_stops=stops,
            positions=self.centres[pos],
            headings=self.headings.copy(),
        )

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
        return {}
