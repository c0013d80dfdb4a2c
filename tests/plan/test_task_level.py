"""The task level's choice of where a robot that delivered goes (C5)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.task_level import TaskLevel


def _task_level(lab) -> TaskLevel:
    scenario, layout = lab
    return TaskLevel(scenario, layout, FloorIndex(layout), None)


def _by_hand(level: TaskLevel, cell: int, taken: set[int]) -> int:
    x, y = level.layout.x, level.layout.y
    free = [s for s in sorted(level.floor.robot_station_cells) if s not in taken]
    return min(
        free, key=lambda s: (abs(int(x[s]) - int(x[cell])) + abs(int(y[s]) - int(y[cell])), s)
    )


def _mask(level, cells: set[int]) -> np.ndarray:
    return np.isin(level.floor.robot_station_array, sorted(cells))


def test_a_robot_goes_to_the_nearest_robot_station_that_is_not_taken(lab):
    level = _task_level(lab)
    stations = sorted(level.floor.robot_station_cells)
    cell = stations[0]
    assert level._free_robot_station(cell, _mask(level, set())) == cell  # its own, distance 0
    nearest = level._free_robot_station(cell, _mask(level, {cell}))
    assert nearest == _by_hand(level, cell, {cell}) and nearest != cell


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_the_choice_is_the_nearest_free_station_ties_to_the_lowest_cell(lab, data):
    level = _task_level(lab)
    stations = sorted(level.floor.robot_station_cells)
    cell = data.draw(st.integers(0, len(level.layout.x) - 1), label="from cell")
    taken = set(data.draw(st.lists(st.sampled_from(stations), max_size=len(stations) - 1)))
    assert level._free_robot_station(cell, _mask(level, taken)) == _by_hand(level, cell, taken)


def test_taken_stations_are_the_reserved_and_the_occupied_ones_found_once_a_step(lab):
    level = _task_level(lab)
    fleet, stations = level.fleet, level.floor.robot_station_array.tolist()
    elsewhere = next(c for c in range(len(level.layout.x)) if c not in set(stations))
    fleet.home[:], fleet.pos[:] = [None] * fleet.n, [elsewhere] * fleet.n
    fleet.home[0] = stations[2]  # reserved
    fleet.pos[1] = stations[4]  # a robot still in it
    level._taken = None  # a new step
    taken = level._taken_stations()
    assert [stations[i] for i in taken.nonzero()[0]] == [stations[2], stations[4]]
    taken[0] = True  # a returning robot of this step reserved stations[0]
    assert level._taken_stations()[0]  # the same mask for the rest of the step
