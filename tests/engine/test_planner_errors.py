"""Planner errors: every command and every offline move is checked against the floor, in both
worlds. An illegal one is refused (the robot stays) and counted; legal plans are carried out
as before, and the shipped planners make none."""

from __future__ import annotations

import networkx as nx
import pytest
from cosimhelp import scripted_faults

import whsumo
from whsumo.api import simulation
from whsumo.cli.run import print_summary
from whsumo.config import load_scenario
from whsumo.engine.lockstep import LockstepWorld
from whsumo.engine.move_check import (
    CYCLE,
    KEEP,
    NOT_AN_EDGE,
    ONE_CELL,
    STARTS_ELSEWHERE,
    SWAP,
    MoveCheck,
)
from whsumo.layout import build_layout
from whsumo.metrics.report import write_report
from whsumo.plan.contract import Commands
from whsumo.plan.policies import RollingCoordinator


def _world(cells: list[int]):
    """The lab floor's lock-step world with robots in `cells`, faults as scripted."""
    scenario = load_scenario("lab")
    layout = build_layout(scenario)
    faults, links, delays = scripted_faults(len(cells))
    return LockstepWorld(layout, cells, scenario.planner.k, faults), links, delays


def _lab_graph() -> nx.DiGraph:
    return build_layout(load_scenario("lab")).graph


def test_a_plan_that_starts_elsewhere_or_jumps_is_refused_and_counted():
    graph = _lab_graph()
    here = next(c for c in sorted(graph) if graph.out_degree(c))
    step = min(graph.successors(here))
    far = next(c for c in sorted(graph) if c != here and not graph.has_edge(here, c))
    world, _, _ = _world([here])
    world.apply(Commands(plans={0: [step, step]}))
    world.apply(Commands(plans={0: [here, far]}))
    assert world.pos == [here] and world.steps_done == 2  # refused: it stayed
    assert world.safety()["planner_errors"] == 2
    assert [(e["step"], e["robot"], e["what"]) for e in world.planner_errors()] == [
        (1, 0, STARTS_ELSEWHERE),
        (2, 0, NOT_AN_EDGE),
    ]
    assert world.planner_errors()[1]["cells"] == [here, far]
    world.apply(Commands(plans={0: [here, step]}))
    assert world.pos == [step] and world.safety()["planner_errors"] == 2  # a legal one moves


def test_two_robots_committed_to_one_cell_are_both_refused():
    graph = _lab_graph()
    cell = next(c for c in sorted(graph) if graph.in_degree(c) >= 2)
    a, b = sorted(graph.predecessors(cell))[:2]
    world, _, _ = _world([a, b])
    world.apply(Commands(plans={0: [a, cell], 1: [b, cell]}))
    assert world.pos == [a, b]
    safety = world.safety()  # (its `conflicts` are 0 whatever is commanded: not asserted)
    assert (safety["planner_errors"], safety["collisions"]) == (2, 0)
    assert [(e["robot"], e["what"], e["with"]) for e in world.planner_errors()] == [
        (0, ONE_CELL, 1),
        (1, ONE_CELL, 0),
    ]


def test_a_move_into_a_robot_committed_to_stay_is_refused_but_not_the_one_staying():
    graph = _lab_graph()
    a, b = next((u, v) for u, v in sorted(graph.edges) if u != v)
    world, _, _ = _world([a, b])
    world.apply(Commands(plans={0: [a, b], 1: [b, b]}))
    assert world.pos == [a, b]
    assert [(e["robot"], e["what"]) for e in world.planner_errors()] == [(0, ONE_CELL)]


def test_a_swap_is_refused_for_both_robots():
    graph = _lab_graph()
    a, b = next((u, v) for u, v in sorted(graph.edges) if graph.has_edge(v, u))
    world, _, _ = _world([a, b])
    world.apply(Commands(plans={0: [a, b], 1: [b, a]}))
    assert world.pos == [a, b]
    assert [(e["robot"], e["what"]) for e in world.planner_errors()] == [(0, SWAP), (1, SWAP)]


