"""The SUMO engine in real SUMO on small floors: whole tasks, junctions, entryways, faults."""

from __future__ import annotations

import numpy as np
import pytest
from cosimhelp import (
    SMALL_WAREHOUSES,
    cosim,
    crossing_pair,
    entryway_trio,
    scripted_faults,
    small,
    station_name,
    strip_scenario,
)
from hypothesis import HealthCheck, given, settings

from whsumo.api import run
from whsumo.config import load_scenario, shipped_scenario
from whsumo.layout import build_layout
from whsumo.plan.robots import RobotState
from whsumo.sim import junction_conflicts

pytestmark = pytest.mark.sumo


def _one_task():
    """One robot at R1.1 and one task from the last task station to W2.1: (scenario, pickup)."""
    layout = build_layout(strip_scenario(robots=1))
    pickup = sorted(s.name for s in layout.stations_of_kind("task"))[-1]
    return strip_scenario(
        robots=1, start=["R1.1"], fixed=[{"publish": 1, "pickup": pickup, "working": "W2.1"}]
    ), pickup


def _run_to_end(sim, watch=None, limit=400):
    """Step until every task is done; `watch(sim)` after every step."""
    while not sim.books.done:
        assert sim.loop.step_index < limit, "the run did not finish"
        sim.step()
        assert not sim.books.deadlocked
        if watch is not None:
            watch(sim)
    safety = sim.world.safety()
    assert (safety["collisions"], safety["teleports"], safety["emergency_brakes"]) == (0, 0, 0)
    assert safety["planner_errors"] == 0, sim.world.planner_errors()


def test_one_robot_does_one_task_end_to_end(tmp_path):
    scenario, pickup = _one_task()
    seen = []  # (state, parked, station)

    def watch(sim):
        seen.append(
            (
                sim.controller.fleet.state[0],
                bool(sim.world.states.parked[0]),
                sim.world.sim.station_of(0),
            )
        )

    with cosim(scenario, tmp_path) as sim:
        stations = {s.name: s.sumo_id for s in sim.layout.stations}
        _run_to_end(sim, watch)
        while sim.controller.fleet.state[0] is RobotState.RETURNING and sim.loop.step_index < 400:
            sim.step()  # the task is done; the robot still drives home
            watch(sim)
        task = sim.books.tasks[0]
        assert sim.controller.fleet.state[0] is RobotState.IDLE
        home = sim.controller.fleet.pos[0]
        # what a deadlock report would say of it
        detail = {**sim.books.describe(0, sim.loop.step_index), **sim.world.describe(0)}
        assert (detail["state"], detail["cell"]) == ("idle", home)
        assert detail["lane"] == sim.world.cells[home].lane
    phases = [(state, station) for state, parked, station in seen if parked]
    assert (RobotState.PICKING, stations[pickup]) in phases
    assert (RobotState.DROPPING, stations["W2.1"]) in phases
    assert phases[-1] == (RobotState.IDLE, sim.world.station_of_cell[home])
    # service (2 s = 2 steps) is spent parked at each station
    assert sum(1 for s, _ in phases if s is RobotState.PICKING) >= 2
    assert sum(1 for s, _ in phases if s is RobotState.DROPPING) >= 2
    assert task.picked is not None and task.finished > task.picked


def test_robots_crossing_one_junction_never_share_it_on_foe_connections(tmp_path):
    layout = build_layout(strip_scenario(robots=2))
    junction, (start_a, pickup_a), (start_b, pickup_b) = crossing_pair(layout)
    scenario = strip_scenario(
        robots=2,
        start=[station_name(layout, start_a), station_name(layout, start_b)],
        fixed=[
            {"publish": 1, "pickup": station_name(layout, pickup_a), "working": "W1.1"},
            {"publish": 1, "pickup": station_name(layout, pickup_b), "working": "W2.2"},
        ],
    )
    inside = []  # per step: the robots in the junction
    contended = []  # per step: one robot inside while the other waits at its stop line

    def watch(sim):
        robots = [r for r in range(2) if sim.world.states.junction[r] == f"j{junction}"]
        for r in robots:  # nobody is inside without its connection
            assert sim.world.guard.where.get(r, ("",))[0] == f"j{junction}"
        held = [sim.world.guard.where[r][1] for r in robots]
        foes = sim.world.guard.foes[f"j{junction}"]
        # two robots' connections (one connection may be its own foe: a tight turn)
        assert not any(foes[a, b] for i, a in enumerate(held) for b in held[i + 1 :])
        approach, pos = sim.controller.floor.approach_of_cell, sim.controller.fleet.pos
        waiting = [r for r in range(2) if approach.get(pos[r]) == junction]
        inside.append(robots)
        contended.append(bool(robots) and any(r not in robots for r in waiting))

    with cosim(scenario, tmp_path) as sim:
        _run_to_end(sim, watch)
        assert sim.books.board.finished == 2
    entered = {r for robots in inside for r in robots}
    assert entered == {0, 1}  # both crossed it, one after the other or on compatible ways
    assert any(contended)  # and they did meet there


