"""Making way on a two-way floor: which standing robots must move aside, and to where.

On the field's floors a robot with no task waits where it is (there is no robot station to go
back to): the motion level plans it last, with its own cell as goal, so it steps aside when a
robot planned before it needs its cell; robots that stand still for a while (idle at the
start, dwelling) are planned around. Two cases resolve slowly or never that way: a waiting
robot on the cell another robot's errand needs (its plan keeps it there until the other is
next to it), and standing robots that cut a robot off from its goal. Each step
`in_the_way` finds the free standing robots of both cases: those on a wanted goal cell, and,
for every robot that has made no progress for `STALLED_STEPS` steps and cannot reach its goal
without passing a standing robot, those on its shortest path. `aside` picks where one goes:
the nearest cell, breadth first over the moves, that no robot stands on, heads for or needs
(an endpoint cell only when nothing else is left). Pure functions over plain lists.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

STALLED_STEPS = 3  # steps without progress before a robot's way is looked at
RECHECK_EVERY = 5  # and again every this many steps while it stays stalled
# Ways looked at per step at most: each is a search over the floor, and a jam of thousands of
# robots must not cost thousands of them in one step (the others wait for their next turn).
MAX_WAY_CHECKS = 32


def in_the_way(
    succ: Sequence[Sequence[int]],
    free_standing: dict[int, int],
    standing: Collection[int],
    movers: Sequence[tuple[int, int, int]],
    step: int,
) -> tuple[list[int], set[int]]:
    """(the robots to move aside, the cells they must keep clear).

    `free_standing` maps cell -> robot for robots that stand and may move (no task);
    `standing` every cell where a robot stands still; `movers` (cell, goal, last progress)
    of the robots heading for a goal."""
    blockers: list[int] = []
    needed: set[int] = set()
    checks = 0
    for cell, goal, last_progress in movers:
        needed.add(goal)
        robot = free_standing.get(goal)
        if robot is not None and goal != cell:
            blockers.append(robot)
        stalled = step - last_progress
        if stalled < STALLED_STEPS or (stalled - STALLED_STEPS) % RECHECK_EVERY:
            continue
        if checks == MAX_WAY_CHECKS:
            continue
        checks += 1
        if _path(succ, cell, goal, standing) is not None:
            continue  # a way round the standing robots exists: traffic, not a blockade
        path = _path(succ, cell, goal, ())
        if path is None:
            continue
        needed.update(path)
        blockers.extend(free_standing[c] for c in path if c in free_standing)
    return sorted(set(blockers)), needed


def aside(
    succ: Sequence[Sequence[int]],
    start: int,
    taken: Collection[int],
    needed: Collection[int],
    endpoints: Collection[int],
    standing: Collection[int] = (),
) -> int | None:
    """The nearest cell from `start` that is not `taken`, not `needed` and no endpoint;
    failing that the nearest neither taken nor needed; None if there is none. The search
    does not pass `standing` robots (a robot cannot drive through them)."""
    fallback = None
    seen = {start}
    frontier = [start]
    while frontier:
        nxt = []
        for cell in frontier:
            for other in succ[cell]:
                if other in seen or other in standing:
                    continue
                seen.add(other)
                nxt.append(other)
                if other in taken or other in needed:
                    continue
                if other not in endpoints:
                    return other
                if fallback is None:
                    fallback = other
        frontier = nxt
    return fallback


def _path(
    succ: Sequence[Sequence[int]], start: int, goal: int, avoid: Collection[int]
) -> list[int] | None:
    """A shortest path start -> goal (breadth first) that enters no `avoid` cell but the
    goal, or None."""
    if start == goal:
        return [start]
    parent = {start: start}
    frontier = [start]
    while frontier:
        nxt = []
        for cell in frontier:
            for other in succ[cell]:
                if other in parent or (other in avoid and other != goal):
                    continue
                parent[other] = cell
                if other == goal:
                    path = [goal]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return path[::-1]
                nxt.append(other)
        frontier = nxt
    return None
