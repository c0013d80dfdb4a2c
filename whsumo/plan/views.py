"""Read-only views: what a policy is given of the controller's state, and nothing to write.

A policy (`whsumo.plan.policies`) sees the controller's books and beliefs through these views
and acts only through its answers, which the controller checks (`whsumo.plan.answers`) and the
world checks again (planner errors). Every view is live, not a copy: it shows the controller's
state as it is at the moment it is read, at the cost of one indirection per read, so no step
copies the fleet.

- `ReadOnlyList`: a sequence over one of the controller's lists (indexing, slicing, iterating,
  `in`, `len`); assigning to it is a TypeError. `ReadOnlyRows` hands out each row of a list of
  lists as a tuple. `read_only_array`: a live numpy view over a read-only buffer (its
  `writeable` flag cannot be set back).
- `FleetView`: the fleet as the controller knows it (`whsumo.plan.robots.Fleet`): per robot
  its cell, life-cycle state, goal, radio link, last plan sent, step of last progress, sector
  route and the id of its task.
- `EntrywaysView`: who holds which entryway (`whsumo.plan.entryways`), as read-only mappings.
- `ClosuresView`: the cells closed for disconnected robots (`whsumo.plan.redundancy`).
- `TaskView`: what an allocator may know of a task it is offered (`whsumo.plan.tasks.Task`),
  frozen: a policy cannot report a pickup or a delivery by writing to a task.

Python cannot stop a policy that goes looking for the objects behind a view (its private
attributes, the garbage collector); the views stop every write through what a policy is
handed, and what is counted (tasks, goals, collisions, planner errors) is counted from what
the world reports, never from what a policy says.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Generic, NoReturn, TypeVar, overload

import numpy as np

from whsumo.plan.robots import FREE_STATES

if TYPE_CHECKING:
    from whsumo.plan.entryways import EntrywayReservations
    from whsumo.plan.redundancy import KStepRedundancy
    from whsumo.plan.robots import Fleet, RobotState
    from whsumo.plan.tasks import Task

T = TypeVar("T")


def _refuse(view: object, name: str) -> NoReturn:
    raise AttributeError(f"{type(view).__name__} is read-only: {name!r} cannot be set")


class ReadOnlyList(Sequence[T], Generic[T]):
    """A live, read-only sequence over `items` (see module doc)."""

    __slots__ = ("_items",)

    _items: list[T]

    def __init__(self, items: list[T]) -> None:
        object.__setattr__(self, "_items", items)

    @overload
    def __getitem__(self, index: int) -> T: ...

    @overload
    def __getitem__(self, index: slice) -> list[T]: ...

    def __getitem__(self, index: int | slice) -> T | list[T]:
        return self._items[index]

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[T]:
        return iter(self._items)

    def __contains__(self, value: object) -> bool:
        return value in self._items

    def __setattr__(self, name: str, value: object) -> NoReturn:
        _refuse(self, name)

    def __repr__(self) -> str:
        return f"ReadOnlyList({self._items!r})"


class ReadOnlyRows(Sequence[tuple[int, ...]]):
    """A live, read-only sequence over a list of rows (lists of cells) that hands out each
    row as a tuple: a row cannot be changed through it either (a plan the controller sent
    stays what was sent)."""

    __slots__ = ("_items",)

    _items: list[Sequence[int]]

    def __init__(self, items: list[Sequence[int]]) -> None:
        object.__setattr__(self, "_items", items)

    @overload
    def __getitem__(self, index: int) -> tuple[int, ...]: ...

    @overload
    def __getitem__(self, index: slice) -> list[tuple[int, ...]]: ...

    def __getitem__(self, index: int | slice) -> tuple[int, ...] | list[tuple[int, ...]]:
        if isinstance(index, slice):
            return [tuple(row) for row in self._items[index]]
        return tuple(self._items[index])

    def __iter__(self) -> Iterator[tuple[int, ...]]:
        return map(tuple, self._items)

    def __contains__(self, value: object) -> bool:
        return any(tuple(row) == value for row in self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __setattr__(self, name: str, value: object) -> NoReturn:
        _refuse(self, name)


def read_only_array(array: np.ndarray) -> np.ndarray:
    """A live view of `array` (C-contiguous) that refuses writes. Made over a read-only
    buffer, not by `flags.writeable = False` alone, which its holder could set back."""
    buffer = array.data.toreadonly()
    return np.frombuffer(buffer, dtype=array.dtype).reshape(array.shape)


class FleetView:
    """The fleet as the controller knows it, read-only and live (see module doc): `n`, and
    per robot `pos`, `state`, `goal`, `connected`, `last_plan` (each a tuple: the cells last
    sent), `last_progress`, `route` (sectors, current first), `home` (the robot station it
    holds), `task_id` (-1: none) and `is_free(robot)`. A route is the motion level's own
    (`SectorRouting` changes it)."""

    __slots__ = (
        "n",
        "pos",
        "state",
        "goal",
        "connected",
        "last_plan",
        "last_progress",
        "route",
        "home",
        "task_id",
    )

    n: int
    pos: ReadOnlyList[int]
    state: ReadOnlyList[RobotState]
    goal: ReadOnlyList[int | None]
    connected: ReadOnlyList[bool]
    last_plan: ReadOnlyRows
    last_progress: ReadOnlyList[int]
    route: ReadOnlyList[list[int]]
    home: ReadOnlyList[int | None]
    task_id: np.ndarray

    def __init__(self, fleet: Fleet) -> None:
        put = object.__setattr__
        put(self, "n", fleet.n)
        for name in ("pos", "state", "goal", "connected", "last_progress", "route"):
            put(self, name, ReadOnlyList(getattr(fleet, name)))
        put(self, "last_plan", ReadOnlyRows(fleet.last_plan))
        put(self, "home", ReadOnlyList(fleet.home))
        put(self, "task_id", read_only_array(fleet.task_id))

    def is_free(self, robot: int) -> bool:
        """Free for a new task: idle or on its way back, and reachable by radio."""
        return self.state[robot] in FREE_STATES and self.connected[robot]

    def __setattr__(self, name: str, value: object) -> NoReturn:
        _refuse(self, name)


class EntrywaysView:
    """Who holds which entryway, read-only and live: `holding` (robot -> entryway cell) and
    `entry_holder` (entryway cell -> robot). The controller grants them (`wanted_entryway`
    is how a coordinator asks)."""

    __slots__ = ("holding", "entry_holder")

    holding: Mapping[int, int]
    entry_holder: Mapping[int, int]

    def __init__(self, entryways: EntrywayReservations) -> None:
        object.__setattr__(self, "holding", MappingProxyType(entryways.holding))
        object.__setattr__(self, "entry_holder", MappingProxyType(entryways.entry_holder))

    def __setattr__(self, name: str, value: object) -> NoReturn:
        _refuse(self, name)


class ClosuresView:
    """The K-step closures, read-only and live: `closures` (disconnected robot -> the cells
    closed for it), `offline_since` (robot -> the step it went offline), `k`, and
    `closed_cells()`. The controller opens and closes them from the world's link events."""

    __slots__ = ("closures", "offline_since", "k")

    closures: Mapping[int, tuple[int, ...]]
    offline_since: Mapping[int, int]
    k: int

    def __init__(self, redundancy: KStepRedundancy) -> None:
        put = object.__setattr__
        put(self, "closures", MappingProxyType(redundancy.closures))
        put(self, "offline_since", MappingProxyType(redundancy.offline_since))
        put(self, "k", redundancy.k)

    def closed_cells(self) -> frozenset[int]:
        """Every cell closed for some disconnected robot."""
        return frozenset(c for cells in self.closures.values() for c in cells)

    def __setattr__(self, name: str, value: object) -> NoReturn:
        _refuse(self, name)


@dataclass(frozen=True, slots=True, eq=False)
class TaskView:
    """A task as an allocator is offered it (see module doc): its id, publish step, pickup
    station (`NO_STATION` for an errand task), the working station or area it names, and its goal
    cells (errand tasks). Answer with the view itself."""

    id: int
    published: int
    pickup: int
    working: int | None
    working_area: str | None
    goals: tuple[int, ...]

    @classmethod
    def of(cls, task: Task) -> TaskView:
        """The view of `task` as it stands now."""
        return cls(
            task.id, task.published, task.pickup, task.working, task.working_area, task.goals
        )