def test_three_robots_through_one_entryway_pass_one_at_a_time(tmp_path):
    layout = build_layout(strip_scenario(robots=3))
    entry, trips = entryway_trio(layout)
    working = ["W1.1", "W1.2", "W2.1"]
    scenario = strip_scenario(
        robots=3,
        start=[station_name(layout, s) for s, _ in trips],
        fixed=[
            {"publish": 1, "pickup": station_name(layout, t), "working": w}
            for (_, t), w in zip(trips, working, strict=True)
        ],
    )
    holders, occupants = [], []

    def watch(sim):
        holders.append(sim.controller.entryways.entry_holder.get(entry))
        occupants.append([r for r in range(3) if sim.controller.fleet.pos[r] == entry])

    with cosim(scenario, tmp_path) as sim:
        _run_to_end(sim, watch)
    passed = []
    for step, robots in enumerate(occupants):
        assert len(robots) <= 1
        for robot in robots:
            assert holders[step] == robot  # in the entryway only with its reservation
            if not passed or passed[-1] != robot:
                passed.append(robot)
    assert sorted(set(passed)) == [0, 1, 2]
    assert len(passed) == 3  # each went through once: one at a time, no interleaving


def _moving_on_a_lane(sim, robot, steps=40):
    """Step until `robot` cruises with at least 4 lane cells of its lane ahead."""
    for _ in range(steps):
        sim.step()
        states = sim.world.states
        lane = states.lane_id(robot)
        if states.speed[robot] > 0.9 and lane[0] != ":" and states.on_road[robot]:
            cells = sim.world.cells.lane_cells(lane)
            if sim.controller.fleet.pos[robot] in cells and (
                len(cells) - cells.index(sim.controller.fleet.pos[robot]) > 4
            ):
                return
    raise AssertionError("the robot never cruised along a lane")


def test_disconnected_robot_stops_within_k_cells_and_resumes(tmp_path):
    scenario, pickup = _one_task()
    faults, links, _ = scripted_faults(1)
    with cosim(scenario, tmp_path, faults) as sim:
        _moving_on_a_lane(sim, 0)
        lane = sim.world.states.lane_id(0)
        cells = sim.world.cells.lane_cells(lane)
        start = cells.index(sim.controller.fleet.pos[0])
        t = sim.loop.step_index + 1
        links.downs, links.ups = {t: [0]}, {t + 8: [0]}
        for _ in range(7):
            sim.step()
        assert sim.world.states.speed[0] == 0.0
        assert sim.world.states.lane_id(0) == lane
        advanced = cells.index(sim.controller.fleet.pos[0]) - start
        assert 1 <= advanced <= scenario.planner.k
        closure = sim.controller.task_level.redundancy.closures[0]
        assert set(closure) >= set(cells[start : start + advanced + 1])
        _run_to_end(sim)
        assert sim.books.board.finished == 1


def test_delayed_robot_is_held_for_its_step(tmp_path):
    scenario, pickup = _one_task()
    faults, _, delays = scripted_faults(1)
    with cosim(scenario, tmp_path, faults) as sim:
        _moving_on_a_lane(sim, 0)
        t = sim.loop.step_index + 1
        delays.delays = {t: [0], t + 1: [0], t + 2: [0]}
        sim.step()  # braking from cruise: it stops within its braking distance
        assert sim.world.states.speed[0] == 0.0
        pos = float(sim.world.states.pos[0])
        sim.step()  # from standstill a delay keeps it exactly where it is
        sim.step()
        assert float(sim.world.states.pos[0]) == pos and sim.world.states.speed[0] == 0.0
        sim.step()  # released
        assert sim.world.states.speed[0] > 0.0
        _run_to_end(sim)


