"""The warehouse system's books: what is counted comes from what the world observed, never from
what a controller claims; a refused decision is a planner error; the books end the run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from cosimhelp import scripted_faults

from whsumo.api import simulation
from whsumo.config import load_scenario
from whsumo.engine.books import GIVEN_TWICE, NOT_WAITING, ROBOT_BUSY, Phase, WarehouseSystem
from whsumo.engine.loop import DEADLOCK, FINISHED, STALL
from whsumo.layout import build_layout
from whsumo.layout.endpoints import start_cells
from whsumo.plan.contract import (
    FINISHED as TASK_FINISHED,
)
from whsumo.plan.contract import (
    LINK_BACK,
    LINK_LOST,
    PICKED,
    REFUSED,
    RELEASED,
    SERVICE_STARTED,
    Commands,
    FaultEvent,
    Sensed,
    TaskNews,
)


def _books():
    """The lab's books, its floor and the robots' start cells (the test is their world)."""
    scenario = load_scenario("lab")
    layout = build_layout(scenario)
    starts = start_cells(layout, scenario)
    return WarehouseSystem(scenario, layout, np.random.default_rng(1)), layout, starts


def _seen(step: int, cells: list[int], faults: tuple[FaultEvent, ...] = ()) -> Sensed:
    """What a world of robots in `cells`, all connected and undelayed, reports."""
    n = len(cells)
    return Sensed(
        step=step,
        cells=list(cells),
        connected=[True] * n,
        delayed=np.zeros(n, dtype=bool),
        blocked_behind=frozenset(),
        faults=faults,
        authority={},
        safety_stops=0,
        positions=np.zeros((n, 2)),
        headings=np.zeros(n),
    )


def _offline(step: int, robot: int, back: bool = False) -> Sensed:
    """A report with only `robot`'s link event (lost, or `back`) in it."""
    return _seen(step, [], (FaultEvent(step, robot, LINK_BACK if back else LINK_LOST),))


def _kinds(news: TaskNews, robot: int) -> list[str]:
    return [e.kind for e in news.events if e.robot == robot]


def test_a_delivery_counts_only_where_and_when_the_world_saw_the_robot_serve():
    books, layout, starts = _books()
    cells = list(starts)
    seen = books.open_step(_seen(1, cells))
    step = 1
    while not any(e.kind == RELEASED for e in seen.events):
        step += 1
        seen = books.open_step(_seen(step, cells))
    task, working = next(books.board.eligible())
    pickup = layout.stations[task.pickup].cell
    drop = layout.stations[working].cell
    books.take(Commands(assignments=((task.id, working, 0),)), step)
    assert books.phase[0] is Phase.TO_PICKUP and books.board.assigned == 1
    service = books.service_steps
    assert service >= 2  # the lab's 2 s at 1 s steps

    def after(where: int) -> TaskNews:
        nonlocal step
        step += 1
        books.open_step(_seen(step, cells))
        cells[0] = where
        return books.close_step(_seen(step, cells))

    # a robot that stands next to its pickup, or passes over the drop cell first, does nothing
    assert _kinds(after(drop), 0) == [] and books.phase[0] is Phase.TO_PICKUP
    assert _kinds(after(pickup), 0) == [SERVICE_STARTED]
    started = step
    for _ in range(service - 1):
        assert _kinds(after(pickup), 0) == []
    assert _kinds(after(pickup), 0) == [PICKED] and task.picked == step == started + service
    assert _kinds(after(drop), 0) == [SERVICE_STARTED]
    arrived = step
    # its service over but its link down: not delivered until the link is back
    books._take_link_events(_offline(step + 1, 0))
    for _ in range(service + 2):
        assert _kinds(after(drop), 0) == [] and books.board.finished == 0
    books._take_link_events(_offline(step + 1, 0, back=True))
    outcome = after(drop)
    assert _kinds(outcome, 0) == [TASK_FINISHED] and step == arrived + service + 3
    assert books.board.finished == 1 and task.finished == step
    assert books.phase[0] is Phase.RETURNING and books.task[0] is None


