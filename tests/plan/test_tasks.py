"""The task stream (frequency, seeds, count, fixed lists) and the board's C3/C4 rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from whsumo.config import TasksConfig
from whsumo.plan.tasks import Task, TaskBoard, TaskState, TaskStream


def stream(layout, frequency: float, count: int = 1000, seed: int = 1) -> TaskStream:
    return TaskStream(
        TasksConfig(count=count, frequency=frequency), layout, np.random.default_rng(seed)
    )


def counts(s: TaskStream, steps: int) -> list[int]:
    return [len(s.publish(step)) for step in range(steps)]


def test_half_a_task_per_step_is_one_every_other_step(lab):
    assert counts(stream(lab[1], 0.5), 10) == [0, 1] * 5


def test_two_and_a_half_per_step_alternate_two_and_three(lab):
    assert counts(stream(lab[1], 2.5), 8) == [2, 3] * 4


@pytest.mark.parametrize("frequency", [0.1, 0.2, 1 / 3, 0.7, 1.0, 1.25, 2.5, 5.0])
def test_fractions_accumulate_exactly(lab, frequency):
    s = stream(lab[1], frequency)
    total = 0
    for step in range(100):
        total += len(s.publish(step))
        assert total == math.floor((step + 1) * frequency + 1e-6)


def test_count_is_respected(lab):
    s = stream(lab[1], 3.0, count=7)
    assert counts(s, 5) == [3, 3, 1, 0, 0]
    assert s.exhausted


def test_tasks_are_numbered_and_stamped(lab):
    layout = lab[1]
    s = stream(layout, 1.5, count=20)
    tasks = [t for step in range(20) for t in s.publish(step)]
    assert [t.id for t in tasks] == list(range(20))
    assert [t.published for t in tasks][:4] == [0, 1, 1, 2]
    assert all(layout.stations[t.pickup].kind == "task" for t in tasks)
    assert all(layout.stations[t.working].kind == "working" for t in tasks)
    assert all(t.state is TaskState.PUBLISHED and t.working_area is None for t in tasks)


def drawn(layout, seed: int) -> list[tuple[int, int]]:
    s = stream(layout, 2.0, count=60, seed=seed)
    return [(t.pickup, t.working) for step in range(30) for t in s.publish(step)]


def test_same_seed_same_tasks_other_seed_other_tasks(lab):
    first, again, other = drawn(lab[1], 5), drawn(lab[1], 5), drawn(lab[1], 6)
    assert len(first) == len(again) == len(other) == 60
    assert first == again
    assert first != other


def test_fixed_list_replays_table_one(lab):
    scenario, layout = lab
    s = TaskStream(scenario.tasks, layout, np.random.default_rng(0))
    assert s.count == 12
    published = {step: s.publish(step) for step in range(30)}
    assert {step: len(ts) for step, ts in published.items() if ts} == {
        2: 5,
        8: 2,
        14: 2,
        20: 2,
        26: 1,
    }
    assert s.exhausted
    first = published[2][0]
    assert layout.stations[first.pickup].name == "d8"
    assert first.working is None and first.working_area == "w4"


def test_fixed_list_late_start_publishes_everything_due(lab):
    scenario, layout = lab
    s = TaskStream(scenario.tasks, layout, np.random.default_rng(0))
    late = s.publish(9)
    assert [t.id for t in late] == list(range(7))
    assert all(t.published == 9 for t in late)


# -- the board --------------------------------------------------------------------------------


def station(layout, name: str) -> int:
    return [s.name for s in layout.stations].index(name)


def test_blocked_task_waits_and_a_later_free_one_goes_ahead(lab):
    layout = lab[1]
    a1, a2, a3, a4 = (station(layout, n) for n in ("a1", "a2", "a3", "a4"))
    w11, w21 = station(layout, "w1.1"), station(layout, "w2.1")
    board = TaskBoard(layout)
    t0 = Task(0, 0, a1, w11)
    board.add([t0])
    assert list(board.eligible()) == [(t0, w11)]
    board.assign(t0, w11, robot=3, step=0)
    assert t0.state is TaskState.ASSIGNED and t0.robot == 3

    t1 = Task(1, 1, a2, w11)  # its working station is t0's
    t2 = Task(2, 2, a1, w21)  # its pickup is t0's
    t3 = Task(3, 3, a3, w21)  # free
    board.add([t1, t2, t3])
    assert list(board.eligible()) == [(t3, w21)]
    board.assign(t3, w21, robot=4, step=3)

    board.finish(t0, step=9)
    assert t0.state is TaskState.FINISHED and t0.finished == 9
    # t2 still waits: its working station is now t3's; t1 goes
    assert list(board.eligible()) == [(t1, w11)]
    board.finish(t3, step=10)
    t4 = Task(4, 10, a4, w11)  # same working station as t1, published later
    board.add([t4])
    assert list(board.eligible()) == [(t1, w11), (t2, w21)]


def test_one_pass_does_not_hand_out_a_station_twice(lab):
    layout = lab[1]
    a1, a2 = station(layout, "a1"), station(layout, "a2")
    w11, w12 = station(layout, "w1.1"), station(layout, "w1.2")
    board = TaskBoard(layout)
    tasks = [Task(0, 0, a1, w11), Task(1, 0, a1, w12), Task(2, 0, a2, w11), Task(3, 0, a2, w12)]
    board.add(tasks)
    assert list(board.eligible()) == [(tasks[0], w11), (tasks[3], w12)]


def test_assigning_while_iterating(lab):
    layout = lab[1]
    board = TaskBoard(layout)
    names = [("a1", "w1.1"), ("a2", "w1.1"), ("a3", "w2.1")]
    tasks = [Task(i, 0, station(layout, p), station(layout, w)) for i, (p, w) in enumerate(names)]
    board.add(tasks)
    for robot, (task, working) in enumerate(board.eligible()):
        board.assign(task, working, robot, step=0)
    assert board.waiting == [tasks[1]]
    assert [t.robot for t in tasks] == [0, None, 1]


def test_area_targets_take_a_free_station_of_the_area(lab):
    layout = lab[1]
    area = [station(layout, f"w1.{i}") for i in range(1, 5)]
    pickups = [station(layout, f"b{i}") for i in range(1, 7)]
    board = TaskBoard(layout)
    held = Task(0, 0, pickups[0], area[0])
    board.add([held])
    board.assign(held, area[0], robot=0, step=0)
    tasks = [Task(i, 1, pickups[i], None, working_area="w1") for i in range(1, 6)]
    board.add(tasks)
    got = list(board.eligible())
    assert got == [(tasks[0], area[1]), (tasks[1], area[2]), (tasks[2], area[3])]
    for robot, (task, working) in enumerate(got, start=1):
        board.assign(task, working, robot, step=1)
    assert tasks[0].working == area[1]
    assert list(board.eligible()) == []  # the area is full: the last two wait
    board.finish(tasks[1], step=5)
    assert list(board.eligible()) == [(tasks[3], area[2])]
