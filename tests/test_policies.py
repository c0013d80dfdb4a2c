"""Policies of one's own through the public API: the docs' worked example, in both worlds."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from docshelp import console_block

import whsumo
from whsumo.cli import main
from whsumo.errors import PolicyError
from whsumo.layout import build_layout
from whsumo.plan import task_level
from whsumo.plan.policies import RollingCoordinator, SectorRouter

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "random_allocator.py"


def _example():
    spec = importlib.util.spec_from_file_location("random_allocator", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.sumo
def test_the_docs_random_allocator_runs_in_both_worlds():
    example = _example()
    runs = example.compare("lab")
    assert set(runs) == {"discrete", "sumo"}
    for engine, pair in runs.items():
        for name, summary in pair.items():
            assert summary.outcome == "finished", (engine, name)
            assert summary.tasks_finished == 12, (engine, name)
            assert summary.planner_errors == 0, (engine, name)
            if engine == "discrete":  # level 0: nothing delays a robot (SUMO counts no stops)
                assert summary.safety_stops == 0, name
    assert runs["sumo"]["random"].collisions == 0
    shown = console_block(EXAMPLE.parents[1] / "policies.md")
    assert shown == example.lines(runs)  # the docs show what the example prints today


def test_the_random_allocator_changes_who_gets_what_and_is_reproducible():
    example = _example()
    lab = whsumo.load_scenario("lab")
    nearest = whsumo.run(lab, engine="discrete")
    drawn = [
        whsumo.run(lab, engine="discrete", allocator=example.RandomFreeRobot(seed=7))
        for _ in range(2)
    ]
    assert drawn[0].tasks == drawn[1].tasks  # its own seeded generator: same draws
    assert [t["robot"] for t in drawn[0].tasks] != [t["robot"] for t in nearest.tasks]


def test_a_router_without_heat_is_the_shortest_path_baseline():
    lab = whsumo.load_scenario("lab").with_overrides(uncertainty={"level": 2})
    graph = build_layout(lab).sector_graph()
    mine = whsumo.run(lab, engine="discrete", router=SectorRouter(graph, kh=0.0, kl=0.0))
    shipped = whsumo.run(lab.with_overrides(planner={"kh": 0.0, "kl": 0.0}), engine="discrete")
    assert mine.tasks == shipped.tasks


# -- a policy's bad answer: one line naming the policy, what it returned, what was expected ----


class BadAllocator:
    """Answers with what `answer(offers, free_at)` returns."""

    def __init__(self, answer) -> None:
        self.answer = answer

    def allocate(self, offers, free_at, floor):
        return self.answer(list(offers), free_at)


def _first(offers, free_at, robot=None, working=None):
    task, offered = offers[0]
    return [(task, offered if working is None else working, robot)]


BAD_ALLOCATIONS = {
    "None": (lambda offers, free: None, "returned None: expected an iterable"),
    "a string": (lambda offers, free: "task 1 to robot 2", "returned 'task 1 to robot 2'"),
    "a pair": (
        lambda offers, free: [(offers[0][0], 3)] if offers else [],
        "returned item .*: expected \\(task, working station, robot\\)",
    ),
    "robot -1": (
        lambda offers, free: _first(offers, free, robot=-1) if offers else [],
        "returned robot -1 for task 0: expected a robot id 0..6",
    ),
    "a robot that does not exist": (
        lambda offers, free: _first(offers, free, robot=99) if offers else [],
        "returned robot 99 for task 0: expected a robot id 0..6",
    ),
    "a robot as text": (
        lambda offers, free: _first(offers, free, robot="3") if offers else [],
        "returned robot '3' for task 0",
    ),
    "a task not offered": (
        lambda offers, free: [("task 0", 0, min(free.values()))] if offers else [],
        "returned task 'task 0': expected one of the tasks it was offered",
    ),
    "one task twice": (
        lambda offers, free: (
            [(offers[0][0], offers[0][1], r) for r in sorted(free.values())[:2]] if offers else []
        ),
        "returned task 0 twice: expected each task at most once",
    ),
    "one robot twice": (
        lambda offers, free: [(t, w, min(free.values())) for t, w in offers[:2]] if offers else [],
        "returned robot 0 twice: expected each robot at most once",
    ),
    "a station the floor lacks": (
        lambda offers, free: (
            _first(offers, free, robot=min(free.values()), working=10**6) if offers else []
        ),
        "returned working station 1000000 for task 0: expected the working station offered",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_ALLOCATIONS))
def test_an_allocators_bad_answer_is_one_line_naming_it(case):
    answer, message = BAD_ALLOCATIONS[case]
    with pytest.raises(PolicyError, match="^policy BadAllocator.allocate: " + message) as caught:
        whsumo.run(whsumo.load_scenario("lab"), engine="discrete", allocator=BadAllocator(answer))
    assert "\n" not in str(caught.value)


def test_an_allocator_that_hands_out_a_busy_robot_is_refused():
    class Greedy:
        def allocate(self, offers, free_at, floor):
            for task, working in offers:
                yield task, working, 0  # robot 0, free or not (once a step)
                return

    with pytest.raises(PolicyError, match="^policy Greedy.allocate: returned robot 0 .*free"):
        whsumo.run(whsumo.load_scenario("lab"), engine="discrete", allocator=Greedy())


class BadRouter(SectorRouter):
    """whsumo's router with one answer spoiled."""

    def __init__(self, graph, spoil: str) -> None:
        super().__init__(graph, kh=10.0, kl=50.0)
        self.spoil = spoil

    def route(self, source, target, first_hops=None, last_hops=None):
        route = super().route(source, target, first_hops, last_hops)
        if self.spoil == "None":
            return None
        if self.spoil == "a sector that does not exist":
            return [*route[:-1], self.n + 5, route[-1]]
        if self.spoil == "a hop to a sector that is no neighbour" and len(route) > 1:
            far = next(s for s in range(self.n) if s not in (*route, *self._next(route[0])))
            return [route[0], far, *route[1:]]
        return route

    def _next(self, sector):
        return self.head[self.out_start[sector] : self.out_start[sector + 1]].tolist()

    def cost(self, path):
        return "cheap" if self.spoil == "a cost that is no number" else super().cost(path)


