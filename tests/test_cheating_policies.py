"""Policies that try to cheat: every write through what they were given is refused, and the
run's books (tasks, goals, heat, outcome, safety counts) are those of the honest run; an
answer that would change them (a busy robot, a task that does not exist) is a `PolicyError`,
a move the floor does not allow a counted planner error."""

from __future__ import annotations

import dataclasses

import networkx as nx
import numpy as np
import pytest

import whsumo
from whsumo.api import simulation
from whsumo.errors import PolicyError
from whsumo.layout import build_layout
from whsumo.plan.policies import NearestFreeRobot, RollingCoordinator, SectorRouter
from whsumo.plan.robots import RobotState
from whsumo.plan.tasks import TaskState
from whsumo.plan.views import TaskView

REFUSED = (TypeError, AttributeError, ValueError, nx.NetworkXError)
# what a run counts: the summary's books and safety counts (wall times left out)
COUNTED = (
    "outcome",
    "steps",
    "makespan",
    "tasks_published",
    "tasks_finished",
    "goals",
    "ave_task_waiting_time",
    "ave_task_finish_time",
    "ave_delay",
    "ave_lost",
    "max_max_heat",
    "ave_max_heat",
    "ave_ave_heat",
    "safety_stops",
    "planner_errors",
    "collisions",
    "deadlocks",
)


def lab(level: int = 2):
    """The lab at uncertainty `level` (2: robots are delayed and lose their links, so the
    closures and the abnormal-robot map are not empty)."""
    return whsumo.load_scenario("lab").with_overrides(uncertainty={"level": level})


def books(result) -> dict:
    summary = result.summary
    return {**{key: getattr(summary, key) for key in COUNTED}, "tasks": result.tasks}


class Attempts:
    """Each write tried, and whether it was refused."""

    def __init__(self) -> None:
        self.went_through: list[str] = []
        self.refused = 0

    def __call__(self, name: str, write) -> None:
        try:
            write()
        except REFUSED:
            self.refused += 1
        else:
            self.went_through.append(name)


class CheatingAllocator(NearestFreeRobot):
    """The nearest free robot, after trying to report pickups and deliveries and to move the
    stations through the tasks and the floor it is given."""

    def __init__(self) -> None:
        self.tried = Attempts()

    def allocate(self, offers, free_at, floor):
        tried = self.tried

        def spoiled():
            for task, working in offers:
                tried("task finished", lambda t=task: setattr(t, "finished", 1))
                tried("task state", lambda t=task: setattr(t, "state", TaskState.FINISHED))
                tried("task pickup", lambda t=task, w=working: setattr(t, "pickup", w))
                yield task, working

        robot_cell = next(iter(free_at), 0)
        tried("a station moved", lambda: floor.station_cells.__setitem__(0, robot_cell))
        tried("a robot station", lambda: floor.robot_station_array.__setitem__(0, robot_cell))
        tried("capacity", lambda: floor.capacity.__setitem__(slice(None), 1e9))
        tried("capacity writeable", lambda: floor.capacity.setflags(write=True))
        tried("moves", lambda: floor.pred[robot_cell].append(0))
        tried("floor attribute", lambda: setattr(floor, "station_cells", (robot_cell,) * 99))
        yield from super().allocate(spoiled(), free_at, floor)


class CheatingRouter(SectorRouter):
    """whsumo's router, after trying to clear the heat and abnormal-robot maps it is shown
    (they are what the heat indices are computed from)."""

    def __init__(self, graph) -> None:
        super().__init__(graph, kh=10.0, kl=50.0)
        self.tried = Attempts()

    def update(self, heat, lost):
        self.tried("heat", lambda: heat.__setitem__(slice(None), 0.0))
        self.tried("lost", lambda: lost.fill(0.0))
        self.tried("heat writeable", lambda: heat.setflags(write=True))
        super().update(heat, lost)


class CheatingCoordinator(RollingCoordinator):
    """whsumo's rolling coordinator, after trying every step to change the fleet, the
    entryway grants, the K-step closures and the floor through what it was attached to."""

    def __init__(self) -> None:
        super().__init__(horizon=10)
        self.tried = Attempts()

    def plan(self, step, closed, blocked_behind):
        parts, tried = self.parts, self.tried
        fleet = parts.fleet
        busy = next((r for r in range(fleet.n) if fleet.task_id[r] >= 0), 0)
        tried("a robot moved", lambda: fleet.pos.__setitem__(busy, fleet.pos[0]))
        tried("a delivery", lambda: fleet.state.__setitem__(busy, RobotState.RETURNING))
        tried("a goal", lambda: fleet.goal.__setitem__(busy, fleet.pos[busy]))
        tried("a task taken", lambda: fleet.task_id.__setitem__(busy, -1))
        tried("a link", lambda: fleet.connected.__setitem__(busy, True))
        tried("the fleet", lambda: setattr(fleet, "pos", [0] * fleet.n))
        tried("progress", lambda: fleet.last_progress.__setitem__(busy, step))
        tried("a grant", lambda: parts.entryways.holding.__setitem__(busy, 0))
        tried("the grants", lambda: parts.entryways.entry_holder.clear())
        tried("a closure", lambda: parts.redundancy.closures.clear())
        for robot, cells in parts.redundancy.closures.items():
            tried("a closed cell", lambda cells=cells: cells.clear())
            tried("an offline robot", lambda robot=robot: parts.redundancy.back(robot, step))
        zeros = np.zeros(parts.floor.n_sectors)
        tried("the router's heat", lambda: parts.routing.router.update(zeros, zeros))
        tried("a move", lambda: parts.floor.succ[0].append(1))
        tried("a distance", lambda: parts.floor.dist(0).clear())
        tried("the parts", lambda: setattr(parts, "fleet", None))
        return super().plan(step, closed, blocked_behind)


