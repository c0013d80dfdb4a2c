"""The joint planner controller (whsumo.plan.joint): PIBT under the paper's task level.

Hand-made cases with known answers (a corridor swap with a side pocket, a full ring that must
rotate, a robot pushed out of a dead end, a robot that must go round a parked one), a property
test on random small biconnected two-way floors, whole runs in the lock-step world and in SUMO
to every task finished, the lab's one-way floor, the CLI flag and the sweep dimension.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from fieldhelp import aisles_scenario, grid_of_aisles, step_checked
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from whsumo.api import run
from whsumo.cli import main
from whsumo.config import Scenario
from whsumo.plan.jam_breaker import rotations
from whsumo.plan.joint import GUIDED_AGAINST, GUIDED_PATIENCE, JointFloor, PibtJointPlanner
from whsumo.plan.pibt import csr_from_successors

AISLES = grid_of_aisles(4, 3)


def plain(rng: np.random.Generator | None = None) -> PibtJointPlanner:
    """The `pibt` planner."""
    return PibtJointPlanner(rng=rng)


def guided(rng: np.random.Generator | None = None) -> PibtJointPlanner:
    """The `pibt-guided` planner."""
    return PibtJointPlanner(
        rng=rng, free_first=True, against=GUIDED_AGAINST, patience=GUIDED_PATIENCE, aisles=True
    )


PLANNER_KINDS = pytest.mark.parametrize("make", [plain, guided], ids=["pibt", "pibt-guided"])


def lock_bound(make, plain_steps: int) -> int:
    """Steps a hand-made lock may take: the guided planner gives way only after its long
    patience, and a lock of two robots that both give way at once may need several tries."""
    return plain_steps if make is plain else 20 * GUIDED_PATIENCE


def grid(rows: list[str]) -> tuple[JointFloor, dict[tuple[int, int], int]]:
    """The floor of a picture (`@` walls), 4-neighbour moves both ways, with each cell's row
    and column, and (row, col) -> cell."""
    cell = {
        (r, c): i
        for i, (r, c) in enumerate(
            (r, c) for r, line in enumerate(rows) for c, ch in enumerate(line) if ch != "@"
        )
    }
    succ = [[] for _ in cell]
    for (r, c), i in cell.items():
        for dr, dc in ((-1, 0), (0, -1), (0, 1), (1, 0)):
            j = cell.get((r + dr, c + dc))
            if j is not None:
                succ[i].append(j)
    indptr, indices = csr_from_successors(succ)
    rows_of, cols_of = (np.array([rc[k] for rc in cell], dtype=np.int64) for k in (0, 1))
    return JointFloor(indptr, indices, rows_of, cols_of), cell


def drive(
    floor: JointFloor,
    starts: list[int],
    goals: list[int],
    steps: int,
    frozen: list[bool] | None = None,
    rng: np.random.Generator | None = None,
    make=plain,
) -> tuple[list[np.ndarray], list[set[int]]]:
    """Steps of one planner (`make(rng)`) with fixed goals: the positions after each, and the
    robots at their goals after each."""
    planner = make(rng)
    planner.attach(floor)
    pos = np.array(starts, dtype=np.int64)
    want = np.array(goals, dtype=np.int64)
    still = np.array(frozen or [False] * len(starts))
    closed = np.zeros(0, dtype=np.int64)
    history, arrived = [], []
    for step in range(1, steps + 1):
        nxt = np.asarray(planner.plan(step, pos, want, still, closed), dtype=np.int64)
        step_checked(floor, pos, nxt)
        assert (nxt[still] == pos[still]).all()
        pos = nxt
        history.append(pos.copy())
        arrived.append(set(np.flatnonzero(pos == want).tolist()))
    return history, arrived


@pytest.mark.slow
@PLANNER_KINDS
def test_a_head_on_pair_in_a_corridor_passes_by_the_side_pocket(make) -> None:
    floor, cell = grid(["@@@@@@@", "@.....@", "@@@.@@@", "@@@@@@@"])
    a, b = cell[(1, 1)], cell[(1, 5)]
    steps = lock_bound(make, 200)
    history, arrived = drive(floor, [a, b], [b, a], steps, rng=np.random.default_rng(1), make=make)
    assert any(at == {0, 1} for at in arrived)
    assert history[-1].tolist() == [b, a]  # and there they stay
    assert cell[(2, 3)] in {int(p[0]) for p in history} | {int(p[1]) for p in history}


@PLANNER_KINDS
def test_a_full_ring_rotates_in_one_step(make) -> None:
    floor, cell = grid(["@@@@@", "@...@", "@.@.@", "@...@", "@@@@@"])
    ring = [(1, 1), (1, 2), (1, 3), (2, 3), (3, 3), (3, 2), (3, 1), (2, 1)]  # clockwise
    starts = [cell[rc] for rc in ring]
    goals = starts[1:] + starts[:1]  # everybody one cell on: the ring is full
    history, _ = drive(floor, starts, goals, 1, make=make)
    assert history[0].tolist() == goals


@PLANNER_KINDS
def test_no_ring_is_planned_where_robots_move_in_sumo(make) -> None:
    # SUMO's robots cannot start a ring (each enters a cell only once the one before it there
    # has left it): a floor without rotations gets none. Four robots in a 2x2 block, each
    # wanting the next cell clockwise, with free cells around: the lock-step floor rotates
    # them in one step; without rotations no robot moves into a robot's cell that moves
    # round into its own, and the block still comes apart towards the goals.
    rows = ["@@@@@@", "@....@", "@....@", "@....@", "@....@", "@@@@@@"]
    block = [(2, 2), (2, 3), (3, 3), (3, 2)]
    floor, cell = grid(rows)
    starts = [cell[rc] for rc in block]
    goals = starts[1:] + starts[:1]
    history, _ = drive(floor, starts, goals, 1, make=make)
    assert history[0].tolist() == goals  # the lock-step floor's answer: one rotation
    no_rings = JointFloor(floor.indptr, floor.indices, floor.rows, floor.cols, rotations=False)
    history, arrived = drive(no_rings, starts, goals, 40, rng=np.random.default_rng(1), make=make)
    pos = np.array(starts)
    for nxt in history:
        assert rotations(pos.tolist(), nxt, range(len(starts))) == []
        pos = nxt
    assert history[0].tolist() != goals
    assert any(len(at) == 4 for at in arrived)  # every robot at its goal at last


@PLANNER_KINDS
def test_a_robot_is_pushed_out_of_a_dead_end(make) -> None:
    floor, cell = grid(["@@@@@", "@@.@@", "@@.@@", "@...@", "@@@@@"])
    dead_end, aside = cell[(1, 2)], cell[(3, 3)]
    # robot 0 stands in the dead end and is sent aside (as the task level clears an errand's
    # cell); robot 1 comes for the dead end from the other side of the stub
    starts, goals = [dead_end, cell[(3, 1)]], [aside, dead_end]
    steps = lock_bound(make, 60)
    _, arrived = drive(floor, starts, goals, steps, rng=np.random.default_rng(2), make=make)
    assert any(at == {0, 1} for at in arrived)
    assert arrived[-1] == {0, 1}


@PLANNER_KINDS
def test_a_robot_goes_round_a_parked_robot_the_floor_distance_runs_through(make) -> None:
    # robot 1 is parked (frozen) on the short way; the long way round is the only one
    floor, cell = grid(["@@@@@@@", "@.....@", "@.@@@.@", "@.....@", "@@@@@@@"])
    start, goal = cell[(1, 1)], cell[(1, 5)]
    parked = cell[(1, 3)]
    bound = 40 if make is plain else GUIDED_PATIENCE + 40  # it gives way after its patience
    _, arrived = drive(floor, [start, parked], [goal, parked], bound, [False, True], make=make)
    assert 0 in arrived[-1]


def test_the_guidance_takes_the_equally_short_way_along_the_preferred_directions() -> None:
    # from the top right to the bottom left: west, west, south or south, west, west; row 0
    # prefers east, row 1 west, column 2 south, so the guided robot goes south first
    floor, cell = grid(["...", "..."])
    start, goal = cell[(0, 2)], cell[(1, 0)]
    unguided, _ = drive(floor, [start], [goal], 3)
    history, arrived = drive(floor, [start], [goal], 3, make=guided)
    assert unguided[0].tolist() == [cell[(0, 1)]]  # ties by cell id: west first
    assert [int(h[0]) for h in history] == [cell[(1, 2)], cell[(1, 1)], cell[(1, 0)]]
    assert arrived[-1] == {0}


def test_a_head_on_pair_in_an_aisle_takes_two_aisles_when_neighbours_run_opposite_ways() -> None:
    # aisles at columns 0, 4, 8 (every 4th: all even, all "south" by parity); the guidance
    # turns column 4 north, so the robot going down takes column 8 (row 0 east, column 8
    # south, row 3 west: 11 moves along, cheaper than 3 against) and the robot going up
    # column 4 never meets it: both arrive without a wait
    floor, cell = grid([".........", ".@@@.@@@.", ".@@@.@@@.", "........."])
    down, up = cell[(0, 4)], cell[(3, 4)]
    history, arrived = drive(floor, [down, up], [up, down], 11, make=guided)
    assert [int(h[1]) for h in history[:3]] == [cell[(2, 4)], cell[(1, 4)], cell[(0, 4)]]
    assert [int(h[0]) for h in history[:4]] == [cell[(0, c)] for c in (5, 6, 7, 8)]
    assert arrived[-1] == {0, 1}
    assert 0 not in arrived[-2]  # 11 moves, none a wait
    without, _ = drive(
        floor,
        [down, up],
        [up, down],
        3,
        make=lambda rng: PibtJointPlanner(rng, against=GUIDED_AGAINST, free_first=True),
    )
    assert int(without[0][0]) == cell[(1, 4)]  # by parity column 4 runs south: straight down


def test_frozen_robots_stay_and_closed_cells_are_never_entered() -> None:
    floor, cell = grid(["@@@@@@", "@....@", "@@@@@@"])
    planner = PibtJointPlanner()
    planner.attach(floor)
    pos = np.array([cell[(1, 1)], cell[(1, 4)]])
    goals = np.array([cell[(1, 4)], cell[(1, 4)]])
    closed = np.array([cell[(1, 3)]])
    for step in range(1, 6):
        nxt = planner.plan(step, pos, goals, np.array([False, True]), closed)
        assert nxt[1] == pos[1]
        assert cell[(1, 3)] not in nxt.tolist()
        pos = nxt
    assert pos[0] == cell[(1, 2)]  # as far as it may go


@st.composite
def floors_and_robots(draw):
    """A random biconnected two-way grid floor, robots on distinct cells with distinct goals
    (at most half the cells taken)."""
    height, width = draw(st.integers(3, 5)), draw(st.integers(3, 6))
    walls = draw(st.sets(st.tuples(st.integers(0, height - 1), st.integers(0, width - 1))))
    rows = ["".join("@" if (r, c) in walls else "." for c in range(width)) for r in range(height)]
    floor, cell = grid(rows)
    graph = nx.Graph(
        (i, int(j))
        for i in range(floor.n_cells)
        for j in floor.indices[floor.indptr[i] : floor.indptr[i + 1]]
    )
    if graph.number_of_nodes() != floor.n_cells or floor.n_cells < 3:
        return None
    if not nx.is_biconnected(graph):
        return None
    n = draw(st.integers(1, floor.n_cells // 2))
    starts = draw(st.permutations(range(floor.n_cells)))[:n]
    goals = draw(st.permutations(range(floor.n_cells)))[:n]
    seed = draw(st.integers(0, 2**16))
    return floor, starts, goals, seed


@pytest.mark.slow
@PLANNER_KINDS
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(case=floors_and_robots())
def test_on_biconnected_floors_every_goal_is_reached_without_conflicts(make, case) -> None:
    if case is None:
        return
    floor, starts, goals, seed = case
    bound = 4 * floor.n_cells * len(starts) + 10
    _, arrived = drive(floor, starts, goals, bound, rng=np.random.default_rng(seed), make=make)
    ever = set().union(*arrived)
    assert ever == set(range(len(starts)))


def on_aisles(tmp_path: Path, robots: int, level: int = 0, **extra) -> Scenario:
    """Errands on the aisle grid: `robots` robots, 40 one-errand tasks, one run."""
    return aisles_scenario(tmp_path, AISLES, robots, level=level, **extra)


@pytest.mark.parametrize("planner", ["pibt", "pibt-window", "pibt-guided"])
def test_the_lock_step_world_finishes_every_errand_with_pibt(tmp_path: Path, planner) -> None:
    summary = run(on_aisles(tmp_path, 8), engine="discrete", planner=planner).summary
    assert summary.outcome == "finished"
    assert summary.tasks_finished == summary.tasks_published == 40
    assert summary.planner_errors == 0 and summary.collisions == 0
    assert summary.safety_stops == 0  # nothing delays a robot at level 0
    assert summary.planner == planner


def test_a_window_plans_chains_of_moves_whose_first_is_the_plain_step() -> None:
    floor, cell = grid(AISLES)
    rng = np.random.default_rng(5)
    starts = rng.choice(floor.n_cells, 12, replace=False)
    goals = rng.choice(floor.n_cells, 12, replace=False)
    plain, ahead = PibtJointPlanner(), PibtJointPlanner(window=3)
    plain.attach(floor)
    ahead.attach(floor)
    frozen, closed = np.zeros(12, dtype=bool), np.zeros(0, dtype=np.int64)
    rows = ahead.plan(1, starts, goals, frozen, closed)
    assert rows.shape == (12, 3)
    assert rows[:, 0].tolist() == plain.plan(1, starts, goals, frozen, closed).tolist()
    before = starts
    for k in range(3):
        step_checked(floor, before, rows[:, k])
        before = rows[:, k]
    # the priorities go on from the committed step alone: the next call is the plain one's
    assert (
        ahead.plan(2, rows[:, 0], goals, frozen, closed)[:, 0].tolist()
        == plain.plan(2, rows[:, 0], goals, frozen, closed).tolist()
    )


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["pibt", "pibt-window", "pibt-guided"])
@pytest.mark.parametrize("level", [1, 3, 5])
def test_faults_give_no_planner_error_and_no_collision(
    tmp_path: Path, level: int, planner: str
) -> None:
    summary = run(on_aisles(tmp_path, 8, level), engine="discrete", planner=planner).summary
    assert summary.planner_errors == 0 and summary.collisions == 0
    assert summary.deadlocks == 0
    if level < 5:
        # at level 5 seven of the eight robots are offline on average (the paper's link
        # model): PIBT, whose plans reach one (or K) steps, falls behind the 1500 steps
        assert summary.outcome == "finished", summary.deadlock_detail


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["pibt", "pibt-guided"])
def test_the_paper_task_model_on_a_two_way_floor_finishes_with_pibt(tmp_path, planner) -> None:
    # the paper's tasks: pickups and deliveries at stations, robots parked on home cells
    sys.path.insert(0, str(Path(__file__).parent))
    from test_twoway_runs import scenario

    summary = run(scenario(tmp_path, 16, 60, 0), engine="discrete", planner=planner).summary
    assert summary.outcome == "finished", summary.deadlock_detail
    assert summary.tasks_finished == 60
    assert summary.planner_errors == 0 and summary.collisions == 0
    assert summary.safety_stops == 0  # nothing delays a robot at level 0


def test_the_same_run_twice_makes_the_same_moves(tmp_path: Path) -> None:
    def moves() -> list:
        result = run(on_aisles(tmp_path, 8, 3), engine="discrete", planner="pibt")
        return [(s.step, s.moving, s.tasks_finished, s.delayed, s.lost) for s in result.steps]

    first, second = moves(), moves()
    assert len(first) == len(second) > 10
    assert first == second


class Standstill:
    """A joint planner of the caller's: nobody moves."""

    def attach(self, floor: JointFloor) -> None:
        self.cells = floor.n_cells

    def plan(self, step, positions, goals, frozen, closed):
        assert not positions.flags.writeable and not goals.flags.writeable  # read-only inputs
        return positions.copy()