BAD_ROUTES = {
    "None": "policy BadRouter.route: returned None: expected a list of sector ids",
    "a sector that does not exist": "policy BadRouter.route: returned .* with sector \\d+: "
    "expected sector ids 0..",
    "a hop to a sector that is no neighbour": "policy BadRouter.route: returned .*, which hops "
    "from sector \\d+ to \\d+: expected each hop to a neighbouring sector",
    "a cost that is no number": "policy BadRouter.cost: returned 'cheap' for .*: expected a number",
}


@pytest.mark.parametrize("case", sorted(BAD_ROUTES))
def test_a_routers_bad_answer_is_one_line_naming_it(case):
    lab = whsumo.load_scenario("lab")
    router = BadRouter(build_layout(lab).sector_graph(), case)
    with pytest.raises(PolicyError, match="^" + BAD_ROUTES[case]):
        whsumo.run(lab, engine="discrete", router=router)


class BadCoordinator(RollingCoordinator):
    """whsumo's coordinator with one answer spoiled."""

    def __init__(self, spoil: str) -> None:
        super().__init__(horizon=10)
        self.spoil = spoil

    def plan(self, step, closed, blocked_behind):
        plans = super().plan(step, closed, blocked_behind)
        if not plans:
            return plans
        robot = min(plans)
        if self.spoil == "None":
            return None
        if self.spoil == "a robot that does not exist":
            return {**plans, 99: plans[robot]}
        if self.spoil == "robot -1":
            return {**plans, -1: plans[robot]}
        if self.spoil == "an empty plan":
            return {**plans, robot: []}
        if self.spoil == "a cell that does not exist":
            return {**plans, robot: [*plans[robot], -1]}
        return plans

    def wanted_entryway(self, robot, cell, sector):
        entry = super().wanted_entryway(robot, cell, sector)
        return cell if self.spoil == "an entryway that is none" and entry is not None else entry


BAD_PLANS = {
    "None": "plan: returned None: expected a dict robot -> planned cells",
    "a robot that does not exist": "plan: returned a plan for robot 99: expected robot ids 0..6",
    "robot -1": "plan: returned a plan for robot -1: expected robot ids 0..6",
    "an empty plan": "plan: returned \\[\\] for robot \\d+: expected a non-empty list of cells",
    "a cell that does not exist": "plan: returned .* for robot \\d+, with cell -1: "
    "expected cell ids 0..",
    "an entryway that is none": "wanted_entryway: returned \\d+ for robot \\d+: "
    "expected None or an entryway cell",
}


@pytest.mark.parametrize("case", sorted(BAD_PLANS))
def test_a_coordinators_bad_answer_is_one_line_naming_it(case):
    lab = whsumo.load_scenario("lab")
    with pytest.raises(PolicyError, match="^policy BadCoordinator." + BAD_PLANS[case]):
        whsumo.run(lab, engine="discrete", coordinator=BadCoordinator(case))


def test_a_policy_error_on_the_command_line_is_one_line_exit_2_and_no_run_folder(
    tmp_path, monkeypatch, capsys
):
    # No policy of one's own can be named on the command line: the shipped allocator is
    # replaced, so that the CLI's way of reporting a policy's bad answer is seen.
    monkeypatch.setattr(
        task_level, "NearestFreeRobot", lambda: BadAllocator(lambda offers, free: None)
    )
    out = tmp_path / "run"
    code = main(["run", "lab", "--engine", "discrete", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.splitlines() == [
        "whsumo: error: policy BadAllocator.allocate: returned None: expected an iterable "
        "of (task, working station, robot)"
    ]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_the_baseline_controller_has_no_router_to_replace():
    with pytest.raises(whsumo.errors.InputError, match="no router"):
        whsumo.run(whsumo.load_scenario("lab"), engine="sumo", controller="sumo", router=object())
