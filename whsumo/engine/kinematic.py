"""Plans into the executor for a kinematic world (SUMO; used by `SumoWorld`).

A SUMO robot is told where to stop (its SUMO authority, a prefix of the movement authority the
executor released) and cannot always be stopped short of it again; its body may be over two
cells, the executor's node (the cell behind) and the cell its front (or centre) is in. So each
step, before a replan reaches the executor (`anchor_plans`): a plan from the front's cell is
prefixed with the nodes behind it, the cells SUMO was told stay released (`committed`), and a
plan that leaves them is not taken: the robot keeps its remaining plan until it agrees again.
A plan the executor refuses as a cycle is told apart (`split_cycles`): a cycle the planner's
own plans do not close on its model of the floor (a rotation, a ring of robots each moving into
the next one's cell, which the lock-step floor carries out and no kinematic robot can start;
or one through what the world keeps) is held, the robots waiting on their remaining plans; a
cycle of the planner's own plans is a planner error. No SUMO here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from whsumo.execute import LOCKSTEP, Executor, SubmitReport
from whsumo.execute.executor import CYCLE


def anchor_plans(
    executor: Executor,
    front: Sequence[int],
    plans: Mapping[int, Sequence[int]],
    told: Mapping[int, Sequence[int]],
) -> tuple[dict[int, list[int]], np.ndarray, list[int]]:
    """The plans to submit, the granted cells each robot keeps (`Executor.submit`'s
    `committed`), and the robots whose plan was not taken (it leaves cells SUMO was told).

    `front[r]` is the cell a robot is observed in (where its plan starts), `told[r]` the cells
    SUMO was told to take it through, in order, beyond the cell it was in then.
    """
    out: dict[int, list[int]] = {}
    committed = np.zeros(executor.n, dtype=np.int64)
    kept: list[int] = []
    at = executor.cells.tolist()
    for robot in sorted(set(plans) | set(told)):
        here, told_cells, plan = front[robot], told.get(robot, ()), plans.get(robot)
        if at[robot] == here and not told_cells:
            if plan is not None:
                out[robot] = list(plan)  # nothing to keep beyond the default: as it is
            continue
        remaining = executor.remaining(robot)
        ahead = remaining.index(here) if here in remaining else 0
        last = next((c for c in reversed(told_cells) if c in remaining), None)
        upto = max(ahead, remaining.index(last) if last is not None else 0)
        committed[robot] = upto
        if plan is None:
            continue
        anchored = [*remaining[:ahead], *plan]
        if upto > ahead and _nodes(anchored, upto + 1) != remaining[: upto + 1]:
            kept.append(robot)  # it leaves what SUMO was told: not carried out
            continue
        out[robot] = anchored
    return out, committed, kept


def _nodes(cells: Sequence[int], count: int) -> list[int]:
    """The first `count` distinct successive cells of `cells` (waits compressed)."""
    nodes: list[int] = []
    for cell in cells:
        if not nodes or cell != nodes[-1]:
            nodes.append(cell)
            if len(nodes) == count:
                break
    return nodes


def split_cycles(
    step: int,
    front: Sequence[int],
    plans: Mapping[int, Sequence[int]],
    report: SubmitReport,
    connected: Sequence[bool],
) -> tuple[list[int], list[int]]:
    """The robots whose plans `report` refused as a cycle: (held, planner errors), sorted.

    A refusal is the planner's error when its plans (`plans`, as the planner made them from
    the cells it saw, `front`) close a cycle on the planner's own model of the floor, the
    lock-step mode, where a ring may move at once; otherwise (a rotation, or a cycle through
    the nodes a robot's rear is over and the cells SUMO was told) the world holds it."""
    cycles = sorted(r for r, why in report.refused.items() if why == CYCLE)
    if not cycles:
        return [], []
    unit = Executor(front, mode=LOCKSTEP)
    unit.set_links(connected)
    report = unit.submit(step, {r: plans[r] for r in cycles})
    errors = {r for r, why in report.refused.items() if why == CYCLE}
    return [r for r in cycles if r not in errors], [r for r in cycles if r in errors]