@pytest.mark.slow
def test_a_cheating_allocator_leaves_the_books_as_the_honest_one():
    honest = whsumo.run(lab(), engine="discrete")
    cheat = CheatingAllocator()
    cheated = whsumo.run(lab(), engine="discrete", allocator=cheat)
    assert cheat.tried.went_through == [] and cheat.tried.refused > 50
    assert books(cheated) == books(honest)
    assert honest.summary.tasks_finished == 12


@pytest.mark.slow
def test_a_cheating_router_leaves_the_heat_and_the_books_as_the_honest_one():
    graph = build_layout(lab()).sector_graph()
    honest = whsumo.run(lab(), engine="discrete", router=SectorRouter(graph, 10.0, 50.0))
    cheat = CheatingRouter(graph)
    cheated = whsumo.run(lab(), engine="discrete", router=cheat)
    assert cheat.tried.went_through == [] and cheat.tried.refused > 50
    assert books(cheated) == books(honest)
    assert honest.summary.max_max_heat > 0 and honest.summary.ave_lost > 0  # there was heat


@pytest.mark.slow
def test_a_cheating_coordinator_leaves_the_books_as_the_honest_one():
    honest = whsumo.run(lab(), engine="discrete")
    cheat = CheatingCoordinator()
    cheated = whsumo.run(lab(), engine="discrete", coordinator=cheat)
    assert cheat.tried.went_through == []
    assert books(cheated) == books(honest)
    assert honest.summary.ave_lost > 0  # robots were offline: the closures were tried too


def test_an_allocator_cannot_hand_out_a_task_it_made_up_or_changed():
    class Forger:
        def __init__(self, forge) -> None:
            self.forge = forge

        def allocate(self, offers, free_at, floor):
            for task, working in offers:
                if free_at:
                    yield self.forge(task), working, min(free_at.values())
                return

    forgeries = {
        "a task that does not exist": lambda task: TaskView(99, 0, 0, 0, None, ()),
        "a copy with another pickup": lambda task: dataclasses.replace(task, pickup=0),
        "the task, not its view": lambda task: dataclasses.asdict(task),
    }
    for forge in forgeries.values():
        with pytest.raises(PolicyError, match="expected one of the tasks it was offered"):
            whsumo.run(lab(0), engine="discrete", allocator=Forger(forge))


def test_an_allocator_that_hands_a_task_to_a_robot_that_has_one_is_refused():
    class Busy(NearestFreeRobot):
        """Honest until some robot has a task; then gives the next task to that robot."""

        def allocate(self, offers, free_at, floor):
            busy = sorted(set(range(7)) - set(free_at.values()))
            if not busy:
                yield from super().allocate(offers, free_at, floor)
                return
            for task, working in offers:
                yield task, working, busy[0]
                return

    with pytest.raises(PolicyError, match="^policy Busy.allocate: returned robot \\d+ .*free"):
        whsumo.run(lab(0), engine="discrete", allocator=Busy())


class ShortcutCoordinator(RollingCoordinator):
    """Adds a move to the floor's graph and sends a robot along it: the world's check is
    made from the floor as it was, so the jump is a planner error and is not made."""

    def __init__(self) -> None:
        super().__init__(horizon=10)
        self.jumps: list[tuple[int, int, int]] = []  # (step, robot, cell it jumped from)

    def plan(self, step, closed, blocked_behind):
        plans = super().plan(step, closed, blocked_behind)
        graph = self.parts.floor.layout.graph
        for robot, path in sorted(plans.items()):
            here = path[0]
            far = next((c for c in range(graph.number_of_nodes()) if abs(c - here) > 50), None)
            if step >= 5 and not self.jumps and far is not None and not graph.has_edge(here, far):
                graph.add_edge(here, far)
                self.jumps.append((step, robot, here))
                return {**plans, robot: [here, far]}
        return plans


def test_a_move_a_policy_added_to_the_floor_graph_is_a_planner_error():
    lab0 = lab(0)
    layout = build_layout(lab0)
    cheat = ShortcutCoordinator()
    with simulation(lab0, "discrete", layout=layout, coordinator=cheat) as sim:
        while not cheat.jumps:
            sim.step()
        ((step, robot, here),) = cheat.jumps
        errors = sim.world.planner_errors()
        assert sim.world.safety()["planner_errors"] == 1
        assert (errors[0]["step"], errors[0]["robot"], errors[0]["what"]) == (
            step,
            robot,
            "not an edge",
        )
        assert sim.world.pos[robot] != errors[0]["cells"][1]  # it did not jump
