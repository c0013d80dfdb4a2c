"""The read-only views a policy is given: live (they show the controller's state as it is
now) and not writable (a write is a TypeError, an AttributeError or numpy's ValueError)."""

from __future__ import annotations

import dataclasses

import networkx as nx
import numpy as np
import pytest

from whsumo.config import load_scenario
from whsumo.layout import build_layout
from whsumo.plan.entryways import EntrywayReservations
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.redundancy import KStepRedundancy
from whsumo.plan.robots import Fleet, RobotState
from whsumo.plan.tasks import Task
from whsumo.plan.views import ClosuresView, EntrywaysView, FleetView, ReadOnlyList, TaskView


def test_a_fleet_view_follows_the_fleet_and_refuses_every_write():
    fleet = Fleet([4, 7, 9])
    view = FleetView(fleet)
    fleet.pos[1] = 8
    fleet.advance(2, RobotState.TO_PICKUP, 3)
    fleet.set_task(2, Task(5, 1, 0, 1))
    fleet.connected[0] = False
    assert list(view.pos) == [4, 8, 9] and view.pos[1] == 8 and view.pos[1:] == [8, 9]
    assert view.state[2] is RobotState.TO_PICKUP and view.last_progress[2] == 3
    assert list(view.task_id) == [-1, -1, 5] and view.n == 3
    assert [view.is_free(r) for r in range(3)] == [False, True, False]
    with pytest.raises(TypeError):
        view.pos[0] = 9  # type: ignore[index]
    with pytest.raises(TypeError):
        del view.state[0]  # type: ignore[attr-defined]
    with pytest.raises(AttributeError):
        view.pos.append(3)  # type: ignore[attr-defined]
    with pytest.raises(AttributeError):
        view.connected = [True, True, True]  # type: ignore[misc]
    with pytest.raises(AttributeError):
        view.n = 4  # type: ignore[misc]
    fleet.last_plan[1] = [8, 9, 10]
    assert view.last_plan[1] == (8, 9, 10) and list(view.last_plan)[1] == (8, 9, 10)
    with pytest.raises(AttributeError):
        view.last_plan[1].append(11)  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="read-only"):
        view.task_id[0] = 7
    with pytest.raises(ValueError):
        view.task_id.flags.writeable = True  # over a read-only buffer: no way back
    assert fleet.pos == [4, 8, 9] and fleet.task_id.tolist() == [-1, -1, 5]
    assert fleet.last_plan[1] == [8, 9, 10]


def test_a_read_only_list_reads_as_a_sequence():
    items = [3, 1, 2]
    view = ReadOnlyList(items)
    assert len(view) == 3 and 1 in view and 5 not in view and sorted(view) == [1, 2, 3]
    assert view.index(2) == 2 and view.count(3) == 1 and view[-1] == 2
    items.append(9)
    assert list(view) == [3, 1, 2, 9]
    with pytest.raises(AttributeError):
        view._items = []  # type: ignore[misc]


def test_entryway_and_closure_views_follow_their_parts_and_refuse_writes():
    lab = load_scenario("lab")
    floor = FloorIndex(build_layout(lab))
    entryways = EntrywayReservations(floor)
    entry_view = EntrywaysView(entryways)
    entryways.holding[3] = 11
    entryways.entry_holder[11] = 3
    assert dict(entry_view.holding) == {3: 11} and entry_view.entry_holder[11] == 3
    with pytest.raises(TypeError):
        entry_view.holding[4] = 12  # type: ignore[index]
    with pytest.raises(AttributeError):
        entry_view.holding.clear()  # type: ignore[attr-defined]
    redundancy = KStepRedundancy(floor.exitways, floor.sector_of, 3)
    closures = ClosuresView(redundancy)
    redundancy.lost(2, 5, [40, 41, 42], 40)
    assert 2 in closures.closures and closures.offline_since[2] == 5
    assert closures.closed_cells() == redundancy.closed_cells() and closures.k == 3
    with pytest.raises(TypeError):
        closures.closures[2] = ()  # type: ignore[index]
    with pytest.raises(AttributeError):
        closures.closures[2].clear()  # type: ignore[attr-defined]
    redundancy.back(2, 9)
    assert not closures.closures and closures.closed_cells() == frozenset()


def test_the_floor_index_is_frozen():
    floor = FloorIndex(build_layout(load_scenario("lab")))
    goal = floor.station_cells[0]
    table = floor.dist(goal)
    attempts = [
        lambda: floor.succ[0].append(1),  # type: ignore[attr-defined]
        lambda: floor.station_cells.__setitem__(0, 5),
        lambda: floor.sector_of.__setitem__(0, 1),
        lambda: floor.crossing.__setitem__((0, 1), (2, 3)),
        lambda: floor.exit_of_entry.pop(next(iter(floor.exit_of_entry))),
        lambda: table.__setitem__(goal, 3),
        lambda: floor.capacity.__setitem__(0, 1e9),
        lambda: floor.robot_station_array.sort(),
        lambda: floor.capacity.setflags(write=True),
        lambda: setattr(floor, "pred", ()),
        lambda: floor.sector_graph.add_edge(0, 1),
    ]
    for attempt in attempts:
        with pytest.raises((TypeError, AttributeError, ValueError, nx.NetworkXError)):
            attempt()
    assert floor.dist(goal) is table and table[goal] == 0
    assert np.all(floor.capacity < 1e9)


def test_a_task_view_is_a_frozen_snapshot():
    task = Task(3, 7, 12, None, working_area="a")
    view = TaskView.of(task)
    assert (view.id, view.published, view.pickup, view.working_area) == (3, 7, 12, "a")
    with pytest.raises(dataclasses.FrozenInstanceError):
        view.working = 4  # type: ignore[misc]
    task.working = 4
    assert view.working is None  # what was offered, not what the task became
