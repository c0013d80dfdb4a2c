"""Test helpers for the executor: a tiny grid, prioritised space-time A*, a lock-step floor.

The planner is deliberately simple (breadth-first search over (cell, time), unit steps, with
vertex, swap and parked-at-goal reservations of the robots planned before); it gives the
collision-free plans the executor must carry out. The floor moves robots as `Executor.moves`
says and checks every step for vertex conflicts, swaps and (strict mode) following at less
than one cell.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping, Sequence

import networkx as nx
import numpy as np

from whsumo.execute import Executor


def grid(width: int, height: int, blocked: Sequence[int] = ()) -> nx.Graph:
    """A 4-connected grid, cells numbered y * width + x, without the `blocked` cells."""
    graph = nx.Graph()
    for y in range(height):
        for x in range(width):
            cell = y * width + x
            graph.add_node(cell)
            if x + 1 < width:
                graph.add_edge(cell, cell + 1)
            if y + 1 < height:
                graph.add_edge(cell, cell + width)
    graph.remove_nodes_from(blocked)
    return graph


def space_time_path(
    graph: nx.Graph,
    start: int,
    goal: int,
    taken: set[tuple[int, int]],
    swaps: set[tuple[int, int, int]],
    parked: dict[int, int],
    closed: set[int],
    horizon: int,
) -> list[int] | None:
    """Shortest path start -> goal in (cell, time) avoiding the reservations, then parked at
    the goal for good; None if there is none within `horizon` steps."""
    last_use = {cell: t for cell, t in taken}
    for cell, t in taken:
        last_use[cell] = max(last_use[cell], t)
    parent: dict[tuple[int, int], tuple[int, int] | None] = {(start, 0): None}
    queue = deque([(start, 0)])
    while queue:
        cell, t = queue.popleft()
        if cell == goal and last_use.get(goal, -1) < t:
            path = []
            node: tuple[int, int] | None = (cell, t)
            while node is not None:
                path.append(node[0])
                node = parent[node]
            return path[::-1]
        if t == horizon:
            continue
        for nxt in [cell, *sorted(graph[cell])]:
            state = (nxt, t + 1)
            if state in parent or state in taken or nxt in closed:
                continue
            if (nxt, cell, t) in swaps or parked.get(nxt, horizon + 1) <= t + 1:
                continue
            parent[state] = (cell, t)
            queue.append(state)
    return None


def prioritised_plans(
    graph: nx.Graph,
    starts: Mapping[int, int],
    goals: Mapping[int, int],
    horizon: int,
    closed: set[int] = frozenset(),  # type: ignore[assignment]
    gap: bool = False,
) -> dict[int, list[int]] | None:
    """Collision-free plans for the robots of `starts`, all of one length; None when no
    priority order tried (id order, then each robot away from its goal first) finds paths.

    With `gap`, no robot enters a cell another one stood in the step before (no following
    closely, no rotation): plans that the strict mode runs without a cycle.
    """
    robots = sorted(starts)
    orders = [robots] + [
        [r] + [o for o in robots if o != r] for r in robots if starts[r] != goals[r]
    ]
    for order in orders:
        plans = _plans_in_order(graph, starts, goals, horizon, closed, order, gap)
        if plans is not None:
            return plans
    return None


def _plans_in_order(graph, starts, goals, horizon, closed, order, gap):
    spread = (-1, 0, 1) if gap else (0,)
    taken_by: dict[tuple[int, int], set[int]] = {}

    def take(robot: int, cell: int, t: int) -> None:
        for dt in spread:
            taken_by.setdefault((cell, t + dt), set()).add(robot)

    for robot, cell in starts.items():
        take(robot, cell, 0)
    swaps: set[tuple[int, int, int]] = set()
    parked: dict[int, int] = {}
    plans: dict[int, list[int]] = {}
    for robot in order:
        mine = {state for state, owners in taken_by.items() if owners - {robot}}
        path = space_time_path(
            graph, starts[robot], goals[robot], mine, swaps, parked, set(closed), horizon
        )
        if path is None:
            return None
        for t, cell in enumerate(path):
            take(robot, cell, t)
            if t:
                swaps.add((path[t - 1], cell, t - 1))
        parked[path[-1]] = len(path) - 1 - (1 if gap else 0)
        plans[robot] = path
    if not plans:
        return {}
    width = max(len(p) for p in plans.values())
    return {r: p + [p[-1]] * (width - len(p)) for r, p in plans.items()}


class Floor:
    """A lock-step floor driven by an executor; records every violation it sees."""

    def __init__(self, executor: Executor, strict: bool = False) -> None:
        self.executor = executor
        self.strict = strict
        self.violations: list[str] = []
        self.moves = 0

    def step(self, step: int, held: np.ndarray) -> int:
        """Carry out one step; returns how many robots moved."""
        before = self.executor.cells.copy()
        targets = self.executor.moves(held, step)
        movers = np.nonzero(targets >= 0)[0]
        if np.any(held[movers]):
            self.violations.append(f"step {step}: a held robot moved")
        after = before.copy()
        after[movers] = targets[movers]
        if len(set(after.tolist())) < after.size:
            self.violations.append(f"step {step}: vertex conflict {after.tolist()}")
        where = {int(c): r for r, c in enumerate(before.tolist())}
        for r in movers.tolist():
            other = where.get(int(after[r]))
            if other is not None and other != r and after[other] == before[r]:
                self.violations.append(f"step {step}: robots {r} and {other} swap")
            if self.strict and other is not None and other != r:
                self.violations.append(f"step {step}: robot {r} follows {other} too close")
        self.executor.observe(after)
        self.moves += movers.size
        return movers.size


def run(
    executor: Executor,
    floor: Floor,
    steps: int,
    held: Callable[[int], np.ndarray],
    replan: Callable[[int], Mapping[int, Sequence[int]] | None] | None = None,
    links: Callable[[int], np.ndarray] | None = None,
    goals: np.ndarray | None = None,
) -> int:
    """Run until every robot finished its plan (or stands at its goal); returns the steps."""
    for step in range(steps):
        if links is not None:
            executor.set_links(links(step))
        if replan is not None:
            plans = replan(step)
            if plans:
                executor.submit(step, plans)
        at_goal = executor.cells == goals if goals is not None else executor.finished
        if at_goal.all() and executor.finished.all():
            return step
        floor.step(step, held(step))
    return steps
