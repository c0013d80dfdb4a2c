"""Checks of a policy's answers: what the controller cannot carry out at all is a `PolicyError`.

A policy (`Allocator`, `Router`, `Coordinator`: `whsumo.plan.policies`) answers with plain data.
Before the controller acts on an answer, the answer's shape is checked here: None or a wrong
type, a robot, task, sector, cell or station that does not exist, a task or robot given twice, a
sector route whose hops are not neighbours. Such an answer stops the run with one line naming
the policy, what it returned and what was expected (never a raw `TypeError` or `IndexError`
from deep inside the controller). A plan that is well typed but not legal on the floor (a move
that is not an edge, a plan that starts elsewhere than the robot, two robots committed to one
cell, a swap) is not checked here: the world refuses it and counts it as a planner error.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from itertools import chain
from numbers import Integral, Real
from typing import TypeGuard, cast

from whsumo.errors import PolicyError
from whsumo.plan.tasks import Task
from whsumo.plan.views import TaskView

_short = reprlib.Repr()
_short.maxlist = _short.maxtuple = _short.maxdict = 6
_short.maxother = _short.maxstring = 60


def shown(answer: object) -> str:
    """An answer as the error line shows it: its repr, cut short."""
    return _short.repr(answer)


def is_id(value: object, n: int) -> TypeGuard[Integral]:
    """`value` is an integer id in 0..n-1 (a bool is no id)."""
    return isinstance(value, Integral) and not isinstance(value, bool) and 0 <= int(value) < n


def _plain_sequence(value: object) -> TypeGuard[Sequence[object]]:
    return isinstance(value, Sequence) and not isinstance(value, str | bytes)


def checked_allocations(
    policy: object,
    answer: object,
    offered: Mapping[int, tuple[TaskView, int, Task]],
    robots: int,
    is_free,
) -> Iterator[tuple[Task, int, int]]:
    """The allocator's answer, item by item, each checked: a (task view, working station,
    robot) for a task it was offered (`offered`: task id -> (the view offered, working station,
    the task), filled as the offers are read), with that offer's working station and a free
    robot, each task and robot at most once; yields the task itself for each."""
    if answer is None or isinstance(answer, str | bytes) or not isinstance(answer, Iterable):
        raise PolicyError(
            policy, "allocate", shown(answer), "an iterable of (task, working station, robot)"
        )
    tasks_given: set[int] = set()
    robots_given: set[int] = set()
    for item in answer:
        if not _plain_sequence(item) or len(item) != 3:
            raise PolicyError(
                policy, "allocate", f"item {shown(item)}", "(task, working station, robot)"
            )
        task, working, robot = item
        offer = offered.get(task.id) if isinstance(task, TaskView) else None
        if offer is None or offer[0] is not task:
            raise PolicyError(
                policy, "allocate", f"task {shown(task)}", "one of the tasks it was offered"
            )
        if task.id in tasks_given:
            raise PolicyError(
                policy, "allocate", f"task {task.id} twice", "each task at most once per step"
            )
        if isinstance(working, bool) or working != offer[1]:
            raise PolicyError(
                policy,
                "allocate",
                f"working station {shown(working)} for task {task.id}",
                f"the working station offered with it ({offer[1]})",
            )
        if not is_id(robot, robots):
            raise PolicyError(
                policy,
                "allocate",
                f"robot {shown(robot)} for task {task.id}",
                f"a robot id 0..{robots - 1}",
            )
        robot = int(robot)
        if robot in robots_given:
            raise PolicyError(
                policy, "allocate", f"robot {robot} twice", "each robot at most once per step"
            )
        if not is_free(robot):
            raise PolicyError(
                policy,
                "allocate",
                f"robot {robot} for task {task.id}",
                "a free robot (idle or returning, connected): this one is not free",
            )
        tasks_given.add(task.id)
        robots_given.add(robot)
        yield offer[2], offer[1], robot


def check_route(
    policy: object,
    route: object,
    source: int,
    target: int,
    neighbours: Sequence[Sequence[int]],
    first_hops: Sequence[int] | None,
    last_hops: Sequence[int] | None,
) -> list[int]:
    """The router's `route` answer, checked: sector ids from `source` to `target`, each hop to
    a neighbour on the sector graph, leaving by `first_hops` and arriving from `last_hops`."""
    sectors = len(neighbours)
    call = "route"
    asked = f"(from sector {source} to {target})"
    if not _plain_sequence(route) or not route:
        raise PolicyError(policy, call, shown(route), f"a list of sector ids {asked}")
    bad = next((s for s in route if not is_id(s, sectors)), None)
    if bad is not None:
        raise PolicyError(
            policy, call, f"{shown(route)} with sector {shown(bad)}", f"sector ids 0..{sectors - 1}"
        )
    route = [int(cast(Integral, s)) for s in route]  # each is an id: checked above
    if route[0] != source or route[-1] != target:
        raise PolicyError(policy, call, shown(route), f"a route {asked}, both included")
    for a, b in zip(route, route[1:], strict=False):
        if b not in neighbours[a]:
            raise PolicyError(
                policy,
                call,
                f"{shown(route)}, which hops from sector {a} to {b}",
                "each hop to a neighbouring sector (an edge of the sector graph)",
            )
    if len(route) > 1 and first_hops is not None and route[1] not in first_hops:
        raise PolicyError(
            policy, call, shown(route), f"a first hop among first_hops {shown(list(first_hops))}"
        )
    if len(route) > 1 and last_hops is not None and route[-2] not in last_hops:
        raise PolicyError(
            policy, call, shown(route), f"a last hop from last_hops {shown(list(last_hops))}"
        )
    return route


def check_cost(policy: object, cost: object, path: Sequence[int]) -> float:
    """The router's `cost` answer, checked: a number, not NaN."""
    if not isinstance(cost, Real) or isinstance(cost, bool) or math.isnan(cost):
        raise PolicyError(
            policy, "cost", f"{shown(cost)} for {shown(list(path))}", "a number (the path's cost)"
        )
    return float(cost)