def test_two_robots_seen_in_one_cell_that_both_stay_make_no_swap():
    # a kinematic world may see a follower's centre in the cell of a leader that braked
    # (a motion delay): both staying is no illegal command; moving into the cell is
    graph = _lab_graph()
    a, b = next((u, v) for u, v in sorted(graph.edges) if graph.has_edge(v, u))
    check = MoveCheck(graph)
    assert check.refuse_commands(1, [a, a], {0: [a, a], 1: [a, a]}) == set()
    assert check.count == 0
    assert check.refuse_commands(2, [a, a, b], {0: [a, a], 1: [a, a], 2: [b, a]}) == {2}
    assert [(e["robot"], e["what"]) for e in check.first] == [(2, ONE_CELL)]


def _chain() -> tuple[int, int, int, int]:
    """Four cells a -> b -> c -> d of the lab floor, one after the other."""
    graph = _lab_graph()
    for a, b in sorted(graph.edges):
        for c in sorted(graph.successors(b)):
            if c in (a, b):
                continue
            for d in sorted(graph.successors(c)):
                if d not in (a, b, c):
                    return a, b, c, d
    raise AssertionError("the lab floor has no four-cell chain")


def test_a_delayed_leader_holds_its_follower_no_stop_no_planner_error():
    a, b, c, _ = _chain()
    world, _, delays = _world([a, b])
    delays.delays[1] = [1]
    outcome = world.apply(Commands(plans={0: [a, b], 1: [b, c]}))  # a legal chain
    assert world.pos == [a, b] and outcome.safety_stops == 0  # the executor held it
    assert world.safety()["planner_errors"] == 0
    world.apply(Commands())  # no replan: the follower moves up behind its leader
    assert world.pos == [b, c] and world.safety()["planner_errors"] == 0


def test_a_follower_behind_a_delayed_leader_waits_without_a_replan_and_never_meets_it():
    a, b, c, d = _chain()
    world, _, delays = _world([a, b])
    for step in (1, 2, 3):
        delays.delays[step] = [1]  # the leader is held three steps
    cells = [list(world.pos)]
    world.apply(Commands(plans={0: [a, b, c], 1: [b, c, d]}))  # planned once
    cells.append(list(world.pos))
    for _ in range(5):
        world.apply(Commands())
        cells.append(list(world.pos))
    assert cells == [[a, b]] * 4 + [[b, c], [c, d], [c, d]]
    assert all(leader != follower for follower, leader in cells)
    assert world.safety() == {"conflicts": 0, "collisions": 0, "planner_errors": 0}


def test_a_replan_into_the_cell_of_a_robot_that_keeps_its_plan_is_refused_and_counted():
    graph = _lab_graph()
    a, b = next((u, v) for u, v in sorted(graph.edges) if u != v and graph.has_edge(v, u))
    world, _, _ = _world([a, b])
    world.apply(Commands(plans={0: [a, a, b], 1: [b, b]}))  # 0 to follow into b, after 1
    assert world.pos == [a, b] and world.safety()["planner_errors"] == 0
    # Robot 0 keeps its plan (into b); robot 1's replan sends it into a first: a swap no
    # order of the two cells can carry out, refused.
    outcome = world.apply(Commands(plans={1: [b, a]}))
    assert world.pos == [a, b] and outcome.safety_stops == 0
    assert world.safety()["planner_errors"] == 1 and world.safety()["collisions"] == 0
    assert world.planner_errors() == [{"step": 2, "robot": 1, "what": CYCLE, "cells": [b, a]}]
    assert world.executor.remaining(1) == [b]  # it keeps its remaining plan: stay