def test_a_joint_planner_of_ones_own_is_run_and_named_custom(tmp_path: Path) -> None:
    scenario = on_aisles(tmp_path, 4).with_overrides(sim={"max_steps": 20})
    result = run(scenario, engine="discrete", joint_planner=Standstill())
    assert result.summary.planner == "custom"
    assert result.summary.outcome == "max_steps" and result.summary.planner_errors == 0
    assert len(result.steps) == 20 and all(s.moving == 0 for s in result.steps)


class Nonsense:
    """A joint planner of the caller's that answers in the wrong shape."""

    def attach(self, floor: JointFloor) -> None:
        pass

    def plan(self, step, positions, goals, frozen, closed):
        return {"robot 0": "north"}


def test_a_joint_planner_answering_in_the_wrong_shape_stops_the_run(tmp_path: Path) -> None:
    from whsumo.errors import PolicyError

    with pytest.raises(PolicyError, match=r"Nonsense\.plan: returned .*expected an int array"):
        run(on_aisles(tmp_path, 4), engine="discrete", joint_planner=Nonsense())


@pytest.mark.slow
def test_the_lab_floor_of_one_way_lanes_finishes_every_task_with_pibt(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(
        ["run", "lab", "--engine", "discrete", "--planner", "pibt", "--out", str(out), "--quiet"]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["planner"] == "pibt"
    assert summary["tasks_finished"] == summary["tasks_published"] == 12
    assert summary["collisions"] == 0 and summary["planner_errors"] == 0


def test_pibt_in_sumo_on_a_one_way_floor_is_refused_in_one_line(capsys) -> None:
    code = main(["run", "lab", "--engine", "sumo", "--planner", "pibt", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "lab" in err[0] and "--planner" in err[0] and "lock-step world only" in err[0]


def test_the_executor_switch_on_a_two_way_floor_in_sumo_is_refused_in_one_line(
    tmp_path: Path, capsys
) -> None:
    toml = aisles_toml(tmp_path, 2, 2)
    out = tmp_path / "run"
    code = main(["run", str(toml), "--engine", "sumo", "--execute", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "aisles.toml" in err[0] and "sim.execute" in err[0] and "two-way" in err[0]
    assert not out.exists()


def test_an_unknown_planner_is_refused(tmp_path: Path) -> None:
    from whsumo.errors import InputError

    with pytest.raises(InputError, match="unknown planner 'lacam'"):
        run(on_aisles(tmp_path, 2), engine="discrete", planner="lacam")


def aisles_toml(tmp_path: Path, robots: int, tasks: int) -> Path:
    """A scenario file of errands on the aisle grid."""
    (tmp_path / "aisles.map").write_text("\n".join(AISLES) + "\n", encoding="utf-8")
    toml = tmp_path / "aisles.toml"
    toml.write_text(
        'name = "aisles"\nseed = 1\n[layout]\ngenerator = "map"\nmap = "aisles.map"\n'
        'floor = "two-way"\n[layout.symbols]\ne = "task"\n"." = "travel"\n'
        f"[fleet]\nrobots = {robots}\n"
        f'[tasks]\nmodel = "errands"\ncount = {tasks}\nerrands = 1\nreveal = 1.0\n'
        "[uncertainty]\nlevel = 0\n",
        encoding="utf-8",
    )
    return toml


def test_the_cli_runs_pibt_and_the_summary_says_so(tmp_path: Path, capsys) -> None:
    toml = aisles_toml(tmp_path, 4, 12)
    for planner in ("pibt", "paper"):
        out = tmp_path / planner
        code = main(
            ["run", str(toml), "--engine", "discrete", "--planner", planner, "--out", str(out)]
            + ["--quiet"]
        )
        assert code == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["planner"] == planner
        assert summary["tasks_finished"] == 12
    shown = capsys.readouterr().out
    assert "pibt planner" in shown


def test_a_sweep_sets_the_planners_side_by_side_with_one_seed(tmp_path: Path) -> None:
    from whsumo.sweep.plan import SweepSpec, plan_runs

    toml = aisles_toml(tmp_path, 4, 12)
    spec = SweepSpec(
        scenario=str(toml), experiments=("B",), levels=(0, 1), trials=2, planners=("paper", "pibt")
    )
    points = plan_runs(spec, tmp_path / "sweep")
    assert [(p.variant, p.planner) for p in points] == [("heat", "paper")] * 4 + [
        ("pibt", "pibt")
    ] * 4
    paper, pibt = points[:4], points[4:]
    assert [p.seed for p in paper] == [p.seed for p in pibt]  # paired: the same draws
    assert not {p.key for p in paper} & {p.key for p in pibt}
    assert all("--planner pibt" in p.command for p in pibt)
    assert not any("--planner" in p.command for p in paper)
    assert pibt[0].label.endswith("-pibt")


def test_a_sweep_plans_pibt_on_a_one_way_floor_and_refuses_an_unknown_planner() -> None:
    from whsumo.errors import InputError
    from whsumo.sweep.plan import SweepSpec, plan_runs

    spec = SweepSpec(scenario="lab", experiments=("B",), levels=(1,), planners=("pibt",))
    points = plan_runs(spec, "unused")
    assert points and all("--planner pibt" in p.command for p in points)
    with pytest.raises(InputError, match="unknown planner"):
        plan_runs(SweepSpec(scenario="lab", planners=("lacam",)), "unused")


@pytest.mark.slow
def test_a_sweep_runs_both_planners_and_reports_them(tmp_path: Path) -> None:
    import csv

    toml = aisles_toml(tmp_path, 4, 12)
    out = tmp_path / "sweep"
    code = main(
        ["sweep", str(toml), "--experiments", "B", "--levels", "0,1", "--trials", "1"]
        + ["--planners", "paper,pibt", "--workers", "1", "--out", str(out), "--quiet"]
    )
    assert code == 0
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["planner"], r["variant"], r["level"]) for r in rows) == [
        ("paper", "heat", "0"),
        ("paper", "heat", "1"),
        ("pibt", "pibt", "0"),
        ("pibt", "pibt", "1"),
    ]
    assert all(r["outcome"] == "finished" and r["planner_errors"] == "0" for r in rows)
    assert main(["report", str(out)]) == 0
    assert "PIBT (joint planner)" in (out / "report.md").read_text()


@pytest.mark.sumo
@pytest.mark.slow
@pytest.mark.parametrize("planner", ["pibt", "pibt-guided"])
def test_sumo_finishes_every_task_with_pibt(planner: str) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "net"))
    from twowayhelp import SMALL_ROWS, SMALL_STATIONS, two_way_layout, two_way_scenario

    from whsumo.api import simulation

    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    scenario = two_way_scenario(3, tasks=6, faults=False, max_steps=400)
    with simulation(scenario, "sumo", layout=layout, planner=planner) as sim:
        outcome = sim.loop.run()
        assert outcome == "finished"
        assert sim.recorder.steps[-1].tasks_finished == 6
        safety = sim.world.safety()
    assert safety["collisions"] == 0
    assert safety["planner_errors"] == 0