def test_the_books_refuse_a_task_not_waiting_given_twice_or_to_a_busy_robot():
    books, _, starts = _books()
    cells = list(starts)
    step = 0
    while len(books.board.waiting) < 3:
        step += 1
        books.open_step(_seen(step, cells))
    offers = list(books.board.eligible())
    (first, w1), (second, w2) = offers[0], offers[1]
    books.take(Commands(assignments=((first.id, w1, 0), (first.id, w1, 1))), step)
    books.take(Commands(assignments=((first.id, w1, 2), (second.id, w2, 0))), step)
    books.take(Commands(assignments=((999, w2, 3),)), step)
    assert books.errors.count == 4
    assert [(e["robot"], e["what"], e["task"]) for e in books.errors.first] == [
        (1, GIVEN_TWICE, first.id),
        (2, NOT_WAITING, first.id),
        (0, ROBOT_BUSY, second.id),
        (3, NOT_WAITING, 999),
    ]
    assert books.errors.first[0]["cells"] == [starts[1]]  # where the robot was, as the world's
    # nothing refused was booked: one task given, to robot 0 only
    assert books.board.assigned == 1 and first.robot == 0 and second.robot is None
    assert [books.task[r] for r in range(4)] == [first, None, None, None]
    outcome = books.close_step(_seen(step, cells))
    assert [e.kind for e in outcome.events] == [REFUSED] * 4


class Liar:
    """A controller that runs `inner` but claims, after every step, that every task it knows of
    is finished (its own records and its status), and, once, gives a task twice and a task
    that does not exist."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name = inner.name
        self.lied = False

    def plan(self, observation):
        commands = self.inner.plan(observation)
        if commands.assignments and not self.lied:
            self.lied = True
            task, working, robot = commands.assignments[0]
            extra = ((task, working, (robot + 1) % 7), (10**6, working, robot))
            commands = dataclasses.replace(commands, assignments=commands.assignments + extra)
        return commands

    def update(self, outcome):
        status = self.inner.update(outcome)
        for task in self.inner.tasks:
            task.finished = outcome.step
        self.inner.board.finished = len(self.inner.tasks)
        return dataclasses.replace(status, tasks_finished=99, tasks_waiting=0)

    def close(self) -> None:
        self.inner.close()


def _lab_run(wrap=None, **overrides):
    scenario = load_scenario("lab")
    if overrides:
        scenario = scenario.with_overrides(**overrides)
    statuses = []

    class Statuses:
        def on_step(self, info) -> None:
            statuses.append((info.status.tasks_finished, info.status.tasks_waiting))

    with simulation(scenario, "discrete", observers=(Statuses(),)) as sim:
        if wrap is not None:
            sim.loop.controller = wrap(sim.loop.controller)
        outcome = sim.loop.run()
        tasks = [(t.id, t.robot, t.assigned, t.picked, t.finished) for t in sim.books.tasks]
        return outcome, tasks, statuses, sim.loop.safety(), sim.books


@pytest.mark.slow
def test_a_controller_that_claims_deliveries_and_gives_tasks_twice_changes_nothing():
    honest = _lab_run()
    lying = _lab_run(Liar)
    assert honest[0] == lying[0] == FINISHED
    assert lying[1] == honest[1]  # every task's robot, pickup and delivery as before
    assert lying[2] == honest[2]  # the counts each step reports are the books'
    assert honest[3]["planner_errors"] == 0
    assert lying[3]["planner_errors"] == 2  # the task given twice, the one that is none
    assert [e["what"] for e in lying[4].errors.first] == [GIVEN_TWICE, NOT_WAITING]


class StandStill:
    """A controller that allocates as `inner` does but keeps every robot where it is."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name = inner.name

    def plan(self, observation):
        commands = self.inner.plan(observation)
        sensed = observation.sensed
        stay = {r: [c] for r, c in enumerate(sensed.cells) if sensed.connected[r]}
        return dataclasses.replace(commands, plans=stay)

    def update(self, outcome):
        return self.inner.update(outcome)

    def close(self) -> None:
        self.inner.close()


def test_robots_that_never_reach_their_tasks_are_a_deadlock_of_the_books():
    outcome, tasks, _, _, books = _lab_run(StandStill, planner={"deadlock_steps": 20})
    assert outcome == DEADLOCK
    given = sorted(robot for _, robot, *_ in tasks if robot is not None)
    assert books.deadlocked == given and given
    first = min(assigned for _, _, assigned, _, _ in tasks if assigned is not None)
    # checked every 10 steps: the first check more than 20 steps after the first assignment
    assert books.step == (first + 20) // 10 * 10 + 10
    assert all(finished is None for *_, finished in tasks)


def test_a_fleet_offline_as_a_whole_is_a_stall_of_the_books():
    scenario = load_scenario("lab").with_overrides(planner={"deadlock_steps": 20})
    faults, links, _ = scripted_faults(scenario.fleet.robots)
    links.downs = {3: list(range(scenario.fleet.robots))}
    with simulation(scenario, "discrete", faults=faults) as sim:
        assert sim.loop.run() == STALL
        # all offline from step 3: 18 of the last 20 steps (0.9) at step 20
        assert sim.books.step == 20 and sim.books.stalled and not sim.books.deadlocked