def test_plans_that_cross_later_in_their_horizon_are_held_not_counted():
    graph = _lab_graph()
    a, b = next((u, v) for u, v in sorted(graph.edges) if u != v and graph.has_edge(v, u))
    world, _, _ = _world([a, b])
    # both wait a step, then trade cells: no order of the two cells carries that out, but
    # nothing of it is this step's, and a rolling planner replans before it comes
    outcome = world.apply(Commands(plans={0: [a, a, b], 1: [b, b, a]}))
    assert world.pos == [a, b] and outcome.safety_stops == 0
    assert world.safety()["planner_errors"] == 0 and world.plans_held == 2
    assert world.executor.remaining(0) == [a] and world.executor.remaining(1) == [b]


def test_a_robot_that_loses_its_link_drives_exactly_the_authority_it_reports():
    a, b, c, d = _chain()
    world, links, _ = _world([a])
    links.downs[2] = [0]
    world.apply(Commands(plans={0: [a, b, c, d]}))
    assert world.pos == [b]
    seen = world.observe()  # the link breaks before step 2
    authority = list(seen.authority[0])
    assert authority and authority == [c, d][: len(authority)]  # a prefix of its plan
    visited = []
    for _ in range(4):
        world.apply(Commands(plans={0: [b, b]}))  # not heard: it is offline
        visited.append(world.pos[0])
    assert visited == authority + [authority[-1]] * (4 - len(authority))
    assert world.safety()["planner_errors"] == 0


def _chain_inside(length: int) -> list[int]:
    """`length` cells of the lab floor one after the other, none of them an exit-way but
    maybe the last (a robot that loses its link stops at an exit-way)."""
    layout = build_layout(load_scenario("lab"))
    exitways = {c for sector in layout.sectors for c in sector.exitways}
    graph = layout.graph

    def extend(path: list[int]) -> list[int] | None:
        if len(path) == length:
            return path
        if path[-1] in exitways:
            return None
        for cell in sorted(graph.successors(path[-1])):
            if cell not in path and (found := extend([*path, cell])):
                return found
        return None

    for start in sorted(graph):
        if (found := extend([start])) is not None:
            return found
    raise AssertionError(f"the lab floor has no {length}-cell chain inside a sector")


def test_an_offline_robot_keeps_its_plans_times_through_a_wait():
    a, b, c, d = _chain_inside(4)
    world, links, _ = _world([a])
    links.downs[2] = [0]
    world.apply(Commands(plans={0: [a, b, b, b, c, d]}))  # a wait of two steps at b
    seen = world.observe()  # the link breaks before step 2
    assert list(seen.authority[0]) == [c, d]  # released to it, not yet due
    visited = []
    for _ in range(5):
        world.apply(Commands())
        visited.append(world.pos[0])
    assert visited == [b, b, c, d, d]  # at c and d when its plan says, not before
    assert world.safety()["planner_errors"] == 0


def test_a_robot_whose_link_comes_back_and_breaks_at_once_drives_on():
    a, b, c, d = _chain_inside(4)
    layout = build_layout(load_scenario("lab"))
    faults, links, _ = scripted_faults(1)
    world = LockstepWorld(layout, [a], 1, faults)  # K = 1: one cell each time it is heard
    links.downs[2] = [0]
    links.ups[4], links.downs[4] = [0], [0]  # back and lost in one draw: it hears once
    world.apply(Commands(plans={0: [a, b, c, d]}))
    visited, reported = [], {}
    for step in range(2, 6):
        seen = world.observe()
        reported |= {step: list(seen.authority[0])} if 0 in seen.authority else {}
        world.apply(Commands())
        visited.append(world.pos[0])
    assert reported == {2: [c], 4: [d]}  # each authority reported with its link loss
    assert visited == [c, c, d, d]
    assert world.safety()["planner_errors"] == 0 and world.safety()["collisions"] == 0