def test_lab_finishes_all_twelve_tasks_without_collisions(tmp_path):
    result = run(load_scenario(shipped_scenario("lab")), engine="sumo", out_dir=tmp_path)
    summary = result.summary
    assert summary.outcome == "finished" and summary.tasks_finished == 12
    assert (summary.collisions, summary.teleports, summary.deadlocks) == (0, 0, 0)
    assert (tmp_path / "sumo" / "lab.sumocfg").is_file()  # the SUMO files of the run


def test_same_seed_same_tasks_csv(tmp_path):
    scenario = strip_scenario(robots=6, tasks=12, level=1, seed=11)
    for name in ("a", "b"):
        run(scenario, engine="sumo", out_dir=tmp_path / name)
    first = (tmp_path / "a" / "tasks.csv").read_text()
    assert first == (tmp_path / "b" / "tasks.csv").read_text()
    assert len(first.splitlines()) == 13


def test_sumo_controller_baseline_dispatches_the_same_tasks(tmp_path):
    scenario = strip_scenario(robots=6, tasks=8, seed=5)
    ours = run(scenario, engine="sumo")
    theirs = run(scenario, engine="sumo", controller="sumo")
    assert theirs.summary.controller == "sumo"
    assert [t["pickup"] for t in theirs.tasks] == [t["pickup"] for t in ours.tasks]
    # the first tasks go out while both fleets still stand where they started: the same
    # nearest robots get them (later ones depend on where each controller drove them)
    first = [(t["assigned"], t["robot"]) for t in ours.tasks[:3]]
    assert [(t["assigned"], t["robot"]) for t in theirs.tasks[:3]] == first
    # six robots on an empty floor: SUMO alone gets every task done, and its counts are there
    assert theirs.summary.outcome == "finished" and theirs.summary.tasks_finished == 8
    counts = (theirs.summary.collisions, theirs.summary.teleports, theirs.summary.emergency_brakes)
    assert None not in counts


def test_guard_invariant_on_a_busy_floor(tmp_path):
    scenario = strip_scenario(robots=10, tasks=16, level=1, seed=7)

    def watch(sim):
        states = sim.world.states
        for r in range(sim.controller.fleet.n):
            junction = states.junction[r]
            if junction:
                assert sim.world.guard.where.get(r, ("",))[0] == junction
        for junction, held in sim.world.guard.held.items():
            links = list(held.values())
            pairs = sim.world.guard.foes[junction][links][:, links]
            assert not np.triu(pairs, 1).any()  # no two robots on foes (one may be its own)

    with cosim(scenario, tmp_path) as sim:
        _run_to_end(sim, watch, limit=600)
        assert sim.books.board.finished == 16


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)
@given(**SMALL_WAREHOUSES)
def test_random_small_warehouses_finish_in_sumo_without_collisions(
    seed, robots, level, face, frequency
):
    scenario = small(robots=robots, tasks=15, level=level, seed=seed, face_cells=face)
    summary = run(scenario.with_overrides(tasks={"frequency": frequency}), engine="sumo").summary
    assert summary.outcome == "finished" and summary.tasks_finished == 15
    assert (summary.collisions, summary.teleports, summary.deadlocks) == (0, 0, 0)
    assert summary.emergency_brakes == 0
    assert summary.planner_errors == 0, summary.planner_error_detail


def test_discrete_baselines_run_in_sumo_too(tmp_path):
    lab = load_scenario(shipped_scenario("lab"))
    for planner in ({"rolling": False}, {"kh": 0.0, "kl": 0.0}):
        summary = run(lab.with_overrides(planner=planner), engine="sumo").summary
        assert summary.outcome == "finished" and summary.tasks_finished == 12, planner
        assert (summary.collisions, summary.teleports) == (0, 0)
        assert summary.planner_errors == 0, planner


def test_a_delayed_robot_is_not_granted_a_crossing(tmp_path):
    scenario, _ = _one_task()
    checked = 0
    faults, _, delays = scripted_faults(1)
    with cosim(scenario, tmp_path, faults) as sim:
        delayed_at = -1
        while not sim.books.done and sim.loop.step_index < 400:
            t = sim.loop.step_index + 1
            approach = sim.controller.floor.approach_of_cell
            at_stop_line = (
                approach.get(sim.controller.fleet.pos[0]) is not None and 0 not in sim.world.passage
            )
            if at_stop_line and delayed_at != t - 1:
                delays.delays = {t: [0]}
                delayed_at = t
                sim.step()
                assert 0 not in sim.world.passage  # held: it asked for nothing
                checked += 1
            else:
                sim.step()
        assert sim.books.done and sim.books.board.finished == 1
    assert checked >= 2  # it met junctions on the way, was held at them, and still got there


