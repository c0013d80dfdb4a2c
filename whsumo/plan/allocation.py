"""Greedy task allocation: each task, in priority order, goes to the nearest free robot.

"Nearest" is road distance: one breadth-first search per task, backwards from the pickup station
over the move graph (cells one move apart are one step apart), stopping at the first cell that
holds a free robot. No all-pairs table is built; a search costs what the distance to the nearest
free robot costs. Ties at equal distance go to the lowest robot id.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence


def nearest_free_robot(pred: Sequence[Sequence[int]], target: int,
                       free_robot_at: Callable[[int], int | None],
                       is_bay: Callable[[int], bool]) -> tuple[int, int] | None:
    """(robot, distance) of the free robot nearest to `target` by road, or None.

    `pred[c]` lists the cells from which c is one move away. The search does not continue
    through bays (a path never passes a station, C2), but a robot parked in a bay is found.
    """
    robot = free_robot_at(target)
    if robot is not None:
        return robot, 0
    seen = {target}
    frontier = [target]
    distance = 0
    while frontier:
        distance += 1
        found: list[int] = []
        nxt: list[int] = []
        for cell in frontier:
            for p in pred[cell]:
                if p in seen:
                    continue
                seen.add(p)
                robot = free_robot_at(p)
                if robot is not None:
                    found.append(robot)
                if not is_bay(p):
                    nxt.append(p)
        if found:
            return min(found), distance
        frontier = nxt
    return None

