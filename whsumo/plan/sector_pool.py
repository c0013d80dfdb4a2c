"""Sector planning in parallel processes: the sectors of a step are planned independently.

Inside one control step every sector plans its own robots against its own reservation table
(the paper runs one coordinator per sector), so the sectors can be planned at the same time.
`SectorPool(floor, workers)` keeps `workers - 1` processes that hold the floor's move lists
(sent once); each step `plan(jobs, closed, horizon)` splits the sectors' jobs into balanced
shares by robot count, plans one share in this process while the others plan theirs, and
returns every plan. A job is (sector, agents, cells of robots leaving it, previous plans), so
the result is exactly what planning the sectors one after the other gives.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Container, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Protocol

from whsumo.children import follow_parent
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.motion import Agent, Reservations, SectorWorld, plan_sector

# (sector, its agents, (robot, cell) of robots leaving it, robot -> previous plan)
SectorJob = tuple[int, list[Agent], list[tuple[int, int]], Mapping[int, Sequence[int]]]

_tables: FloorTables | None = None  # a worker process's floor


class SectorTables(Protocol):
    """What planning a sector reads of the floor: a `FloorIndex`, or a worker's copy of it."""

    @property
    def succ(self) -> Sequence[Sequence[int]]: ...
    @property
    def road_cells(self) -> Sequence[Container[int]]: ...
    @property
    def junction_cells(self) -> frozenset[int]: ...

    def dist(self, goal: int) -> Mapping[int, int]: ...


class FloorTables:
    """What planning a sector needs of the floor, and a distance-table cache of its own
    (picklable): the planner's working copy of the tables the frozen `FloorIndex` hands out
    read-only, as plain dicts, which the searches read fastest."""

    def __init__(self, floor: FloorIndex) -> None:
        self.succ = floor.succ
        self.pred = floor.pred
        self.is_bay = floor.is_bay
        self.sector_of = floor.sector_of
        self.road_cells = floor.road_cells
        self.junction_cells = floor.junction_cells
        self._dist: dict[int, dict[int, int]] = {}

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_dist"] = {}
        return state

    def dist(self, goal: int) -> dict[int, int]:
        """As `FloorIndex.dist` (moves to `goal` inside its sector), cached in this process."""
        table = self._dist.get(goal)
        if table is None:
            table = FloorIndex.distances(goal, self.pred, self.sector_of, self.is_bay)
            self._dist[goal] = table
        return table


def plan_jobs(
    tables: SectorTables, jobs: list[SectorJob], closed: frozenset[int], horizon: int
) -> dict[int, list[int]]:
    """Plan each job's sector (as `RollingCoordinator` does, one sector after the other)."""
    plans: dict[int, list[int]] = {}
    for sector, agents, leaving, previous in jobs:
        reservations = Reservations.kept(leaving)
        world = SectorWorld(
            tables.succ, tables.road_cells[sector].__contains__, tables.junction_cells, closed
        )
        plans.update(
            plan_sector(world, agents, tables.dist, reservations, horizon, previous=previous)
        )
    return plans


def _init(tables: FloorTables, parent: int) -> None:
    global _tables
    follow_parent(parent)
    _tables = tables


def _plan_in_worker(
    jobs: list[SectorJob], closed: frozenset[int], horizon: int
) -> dict[int, list[int]]:
    assert _tables is not None, "a planning process gets its floor when it starts"
    return plan_jobs(_tables, jobs, closed, horizon)


class SectorPool:
    """`workers - 1` planning processes beside this one (see module doc)."""

    def __init__(self, floor: FloorIndex, workers: int) -> None:
        self.workers = workers
        self.tables = FloorTables(floor)
        self.executor = ProcessPoolExecutor(
            max_workers=workers - 1,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init,
            initargs=(self.tables, os.getpid()),
        )

    def plan(
        self, jobs: list[SectorJob], closed: frozenset[int], horizon: int
    ) -> dict[int, list[int]]:
        """Every job's plans; the sectors are shared out by their robot counts."""
        shares: list[list[SectorJob]] = [[] for _ in range(self.workers)]
        load = [0] * self.workers
        for job in sorted(jobs, key=lambda j: (-len(j[1]), j[0])):
            least = load.index(min(load))
            shares[least].append(job)
            load[least] += len(job[1])
        futures: list[Future] = [
            self.executor.submit(_plan_in_worker, share, closed, horizon)
            for share in shares[1:]
            if share
        ]
        plans = plan_jobs(self.tables, shares[0], closed, horizon)
        for future in futures:
            plans.update(future.result())
        return plans

    def close(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)