def _stops_at(front: float, speed: float, decel: float, substep: float) -> float:
    """Where a robot's front stops, braking from `speed` at `decel` in SUMO's substeps."""
    while speed > 0.0:
        speed = max(0.0, speed - decel * substep)
        front += speed * substep
    return front


@pytest.mark.slow
@pytest.mark.parametrize("seed", [6, 15])
def test_a_robot_delayed_just_into_a_left_turn_is_not_driven_into(tmp_path, seed):
    """A robot that starts into a left turn from its stop line and is delayed with its rear
    just past the line: the robot behind it on the same lane, whose route ends at the line
    (it waits there, or parks in the bay beside it), must keep SUMO's gap to that rear. SUMO
    does not see a leader past the end of a route, so before the fix it drove the follower
    up to the line, 0.79 m from the delayed robot's centre: the monitor's contact at 10x the
    League's delay rate on the paper floor. Seed 6 meets it on a two-cell lane, the delay
    beginning after the follower was told the line; seed 15 with a follower parking there.
    A decel of 1.7 m/s^2 stops such a robot 0.806 m into the turn, as in that run (0.803 m);
    the paper's 1.5 stops it at 0.844 m, just far enough for the follower at the line."""
    robots, decel = 8, 1.7
    scenario = strip_scenario(robots=robots, tasks=16, seed=seed).with_overrides(
        robot={"decel": decel}
    )
    length, substep = scenario.robot.length_m, scenario.sim.step_length_s
    faults, _, delays = scripted_faults(robots)
    held = []
    with cosim(scenario, tmp_path, faults) as sim:
        world = sim.world
        left_turns = {
            c.via
            for table in junction_conflicts(world.sim.places.net_file).values()
            for c in table.connections
            if c.direction == "l"
        }
        while not sim.books.done:
            assert sim.loop.step_index < 600, "the run did not finish"
            sim.step()
            t, states = sim.loop.step_index, world.states
            if held and t <= held[-1][0] + 15:
                continue  # one delayed robot at a time
            for robot, (_, from_lane, _, _) in sorted(world.passage.items()):
                lane = states.lane_id(robot)
                behind = [r for r in range(robots) if states.lane_id(r) == from_lane]
                stop = _stops_at(
                    float(states.pos[robot]), float(states.speed[robot]), decel, substep
                )
                if lane in left_turns and behind and 0.0 <= stop - length < 0.02:
                    delays.delays.update({k: [robot] for k in range(t + 1, t + 16)})
                    held.append((t, robot, behind))
                    break
        safety = world.safety()
    assert held  # the situation was met
    assert safety["collisions"] == 0, world.sim.monitor.count.first


def test_two_fronts_in_one_cell_are_told_apart_without_reordering(tmp_path):
    import dataclasses

    import numpy as np

    with cosim(strip_scenario(robots=4), tmp_path) as sim:
        lane = next(
            p.lane
            for p in sim.world.cells.places
            if p.kind == "lane" and len(sim.world.cells.lane_cells(p.lane)) >= 4
        )
        c0, c1, c2 = sim.world.cells.lane_cells(lane)[1:4]
        index = sim.world.states.lanes.index(lane)
        bay = sim.controller.fleet.pos[3]  # robot 3 stays parked unless a case puts it on the lane

        def observed(cells, fronts):
            states = dataclasses.replace(
                sim.world.states,
                cell=np.array(cells),
                pos=np.array(fronts, dtype=float),
                lane=np.full(4, index, dtype=np.int32),
            )
            return sim.world._observe(states)

        e0, e1, e2 = (sim.world.cells[c].end for c in (c0, c1, c2))
        # room behind: the rear robot is given the cell behind, where most of its body is
        assert observed([c1, c1, c2, bay], [e1, e1 - 0.85, e2, 0]) == [c1, c0, c2, bay]
        assert 1 not in sim.world._behind
        # no room behind (a queue packed at 0.85 m): the front one counts as in the next cell
        assert observed([c1, c1, c0, bay], [e1, e1 - 0.85, e0 - 0.85, 0]) == [c2, c1, c0, bay]
        # no room either way: they share it, and the rear one is planned as staying
        assert observed([c1, c1, c0, c2], [e1, e1 - 0.85, e0 - 0.85, e2]) == [c1, c1, c0, c2]
        assert sim.world._behind == {1}  # planned as staying: the observation says so
