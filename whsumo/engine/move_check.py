"""The system's check of every commanded move against the floor: planner errors.

A controller's plan is carried out only where it is legal on the floor. `MoveCheck` refuses,
and counts as planner errors (`count`, the first `KEEP` described in `first`: step, robot,
what, cells):

- a plan that does not start at the robot's cell (`starts elsewhere`);
- a move that is not an edge of the floor's move graph (`not an edge`), whether it is a
  connected robot's next move, a cell of the movement authority SUMO is given, or any move of
  a plan the lock-step world's executor is given (`legal_plans`: a robot that loses its link
  drives on it);
- two robots committed to one cell in the same step (`one cell`: the committed next cells of
  the robots commanded this step, a robot that stays committed to its own cell), and two
  robots committed to trade cells (`swap`);
- a plan that orders two robots one way at one cell and the other way at another, so that no
  execution can carry it out (`cycle`: the executor's refusal, `whsumo.execute`).

A refused robot does not make the illegal move: it stays where it is (a legal prefix of an
authority, or of a plan, is kept). These are apart from `safety_stops` (moves the robots' own
collision avoidance held back) and from the collision monitor: a planner error is the
planner's fault, seen on its commands, never a fault of the world's making.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence

import networkx as nx
import numpy as np

KEEP = 10  # planner errors described in the summary

STARTS_ELSEWHERE = "starts elsewhere"
NOT_AN_EDGE = "not an edge"
ONE_CELL = "one cell"
SWAP = "swap"
CYCLE = "cycle"


class MoveCheck:
    """Planner errors on one floor's move graph (see module doc)."""

    def __init__(self, graph: nx.DiGraph) -> None:
        # The floor's moves as they are when the world is built: the floor's graph object is
        # shared with the controller and its policies, and a policy that added an edge to it
        # must not make its own illegal move legal.
        self.edges = frozenset(graph.edges)
        self.cells = max(graph.nodes, default=-1) + 1
        # every move of the floor as one sorted code (from * cells + to), for whole plans at once
        self.edge_codes = np.unique(
            np.array([u * self.cells + v for u, v in self.edges], dtype=np.int64)
        )
        self.count = 0
        self.first: list[dict] = []

    def legal(self, here: int, there: int) -> bool:
        """A robot may go from `here` to `there` in one step: it waits or follows an edge."""
        return here == there or (here, there) in self.edges

    def record(
        self, step: int, robot: int, what: str, cells: Sequence[int], other: int | None = None
    ) -> None:
        """Count one planner error (and describe it, if it is among the first `KEEP`): `cells`
        are the robot's cell and the cell(s) it was sent to, `other` the robot it conflicts
        with."""
        self.count += 1
        if len(self.first) < KEEP:
            error = {"step": step, "robot": robot, "what": what, "cells": [int(c) for c in cells]}
            if other is not None:
                error["with"] = other
            self.first.append(error)

    def refuse_commands(
        self, step: int, pos: Sequence[int], plans: Mapping[int, Sequence[int]]
    ) -> set[int]:
        """The commanded robots (`plans`: robot -> its plan, connected robots only) whose
        command this step is illegal, each recorded: a plan that starts elsewhere, a first move
        that is not an edge, two robots committed to one cell, a swap. Every robot committed to
        a shared cell is refused except one that stays there; both robots of a swap are."""
        refused: set[int] = set()
        nxt: dict[int, int] = {}
        for robot in sorted(plans):
            plan = plans[robot]
            here = pos[robot]
            to = plan[1] if len(plan) > 1 else plan[0]
            if plan[0] != here:
                self.record(step, robot, STARTS_ELSEWHERE, [here, *plan[:2]])
                refused.add(robot)
            elif not self.legal(here, to):
                self.record(step, robot, NOT_AN_EDGE, [here, to])
                refused.add(robot)
            else:
                nxt[robot] = to
        into: dict[int, list[int]] = defaultdict(list)
        for robot, cell in nxt.items():
            into[cell].append(robot)
        for cell, robots in into.items():
            if len(robots) < 2:
                continue
            for robot in robots:
                if pos[robot] != cell:
                    other = min(r for r in robots if r != robot)
                    self.record(step, robot, ONE_CELL, [pos[robot], cell], other)
                    refused.add(robot)
        at = {pos[robot]: robot for robot in nxt}
        for robot, cell in nxt.items():
            if cell == pos[robot]:
                continue  # it stays: no swap (a world may see two robots in one cell)
            partner = at.get(cell)
            if partner is not None and partner != robot and nxt.get(partner) == pos[robot]:
                self.record(step, robot, SWAP, [pos[robot], cell], partner)
                refused.add(robot)
        return refused

    def legal_prefix(self, step: int, robot: int, start: int, cells: list[int]) -> list[int]:
        """`cells` (where `robot` at `start` is to drive, in order) up to the first move that is
        not an edge; a cut is recorded."""
        here = start
        for i, cell in enumerate(cells):
            if not self.legal(here, cell):
                self.record(step, robot, NOT_AN_EDGE, [here, cell])
                return cells[:i]
            here = cell
        return cells

    def legal_plans(
        self, step: int, plans: Mapping[int, Sequence[int]]
    ) -> dict[int, Sequence[int]]:
        """`plans` (robot -> plan), each cut before its first move that is not an edge, the
        cut recorded: an executor carries a plan out beyond its first move (a robot that loses
        its link drives on it), so every move of it must be legal. All plans are checked at
        once (one sorted search over the floor's moves)."""
        robots = sorted(plans)
        if not robots:
            return {}
        lengths = np.fromiter((len(plans[r]) for r in robots), dtype=np.int64, count=len(robots))
        flat = np.fromiter(
            (cell for r in robots for cell in plans[r]), dtype=np.int64, count=int(lengths.sum())
        )
        here, there = flat[:-1], flat[1:]
        inside = (here >= 0) & (here < self.cells) & (there >= 0) & (there < self.cells)
        code = np.where(inside, here * self.cells + there, 0)
        at = np.minimum(np.searchsorted(self.edge_codes, code), max(self.edge_codes.size - 1, 0))
        ok = here == there
        if self.edge_codes.size:
            ok |= inside & (self.edge_codes[at] == code)
        ends = np.cumsum(lengths) - 1
        ok[ends[:-1]] = True  # the last cell of one plan and the first of the next: no move
        bad = np.nonzero(~ok)[0]
        if bad.size == 0:
            return dict(plans)
        legal = dict(plans)
        row = np.searchsorted(ends, bad)  # the plan each bad move is in
        first_bad: dict[int, int] = {}
        for index, plan_row in zip(bad.tolist(), row.tolist(), strict=True):
            first_bad.setdefault(plan_row, index)
        starts = ends - lengths + 1
        for plan_row, index in first_bad.items():
            robot = robots[plan_row]
            self.record(step, robot, NOT_AN_EDGE, [int(flat[index]), int(flat[index + 1])])
            legal[robot] = list(plans[robot][: index - int(starts[plan_row]) + 1])
        return legal
