"""Helpers of the planner tests: small move graphs, reverse-BFS distances and a rolling loop
that commits every agent's first move and checks the committed moves for conflicts."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

from whsumo.plan.motion import Agent, Reservations, SectorWorld, plan_sector


def succ_from_edges(n: int, edges: Sequence[tuple[int, int]]) -> list[list[int]]:
    succ: list[list[int]] = [[] for _ in range(n)]
    for u, v in edges:
        if v not in succ[u]:
            succ[u].append(v)
    return succ


def two_way(pairs: Sequence[tuple[int, int]]) -> list[tuple[int, int]]:
    return [e for u, v in pairs for e in ((u, v), (v, u))]


def dist_to(succ: Sequence[Sequence[int]], goal: int) -> dict[int, int]:
    """Moves to `goal` from every cell that can reach it (BFS on reversed moves)."""
    pred: list[list[int]] = [[] for _ in succ]
    for u, vs in enumerate(succ):
        for v in vs:
            pred[v].append(u)
    dist = {goal: 0}
    queue = deque([goal])
    while queue:
        cell = queue.popleft()
        for p in pred[cell]:
            if p not in dist:
                dist[p] = dist[cell] + 1
                queue.append(p)
    return dist


def by_id(agent_id: int, cell: int, goal: int, dist: dict[int, int]) -> tuple:
    return (agent_id,)


def by_distance(agent_id: int, cell: int, goal: int, dist: dict[int, int]) -> tuple:
    """The engine's order within a sector: nearer to its goal first, then robot id."""
    return (dist.get(cell, 1 << 20), agent_id)


def check_moves(
    succ: Sequence[Sequence[int]],
    before: Sequence[int],
    after: Sequence[int],
    halted: Sequence[bool] = (),
) -> None:
    """Committed moves: waits or graph edges, no two agents in one cell, no swaps."""
    n = len(before)
    assert len(set(after)) == n, f"vertex conflict: {before} -> {after}"
    for i in range(n):
        assert after[i] == before[i] or after[i] in succ[before[i]], (
            f"agent {i} jumps {before[i]} -> {after[i]}"
        )
        if halted and halted[i]:
            assert after[i] == before[i], f"halted agent {i} moved"
        for j in range(i + 1, n):
            assert not (
                after[i] == before[j] and after[j] == before[i] and before[i] != after[i]
            ), f"swap of {i} and {j}: {before} -> {after}"


def rolling(
    world: SectorWorld,
    starts: Sequence[int],
    goals: Sequence[int],
    horizon: int,
    steps: int,
    priority: Callable[..., tuple] = by_id,
    halted: Sequence[bool] = (),
) -> list[tuple[int, ...]]:
    """Rolling planning: plan the sector, commit every agent's first move, repeat.

    Fresh reservations every step. Stops early once every agent is at its goal. Returns the
    positions at every step (the start included); every step's moves are checked.
    """
    pos = list(starts)
    log = [tuple(pos)]
    tables: dict[int, dict[int, int]] = {}

    def dist_for(goal: int) -> dict[int, int]:
        if goal not in tables:
            tables[goal] = dist_to(world.succ, goal)
        return tables[goal]

    previous: dict[int, list[int]] = {}
    for _ in range(steps):
        if pos == list(goals):
            break
        agents = [
            Agent(
                i,
                pos[i],
                goals[i],
                priority(i, pos[i], goals[i], dist_for(goals[i])),
                halted=bool(halted and halted[i]),
            )
            for i in range(len(pos))
        ]
        # As the engine does: last step's plans are offered for reuse.
        plans = plan_sector(world, agents, dist_for, Reservations(), horizon, previous=previous)
        previous = plans
        assert sorted(plans) == list(range(len(pos)))
        for i, path in plans.items():
            assert path[0] == pos[i]
        # As the engine reads a plan: a one-cell path (see test_motion) means "stay".
        nxt = [plans[i][1] if len(plans[i]) > 1 else pos[i] for i in range(len(pos))]
        check_moves(world.succ, pos, nxt, halted)
        pos = nxt
        log.append(tuple(pos))
    return log


def grid_cells(width: int, height: int, present: Sequence[bool]) -> dict[tuple[int, int], int]:
    """Cell ids of the present cells of a width x height grid, row by row."""
    cells: dict[tuple[int, int], int] = {}
    for y in range(height):
        for x in range(width):
            if present[y * width + x]:
                cells[(x, y)] = len(cells)
    return cells


def grid_pairs(cells: dict[tuple[int, int], int]) -> list[tuple[int, int]]:
    """Neighbouring cell pairs (right and up neighbours), each once."""
    pairs = []
    for (x, y), c in cells.items():
        for nb in ((x + 1, y), (x, y + 1)):
            if nb in cells:
                pairs.append((c, cells[nb]))
    return pairs


def oriented(pairs: Sequence[tuple[int, int]], kinds: Sequence[int]) -> list[tuple[int, int]]:
    """Directed edges from pairs: kind 0 = u->v, 1 = v->u, 2 = both ways, 3 = none."""
    edges = []
    for (u, v), kind in zip(pairs, kinds, strict=True):
        if kind in (0, 2):
            edges.append((u, v))
        if kind in (1, 2):
            edges.append((v, u))
    return edges
