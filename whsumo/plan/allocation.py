"""Greedy task allocation: each task, in priority order, goes to the nearest free robot.

"Nearest" is road distance: one breadth-first search per task, backwards from the pickup station
(an errand task's first goal cell) over the move graph (cells one move apart are one step
apart), stopping at the first cell that holds a free robot. No all-pairs table is built; a
search costs what the distance to the nearest free robot costs. Ties at equal distance go to
the lowest robot id. `NearestFreeRobot` is the allocation part of the controller (the
`Allocator` policy whsumo ships).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Protocol

from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.tasks import Task
from whsumo.plan.views import TaskView


def nearest_free_robot(
    pred: Sequence[Sequence[int]],
    target: int,
    free_robot_at: Callable[[int], int | None],
    is_bay: Callable[[int], bool],
) -> tuple[int, int] | None:
    """(robot, distance) of the free robot nearest to `target` by road, or None.

    `pred[c]` lists the cells from which c is one move away. The search does not continue
    through bays (a path never passes a station, C2), but a robot parked in a bay is found.
    """
    found = _nearest(pred, target, free_robot_at, is_bay)
    return None if found is None else found[:2]


def _nearest(
    pred: Sequence[Sequence[int]],
    target: int,
    free_robot_at: Callable[[int], int | None],
    is_bay: Callable[[int], bool],
) -> tuple[int, int, int] | None:
    """(robot, distance, its cell): `nearest_free_robot` with where the robot was found."""
    robot = free_robot_at(target)
    if robot is not None:
        return robot, 0, target
    seen = {target}
    frontier = [target]
    distance = 0
    while frontier:
        distance += 1
        found: list[tuple[int, int]] = []
        nxt: list[int] = []
        for cell in frontier:
            for p in pred[cell]:
                if p in seen:
                    continue
                seen.add(p)
                robot = free_robot_at(p)
                if robot is not None:
                    found.append((robot, p))
                if not is_bay(p):
                    nxt.append(p)
        if found:
            robot, cell = min(found)
            return robot, distance, cell
        frontier = nxt
    return None


def first_cell(task: Task | TaskView, floor: FloorIndex) -> int:
    """Where a task's robot goes first: its pickup station, or its first errand's cell."""
    return task.goals[0] if task.goals else floor.station_cells[task.pickup]


class Allocator(Protocol):
    """The allocation policy: which free robot takes which task.

    Once per step it sees `offers`, the tasks C3 allows now as (task, working station index),
    in priority order (publish time, then id; produced lazily: stop reading when done), each
    task a frozen `TaskView` (`whsumo.plan.views`), `free_at`, the free robots (idle or
    returning, connected) by the cell they are in (cell -> robot; the allocator may change this
    dict, it is its own copy), and the floor (`FloorIndex`, frozen: moves, stations, sectors).
    It yields (task, working station, robot) for every task it gives to a robot, the task as
    it was offered, with the working station offered with it, each task and each robot at most
    once; tasks it does not yield wait. Its answer is all it decides: what it yields is
    checked, and an answer that cannot be carried out (not a free robot, a task not offered,
    ...) stops the run with a `PolicyError` (`whsumo.plan.answers`).
    """

    def allocate(
        self, offers: Iterable[tuple[TaskView, int]], free_at: dict[int, int], floor: FloorIndex
    ) -> Iterator[tuple[TaskView, int, int]]: ...


class NearestFreeRobot:
    """The paper's allocation: every task C3 allows now, in priority order, goes to the free
    robot nearest to its pickup station by road (`nearest_free_robot`), until no free robot is
    left or none can reach the next task's station."""

    def allocate(
        self, offers: Iterable[tuple[TaskView, int]], free_at: dict[int, int], floor: FloorIndex
    ) -> Iterator[tuple[TaskView, int, int]]:
        """Yield (task, working station, robot) for each task to assign (see `Allocator`)."""
        if not free_at:
            return
        is_bay = floor.is_bay.__getitem__
        for task, working in offers:
            found = _nearest(floor.pred, first_cell(task, floor), free_at.get, is_bay)
            if found is None:
                break
            robot, _, cell = found
            del free_at[cell]
            yield task, working, robot
            if not free_at:
                break