def check_plans(
    policy: object, plans: object, robots: int, cells: int
) -> Mapping[int, Sequence[int]]:
    """The coordinator's `plan` answer, checked for shape: robot id -> a non-empty list of
    cell ids. Whether the plans are legal on the floor is the world's check."""
    if not isinstance(plans, Mapping):
        raise PolicyError(policy, "plan", shown(plans), "a dict robot -> planned cells")
    if _plain_plans(plans, robots, cells):
        return plans
    for robot, plan in plans.items():
        if not is_id(robot, robots):
            raise PolicyError(
                policy, "plan", f"a plan for robot {shown(robot)}", f"robot ids 0..{robots - 1}"
            )
        if not _plain_sequence(plan) or not plan:
            raise PolicyError(
                policy,
                "plan",
                f"{shown(plan)} for robot {robot}",
                "a non-empty list of cells (plan[0] its cell)",
            )
        for cell in plan:
            if not is_id(cell, cells):
                raise PolicyError(
                    policy,
                    "plan",
                    f"{shown(plan)} for robot {robot}, with cell {shown(cell)}",
                    f"cell ids 0..{cells - 1}",
                )
    return plans


def _plain_plans(plans: Mapping, robots: int, cells: int) -> bool:
    """The common answer, checked at C speed: lists of Python ints, robots and cells in range
    (anything else is looked at plan by plan, cell by cell)."""
    if not plans:
        return True
    if set(map(type, plans)) != {int} or min(plans) < 0 or max(plans) >= robots:
        return False
    values = plans.values()
    if set(map(type, values)) != {list} or min(map(len, values)) == 0:
        return False
    every = list(chain.from_iterable(values))
    return set(map(type, every)) == {int} and min(every) >= 0 and max(every) < cells


def check_entryway(
    policy: object, entry: object, robot: int, entryways: Mapping[int, int]
) -> int | None:
    """The coordinator's `wanted_entryway` answer: None or an entryway cell of the floor."""
    if entry is None:
        return None
    if isinstance(entry, bool) or not isinstance(entry, Integral) or entry not in entryways:
        raise PolicyError(
            policy,
            "wanted_entryway",
            f"{shown(entry)} for robot {robot}",
            "None or an entryway cell of the floor",
        )
    return int(entry)
