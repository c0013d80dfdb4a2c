"""Property tests: random small grids, collision-free plans, random delays and link loss.

Plans come from prioritised space-time A* (`exechelp.prioritised_plans`); the lock-step floor
of `exechelp.Floor` checks every step for vertex conflicts, swaps and (strict mode) following
at less than one cell.
"""

from __future__ import annotations

import numpy as np
import pytest
from exechelp import Floor, grid, prioritised_plans
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from whsumo.execute import LOCKSTEP, STRICT, Executor

SETTINGS = settings(
    max_examples=60,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
INSTANCES = {
    "seed": st.integers(0, 2**32 - 1),
    "robots": st.integers(2, 6),
    "size": st.integers(3, 5),
}


def _instance(seed: int, robots: int, size: int, gap: bool = False):
    rng = np.random.default_rng(seed)
    cells = size * size
    blocked = rng.choice(cells, size=int(rng.integers(0, size)), replace=False).tolist()
    graph = grid(size, size, blocked)
    free = sorted(graph)
    robots = min(robots, len(free) // 2)
    starts = rng.choice(free, size=robots, replace=False).tolist()
    goals = rng.choice(free, size=robots, replace=False).tolist()
    plans = prioritised_plans(
        graph, dict(enumerate(starts)), dict(enumerate(goals)), 4 * cells, gap=gap
    )
    return rng, graph, starts, goals, plans


def _run_until_done(executor: Executor, floor: Floor, held, steps: int) -> int:
    """Run the floor until every plan ended; returns the steps run."""
    for step in range(steps):
        if executor.finished.all():
            return step
        floor.step(step, held(step))
    return steps


@SETTINGS
@given(**INSTANCES, strict=st.booleans())
def test_without_delays_every_robot_moves_exactly_as_planned(seed, robots, size, strict):
    # no loss of throughput, and no robot ahead of its plan either (its waits may be meant)
    _, _, starts, _, plans = _instance(seed, robots, size, gap=strict)
    assume(plans is not None)
    executor = Executor(starts, mode=STRICT if strict else LOCKSTEP, max_authority=3)
    assert executor.submit(0, plans).refused == {}
    floor = Floor(executor, strict=strict)
    for step in range(len(plans[0]) - 1):
        floor.step(step, np.zeros(len(starts), dtype=bool))
        assert executor.cells.tolist() == [plans[r][step + 1] for r in range(len(starts))]
    assert floor.violations == []
    assert executor.finished.all()


@SETTINGS
@given(**INSTANCES, rate=st.sampled_from([0.1, 0.3, 0.6]), strict=st.booleans())
def test_random_delays_never_make_robots_meet_and_every_plan_ends(seed, robots, size, rate, strict):
    rng, _, starts, _, plans = _instance(seed, robots, size, gap=strict)
    assume(plans is not None)
    mode = STRICT if strict else LOCKSTEP
    executor = Executor(starts, mode=mode, max_authority=3)
    # a collision-free plan is never cyclic in lock-step, nor one with gaps in strict mode
    assert executor.submit(0, plans).refused == {}
    floor = Floor(executor, strict=strict)
    held_log = [rng.random(len(starts)) < rate for _ in range(4 * len(plans[0]) * len(starts))]
    ran = _run_until_done(executor, floor, lambda step: held_log[step], len(held_log))
    assert floor.violations == []
    assert executor.finished.all()  # no deadlock: an acyclic graph always gets through
    assert executor.cells.tolist() == [plans[r][-1] for r in range(len(starts))]
    if not strict:
        # a held robot-step delays the rest of the plan by one step at most
        assert ran <= len(plans[0]) - 1 + int(np.sum(held_log[:ran]))


def _replanner(graph, goals, executor: Executor, connected_of, gap: bool = False):
    def replan(step: int):
        connected = connected_of(step)
        closed = set()
        for robot in np.nonzero(~connected)[0].tolist():
            closed.update(executor.remaining(robot))  # where it may still drive, or wait
        here = executor.cells.tolist()
        starts = {r: here[r] for r in range(len(here)) if connected[r]}
        return prioritised_plans(
            graph, starts, {r: goals[r] for r in starts}, 3 * graph.number_of_nodes(), closed, gap
        )

    return replan


@pytest.mark.slow
@settings(
    max_examples=40,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(**INSTANCES, rate=st.sampled_from([0.0, 0.2]), links=st.booleans(), strict=st.booleans())
def test_rolling_replans_each_step_stay_safe_and_get_everyone_home(
    seed, robots, size, rate, links, strict
):
    rng, graph, starts, goals, plans = _instance(seed, robots, size, gap=strict)
    assume(plans is not None)
    _rolling(seed, robots, size, rate, links, strict)


def _rolling(seed, robots, size, rate, links, strict):
    """Rolling replans every step with delays and link loss; asserts safety and arrival."""
    rng, graph, starts, goals, plans = _instance(seed, robots, size, gap=strict)
    assert plans is not None
    n = len(starts)
    executor = Executor(starts, mode=STRICT if strict else LOCKSTEP, max_authority=2)
    floor = Floor(executor, strict=strict)
    steps = 300
    held_log = [rng.random(n) < rate for _ in range(steps)]
    connected = np.ones(n, dtype=bool)
    link_log = []
    for _ in range(steps):
        if links:
            lose = rng.random(n) < 0.1
            back = rng.random(n) < 0.3
            connected = np.where(connected, ~lose, back)
        link_log.append(connected.copy())
    link_log[-60:] = [np.ones(n, dtype=bool)] * 60  # every link back for the end game
    # robots offline before and after a step, their link back and lost in its draw: heard once
    heard_log = [[]] + [
        np.nonzero(~link_log[s - 1] & ~link_log[s] & (rng.random(n) < 0.3))[0].tolist()
        for s in range(1, steps)
    ]
    replan = _replanner(graph, goals, executor, lambda step: link_log[step], gap=strict)
    for step in range(steps):
        executor.hear(step, heard_log[step])
        executor.set_links(link_log[step])
        new = replan(step)
        fresh_for_all = False
        if new:
            report = executor.submit(step, new)
            # a cycle is always broken by refusing new plans: the kept ones never close one
            assert report.unresolved == ()
            fresh_for_all = len(new) == n and not report.refused
        if (executor.cells == np.array(goals)).all():
            break
        moved = floor.step(step, held_log[step])
        # one consistent plan for everyone and nobody held: somebody moves (a kept plan may
        # wait on a robot parked at its plan's end until a replan succeeds: not a deadlock)
        stuck = moved == 0 and fresh_for_all and not held_log[step].any()
        assert not stuck, f"deadlock at step {step}"
    assert floor.violations == []
    assert executor.finished.all(), "a plan not run to its end"
    if executor.cells.tolist() != goals:  # the prioritised planner can box a robot in
        assert replan(steps - 1) is None, "not everyone home, though plans exist"
