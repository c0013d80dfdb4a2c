"""The discrete world's physics: robots move cell to cell, all at once, with onboard avoidance.

`resolve_moves` is what each robot's own sensors do in the paper's model: a robot moves into a
cell only if the cell is free or its occupant leaves it in the same step (chains and full
rotations move together); two robots heading for one cell, or a swap, stop. `count_conflicts`
checks the result: vertex conflicts (two robots in one cell) and swaps, which must never happen.
"""

from __future__ import annotations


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
    """Vertex conflicts (robots sharing a cell) plus swaps (two robots trading cells)."""
    vertex = len(after) - len(set(after))
    where = {cell: robot for robot, cell in enumerate(before)}
    swaps = sum(1 for robot, cell in enumerate(after)
                if cell != before[robot] and where.get(cell) is not None
                and after[where[cell]] == before[robot] and where[cell] > robot)
    return vertex + swaps