def test_an_offline_robot_drives_on_its_plan_cut_before_the_move_that_jumps():
    graph = _lab_graph()
    here = next(c for c in sorted(graph) if graph.out_degree(c))
    step = min(graph.successors(here))
    far = next(c for c in sorted(graph) if c != step and not graph.has_edge(step, c))
    world, links, _ = _world([here])
    links.downs[2] = [0]
    world.apply(Commands(plans={0: [here, step, far]}))  # its first move is legal
    assert world.pos == [step] and world.safety()["planner_errors"] == 1  # the rest is not
    assert world.planner_errors() == [
        {"step": 1, "robot": 0, "what": NOT_AN_EDGE, "cells": [step, far]}
    ]
    for _ in range(3):  # offline: it drives on the legal part of that plan only
        world.apply(Commands())
    assert world.pos == [step] and world.safety()["planner_errors"] == 1


# -- a coordinator whose plans are valid for the first move and then jump -------------------


class Jumping(RollingCoordinator):
    """whsumo's rolling coordinator, whose plans jump after their first move to a cell that
    is no neighbour of it."""

    def __init__(self, graph: nx.DiGraph) -> None:
        super().__init__(horizon=10, reanchor_plans=True)
        self.graph = graph
        self.cells = graph.number_of_nodes()

    def plan(self, step, closed, blocked_behind):
        plans = super().plan(step, closed, blocked_behind)
        for robot, plan in plans.items():
            if len(plan) > 2 and plan[2] != plan[1]:
                far = next(
                    (plan[1] + d) % self.cells
                    for d in range(self.cells // 2, self.cells)
                    if not self.graph.has_edge(plan[1], (plan[1] + d) % self.cells)
                )
                plans[robot] = [plan[0], plan[1], far]
        return plans


class CellLog:
    """Every robot's cell before the first step and after every step."""

    def __init__(self) -> None:
        self.cells: list[list[int]] = []

    def on_step(self, info) -> None:
        if not self.cells:
            self.cells.append(list(info.observation.sensed.cells))
        self.cells.append(list(info.outcome.sensed.cells))


def _jumping_run(engine: str, level: int):
    lab = load_scenario("lab").with_overrides(uncertainty={"level": level}, sim={"max_steps": 300})
    graph = build_layout(lab).graph
    log = CellLog()
    with simulation(lab, engine, coordinator=Jumping(graph), observers=(log,)) as sim:
        sim.loop.run()
        errors = sim.world.planner_errors()
        count = sim.world.safety()["planner_errors"]
    return graph, log.cells, count, errors


def _moves(cells: list[list[int]]):
    for before, after in zip(cells, cells[1:], strict=False):
        for robot, (a, b) in enumerate(zip(before, after, strict=True)):
            if a != b:
                yield robot, a, b


def test_a_jumping_coordinator_in_the_lockstep_world_never_jumps_a_robot():
    graph, cells, count, errors = _jumping_run("discrete", level=3)
    assert count > 0 and errors and {e["what"] for e in errors} == {NOT_AN_EDGE}
    assert len(cells) > 50
    moves = list(_moves(cells))
    assert moves and all(graph.has_edge(a, b) for _, a, b in moves)


@pytest.mark.sumo
def test_a_jumping_coordinator_in_sumo_never_drives_a_robot_through_a_non_edge():
    graph, cells, count, errors = _jumping_run("sumo", level=0)
    assert count > 0 and {e["what"] for e in errors} == {NOT_AN_EDGE}
    assert all(not graph.has_edge(*e["cells"]) for e in errors)
    moves = list(_moves(cells))
    # A SUMO robot may cover a little more than a cell in a step, never a jump.
    assert moves and all(nx.shortest_path_length(graph, a, b) <= 2 for _, a, b in moves)


class RobotZeroElsewhere(RollingCoordinator):
    """whsumo's rolling coordinator, whose every plan for robot 0 that moves it starts at the
    cell it is to move to, not at the robot's cell."""

    def __init__(self) -> None:
        super().__init__(horizon=10, reanchor_plans=True)

    def plan(self, step, closed, blocked_behind):
        plans = super().plan(step, closed, blocked_behind)
        plan = plans.get(0)
        if plan is not None and len(plan) > 1 and plan[1] != plan[0]:
            plans[0] = plan[1:]
        return plans


@pytest.mark.parametrize("engine", ["discrete", pytest.param("sumo", marks=pytest.mark.sumo)])
def test_a_plan_that_starts_elsewhere_is_never_carried_out_in_either_world(engine):
    lab = load_scenario("lab").with_overrides(sim={"max_steps": 60})
    log = CellLog()
    with simulation(lab, engine, coordinator=RobotZeroElsewhere(), observers=(log,)) as sim:
        sim.loop.run()
        count = sim.world.safety()["planner_errors"]
        errors = sim.world.planner_errors()
    assert count > 0 and {(e["robot"], e["what"]) for e in errors} == {(0, STARTS_ELSEWHERE)}
    assert len(log.cells) > 50 and {cells[0] for cells in log.cells} == {log.cells[0][0]}
    assert any(cells[1:] != log.cells[0][1:] for cells in log.cells)  # the others moved


# -- the shipped planners make no planner errors ---------------------------------------------


@pytest.mark.parametrize("rolling", [True, False])
def test_shipped_planners_at_level_0_make_no_planner_errors_and_no_safety_stops(rolling):
    lab = load_scenario("lab").with_overrides(planner={"rolling": rolling})
    summary = whsumo.run(lab, engine="discrete").summary
    assert summary.outcome == "finished"
    assert summary.planner_errors == 0 and summary.planner_error_detail == []
    assert summary.safety_stops == 0  # nothing delays a robot: every stop is a planner bug


@pytest.mark.parametrize("rolling", [True, False])
@pytest.mark.parametrize("level", [1, 5])
def test_shipped_planners_under_faults_make_no_planner_errors(rolling, level):
    lab = load_scenario("lab").with_overrides(
        planner={"rolling": rolling}, uncertainty={"level": level}, sim={"max_steps": 600}
    )
    summary = whsumo.run(lab, engine="discrete").summary
    assert summary.steps > 100  # faults struck and were planned around
    assert summary.planner_errors == 0
    assert summary.safety_stops == 0  # the executor held every robot the avoidance would stop
    assert summary.collisions == 0


@pytest.mark.sumo
@pytest.mark.parametrize("level", [0, 1, 5])
def test_shipped_planner_in_sumo_makes_no_planner_errors(level):
    lab = load_scenario("lab").with_overrides(uncertainty={"level": level})
    summary = whsumo.run(lab, engine="sumo").summary
    assert summary.outcome == "finished" and summary.collisions == 0
    assert summary.planner_errors == 0
    assert summary.safety_stops is None  # SUMO's car-following does not count its stops


@pytest.mark.slow
def test_planner_errors_make_a_run_unsafe_and_are_described_in_summary_and_report(tmp_path, capsys):
    lab = load_scenario("lab").with_overrides(uncertainty={"level": 3}, sim={"max_steps": 200})
    jumping = Jumping(build_layout(lab).graph)
    summary = whsumo.run(lab, engine="discrete", coordinator=jumping, out_dir=tmp_path).summary
    count, detail = summary.planner_errors, summary.planner_error_detail
    assert count > KEEP and len(detail) == KEEP  # counted in full, the first few described
    assert summary.outcome in ("unsafe", "max_steps", "deadlock") and not summary.safe
    assert set(detail[0]) == {"step", "robot", "what", "cells"}
    print_summary(summary, None)
    text = capsys.readouterr().out
    assert f"{count} planner errors" in text
    first = detail[0]
    assert f"planner error at step {first['step']}: robot {first['robot']}, not an edge" in text
    write_report(tmp_path)
    report = (tmp_path / "report.md").read_text()
    assert f"The world refused {count} of the planner's commands" in report
    assert "planner errors (count)" in report
