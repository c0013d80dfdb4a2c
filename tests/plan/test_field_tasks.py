"""The field's task models on small floors with known answers: errands (LoRR) and kiva goals
(RHCR), run in the lock-step world, and their bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import networkx as nx
import pytest
from fieldhelp import field_scenario, two_way_floor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tomlhelp import write_scenario

from whsumo.api import run, simulation
from whsumo.cli import main
from whsumo.config import load_scenario, to_dict
from whsumo.engine.books import Phase
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.metrics.runfiles import ResultRow, read_results, write_results
from whsumo.plan.make_way import STALLED_STEPS, Ways
from whsumo.plan.robots import STATE_CODES, RobotState

# A two-way floor: robot homes in the corners, task cells in row 1, working cells in row 3.
ROWS = [
    "r.....r",
    ".e.e.e.",
    ".......",
    ".w.@.w.",
    "r.....r",
]
WIDTH = len(ROWS[0])


def loc(row: int, col: int) -> int:
    return row * WIDTH + col


class Cells:
    """An observer: every robot's cell after every step (the fleet before step 1 first)."""

    def __init__(self) -> None:
        self.after: list[list[int]] = []
        self.steps: list[int] = []

    def on_step(self, info) -> None:
        if not self.after:
            self.after.append(list(info.observation.sensed.cells))
            self.steps.append(0)
        self.after.append(list(info.outcome.sensed.cells))
        self.steps.append(info.outcome.step)


class SafetyStops:
    """An observer: the moves the robots' own avoidance held back, over the run."""

    def __init__(self) -> None:
        self.total = 0

    def on_step(self, info) -> None:
        self.total += info.status.safety_stops


def run_floor(scenario, layout, observer=None):
    """(outcome, the books, last step, safety counts) of a lock-step run of `scenario` on
    `layout`; the safety counts are the world's and the run's `safety_stops`."""
    stops = SafetyStops()
    observers = (stops,) if observer is None else (stops, observer)
    with simulation(scenario, "discrete", layout=layout, observers=observers) as sim:
        outcome = sim.loop.run()
        safety = {**sim.world.safety(), "safety_stops": stops.total}
        return outcome, sim.books, sim.loop.step_index, safety


def assert_safe_at_level_0(safety) -> None:
    """The counts that can fail (the lock-step world's `conflicts` cannot: it refuses every
    move into a claimed cell and every swap): no planner error, no collision by the monitor,
    and, nothing delaying a robot at level 0, no safety stop either."""
    assert safety["planner_errors"] == 0, safety
    assert safety["collisions"] == 0, safety
    assert safety["safety_stops"] == 0, safety


def task_file(tmp_path: Path, tasks: list[list[int]]) -> Path:
    path = tmp_path / "tasks.txt"
    path.write_text(f"{len(tasks)}\n" + "".join(",".join(map(str, t)) + "\n" for t in tasks))
    return path


def first_visits_in_order(cells: list[int], goals: list[int]) -> list[int]:
    """The frame indices at which a walk over `cells` first stands on each goal in turn."""
    found, at = [], 0
    for goal in goals:
        while cells[at] != goal:
            at += 1
        found.append(at)
    return found


def test_an_errand_task_is_done_when_its_robot_has_stood_on_its_cells_in_order(tmp_path):
    layout = two_way_floor(ROWS)
    errands = [loc(3, 5), loc(1, 1), loc(3, 1)]  # w, e, w: across the floor and back
    path = task_file(tmp_path, [errands])
    scenario = field_scenario(1, model="errands", file=str(path))
    cells = Cells()
    outcome, level, last, safety = run_floor(scenario, layout, cells)
    assert outcome == "finished"
    assert_safe_at_level_0(safety)
    (task,) = level.tasks
    goals = [layout.cell_of_location[x] for x in errands]
    assert list(task.goals) == goals
    walk = [frame[0] for frame in cells.after]
    visits = first_visits_in_order(walk, goals)
    assert task.finished == cells.steps[visits[-1]]  # the step it first stood on the last one
    assert task.picked == cells.steps[visits[0]]
    assert visits[0] < visits[1] < visits[2]
    assert task.errands_done == 3 and level.goals_reached == 3
    assert level.phase[0] is Phase.IDLE and walk[-1] == goals[-1]  # waits where it finished
    assert last == task.finished


def test_reveal_one_per_robot_reveals_the_next_task_when_one_finishes():
    layout = two_way_floor(ROWS)
    scenario = field_scenario(2, model="errands", count=8, errands=2, reveal=1)
    outcome, level, _, _ = run_floor(scenario, layout)
    assert outcome == "finished"
    tasks = sorted(level.tasks, key=lambda t: t.id)
    assert len(tasks) == 8 and all(t.finished is not None for t in tasks)
    assert [t.published for t in tasks[:2]] == [1, 1]  # reveal x robots at the start
    finishes = sorted(t.finished for t in tasks)
    # every later task is revealed the step after a task finishes, one per finished task
    assert [t.published for t in tasks[2:]] == [f + 1 for f in finishes[:6]]
    for step in range(1, max(finishes) + 1):
        revealed = sum(t.published <= step for t in tasks)
        finished = sum(t.finished < step for t in tasks)
        assert revealed - finished <= 2


def test_dwell_keeps_the_robot_on_each_errand_cell_for_its_seconds(tmp_path):
    layout = two_way_floor(ROWS)
    errands = [loc(1, 3), loc(3, 5)]
    path = task_file(tmp_path, [errands])
    goals = [layout.cell_of_location[x] for x in errands]
    results = {}
    for dwell in (0.0, 2.0):
        scenario = field_scenario(1, model="errands", file=str(path), dwell_s=dwell)
        cells = Cells()
        outcome, level, _, _ = run_floor(scenario, layout, cells)
        assert outcome == "finished"
        walk = [frame[0] for frame in cells.after]
        first = first_visits_in_order(walk, goals)
        stay = 0
        while walk[first[0] + stay + 1] == goals[0]:
            stay += 1
        results[dwell] = (level.tasks[0], first, stay)
    (task0, first0, stay0), (task2, first2, stay2) = results[0.0], results[2.0]
    assert task0.picked == task2.picked  # the same arrival: counted when it stands there
    assert stay0 == 0 and stay2 == 2  # 2 s at 1 s steps: two more steps on the cell
    assert task0.finished == first0[1]  # no dwell: done on arrival at the last cell
    assert task2.finished == first2[1] + 2  # the last errand's dwell too


def test_kiva_goals_never_repeat_back_to_back_and_count_on_arrival():
    layout = two_way_floor(ROWS)
    scenario = field_scenario(3, model="kiva", max_steps=150)
    cells = Cells()
    outcome, level, last, safety = run_floor(scenario, layout, cells)
    assert outcome == "finished" and last == 150  # kiva ends at max_steps: a normal end
    assert_safe_at_level_0(safety)
    endpoints = set(layout.goal_cells)
    starts = cells.after[0]
    assert set(starts) <= set(layout.home_cells)  # robots start on home cells
    for robot in range(3):
        mine = sorted((t for t in level.tasks if t.robot == robot), key=lambda t: t.id)
        goals = [t.goals[0] for t in mine]
        assert len(mine) >= 3 and set(goals) <= endpoints
        assert all(a != b for a, b in zip(goals, goals[1:], strict=False))
        assert mine[-1].finished is None  # it always holds a next goal
        for task in mine[:-1]:  # finished the first step its robot stood on its goal
            frames = [
                k
                for k, step in enumerate(cells.steps)
                if step >= task.assigned and cells.after[k][robot] == task.goals[0]
            ]
            assert task.finished == cells.steps[frames[0]]
    finished = [t for t in level.tasks if t.finished is not None]
    assert level.goals_reached == len(finished)


def test_kiva_draws_come_from_the_seeded_task_stream():
    layout = two_way_floor(ROWS)

    def goals(seed):
        scenario = field_scenario(2, model="kiva", max_steps=60).with_overrides(seed=seed)
        _, level, _, _ = run_floor(scenario, layout)
        return [(t.robot, t.goals, t.finished) for t in level.tasks]

    assert goals(3) == goals(3)
    assert goals(3) != goals(4)


@st.composite
def small_floors(draw):
    """A floor of 5..7 x 5..7 cells with pillars (walls) at some of the odd-odd positions,
    as the field's warehouse maps have shelves between aisles (so every cell lies on a loop:
    a one-wide dead end is the motion level's problem, not the task model's), 2..4 endpoint
    cells beside them and 1..3 robot homes."""
    height, width = draw(st.integers(5, 7)), draw(st.integers(5, 7))
    pillars = [(r, c) for r in range(1, height - 1, 2) for c in range(1, width - 1, 2)]
    walls = set(draw(st.lists(st.sampled_from(pillars), unique=True)))
    free = [(r, c) for r in range(height) for c in range(width) if (r, c) not in walls]
    assert nx.is_connected(nx.grid_2d_graph(height, width).subgraph(free))
    robots = draw(st.integers(1, 3))
    ends = draw(st.integers(2, 4))
    order = draw(st.permutations(free))
    homes, endpoints = order[:robots], order[robots : robots + ends]
    rows = [["." if (r, c) not in walls else "@" for c in range(width)] for r in range(height)]
    for r, c in homes:
        rows[r][c] = "r"
    for r, c in endpoints:
        rows[r][c] = "e"
    return ["".join(row) for row in rows], robots


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    floor=small_floors(),
    count=st.integers(1, 6),
    errands=st.integers(1, 3),
    reveal=st.integers(1, 2),
    seed=st.integers(0, 1000),
)
def test_every_revealed_errand_task_is_finished_on_random_floors(
    floor, count, errands, reveal, seed
):
    rows, robots = floor
    layout = two_way_floor(rows)
    scenario = field_scenario(
        robots, model="errands", count=count, errands=errands, reveal=reveal, max_steps=600
    ).with_overrides(seed=seed)
    outcome, level, _, safety = run_floor(scenario, layout)
    assert outcome == "finished", (rows, level.deadlocked)
    assert_safe_at_level_0(safety)
    assert len(level.tasks) == count
    assert all(t.finished is not None and t.errands_done == len(t.goals) for t in level.tasks)
    assert level.goals_reached == count * errands == sum(len(t.goals) for t in level.tasks)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["errands", "kiva"])
def test_a_lockstep_run_of_each_field_model_on_a_one_way_floor_to_its_end(model, tmp_path):
    lab = load_scenario("lab")
    tasks = {"model": model, "fixed": [], "count": 6, "errands": 2}
    scenario = lab.with_overrides(tasks=tasks, sim={"max_steps": 300})
    result = run(scenario, "discrete", out_dir=tmp_path / "run")
    summary = result.summary
    assert summary.outcome == "finished" and summary.ok
    assert summary.task_model == model
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["task_model"] == model and saved["goals"] == summary.goals
    with (tmp_path / "run" / "tasks.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    names = {s.name for s in build_layout(scenario).stations}
    goals = [row["errands"].split() for row in rows]
    assert len(rows) == summary.tasks_published and all(g and set(g) <= names for g in goals)
    assert all(row["pickup"] == row["working"] == "" for row in rows)
    if model == "kiva":
        assert summary.steps == 300 and summary.makespan is None
        assert summary.goals == summary.tasks_finished > 0
    else:
        assert summary.tasks_finished == 6 and summary.goals == 12
        assert summary.makespan == summary.steps
    assert summary.goals_per_step == pytest.approx(summary.goals / summary.steps)
    step_s = scenario.sim.control_step_s
    assert summary.goals_per_hour == pytest.approx(summary.goals / (summary.steps * step_s) * 3600)


@pytest.mark.sumo
def test_kiva_goals_run_in_sumo_on_a_one_way_floor():
    tasks = {"model": "kiva", "fixed": []}
    scenario = load_scenario("lab").with_overrides(tasks=tasks, sim={"max_steps": 60})
    summary = run(scenario, "sumo").summary
    assert summary.outcome == "finished" and summary.steps == 60
    assert summary.collisions == 0 and summary.deadlocks == 0
    assert summary.goals == summary.tasks_finished > 0


def test_the_cli_summary_names_the_task_model_and_its_goals(tmp_path, capsys):
    tasks = {"model": "kiva", "fixed": []}
    scenario = load_scenario("lab").with_overrides(tasks=tasks, sim={"max_steps": 40})
    path = write_scenario(tmp_path / "kiva.toml", to_dict(scenario))
    code = main(["run", str(path), "--engine", "discrete", "--quiet", "--out", str(tmp_path / "r")])
    out = capsys.readouterr().out
    assert code == 0, out
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert "finished: 40 steps of kiva goals" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("goals reached"))
    assert f"{summary['goals']} (kiva task model)" in line
    assert f"{summary['goals_per_step']:.2f} goals/step" in line


def test_a_paper_run_counts_pickups_and_deliveries_as_goals(tmp_path):
    scenario = load_scenario("lab").with_overrides(tasks={"fixed": []}, sim={"max_steps": 2000})
    scenario = scenario.with_overrides(tasks={"count": 3, "frequency": 1.0})
    summary = run(scenario, "discrete").summary
    assert summary.task_model == "paper" and summary.outcome == "finished"
    assert summary.goals == 2 * summary.tasks_finished == 6


def test_the_state_codes_of_the_paper_stay_where_trajectory_files_have_them():
    assert [STATE_CODES[s] for s in list(RobotState)[:6]] == list(range(6))
    assert STATE_CODES[RobotState.ERRAND] == 6


# -- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("tasks", "line", "reason"),
    [
        ([[loc(3, 3)]], "line 2", "no free cell"),  # the wall
        ([[loc(1, 1)], [loc(9, 0)]], "line 3", "off the map"),
    ],
)
def test_an_errand_off_the_floor_is_refused_naming_the_line(tmp_path, tasks, line, reason):
    path = task_file(tmp_path, tasks)
    scenario = field_scenario(1, model="errands", file=str(path))
    with pytest.raises(InputError, match=reason) as caught:
        run_floor(scenario, two_way_floor(ROWS))
    assert caught.value.source == str(path) and caught.value.key == line


def test_a_task_line_with_a_non_number_is_refused(tmp_path):
    path = tmp_path / "tasks.txt"
    path.write_text("2\n8,9\n8,x\n")
    scenario = field_scenario(1, model="errands", file=str(path))
    with pytest.raises(InputError, match="whole number") as caught:
        run_floor(scenario, two_way_floor(ROWS))
    assert caught.value.key == "line 3"


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("3\n0\n6\n", "the count says 3 lines follow, the file has 2"),
        ("2\n0\n24\n", "no free cell"),  # 24 = map 3:3, the wall
        ("1\n0\n", "1 start locations for 2 robots"),
        ("2\n0\n0\n", "starts where robot 0 does"),
    ],
)
def test_bad_start_files_are_refused(tmp_path, text, reason):
    path = tmp_path / "agents.txt"
    path.write_text(text)
    raw = field_scenario(2, model="kiva", max_steps=10)
    scenario = raw.with_overrides(fleet={"start_file": str(path)})
    with pytest.raises(InputError, match=reason):
        run_floor(scenario, two_way_floor(ROWS))


def test_robots_start_where_the_agent_file_says(tmp_path):
    path = tmp_path / "agents.txt"
    path.write_text(f"2\n{loc(2, 3)}\n{loc(0, 1)}\n")
    layout = two_way_floor(ROWS)
    scenario = field_scenario(2, model="kiva", max_steps=5)
    scenario = scenario.with_overrides(fleet={"start_file": str(path)})
    cells = Cells()
    run_floor(scenario, layout, cells)
    assert cells.after[0] == [layout.cell_of_location[loc(2, 3)], layout.cell_of_location[1]]


@pytest.mark.parametrize(
    ("tasks", "key"),
    [
        ({"model": "kiva", "file": "tasks.txt"}, "tasks.file"),
        ({"model": "errands", "fixed": [{"pickup": "a", "working": "b"}]}, "tasks.fixed"),
        ({"model": "lorr"}, "tasks.model"),
        ({"model": "errands", "dwell_s": -1.0}, "tasks.dwell_s"),
        ({"model": "errands", "reveal": 0}, "tasks.reveal"),
    ],
)
def test_task_model_keys_that_cannot_apply_are_refused_naming_the_key(tmp_path, tasks, key):
    (tmp_path / "tasks.txt").write_text("1\n0\n")
    with pytest.raises(InputError) as caught:
        field_scenario(1, source=str(tmp_path / "s.toml"), **tasks)
    assert caught.value.key == key


def test_results_csv_keeps_the_task_model_and_goals(tmp_path):
    where = dict(experiment="e", variant="v", frequency=1.0, level=0, trial=0, seed=1, key="k")
    row = ResultRow(
        **where, label="l", task_model="kiva", goals=12, goals_per_step=0.5, goals_per_hour=1800.0
    )
    write_results(tmp_path / "results.csv", [row])
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header[-4:] == ["task_model", "goals", "goals_per_step", "goals_per_hour"]
    assert read_results(tmp_path / "results.csv") == [row]


def test_validate_reads_an_errand_file_against_the_floor(tmp_path, capsys):
    (tmp_path / "tasks.txt").write_text("1\n0,1\n")
    raw = to_dict(load_scenario("lab").with_overrides(tasks={"model": "errands", "fixed": []}))
    raw["tasks"].pop("fixed")
    raw["tasks"]["file"] = "tasks.txt"
    path = write_scenario(tmp_path / "errands.toml", raw)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tasks.txt" in err[0] and "needs a floor read from a map" in err[0]


def test_a_standing_robot_that_cuts_a_stalled_robot_off_is_sent_into_the_side_branch():
    # 0 - 1 - 2 - 3, and 1 - 4: robot 7 waits on 1, the only way from 0 to 3
    ways = Ways([[1], [0, 2, 4], [1, 3], [2], [1]])
    movers = [(0, 3, 0)]  # at 0, heading for 3, no progress since step 0
    assert ways.in_the_way({1: 7}, {1}, movers, step=1) == ([], {3})  # not stalled yet
    blockers, needed = ways.in_the_way({1: 7}, {1}, movers, step=STALLED_STEPS)
    assert blockers == [7] and needed == {0, 1, 2, 3}
    assert ways.aside([1], taken={0, 1}, needed=needed, endpoints=()) == [4]
    # a way round exists (2 - 3 also from 0 over 5): traffic, nobody is sent away
    ways_round = Ways([[1, 5], [0, 2, 4], [1, 3, 5], [2], [1], [0, 2]])
    assert ways_round.in_the_way({1: 7}, {1}, movers, step=STALLED_STEPS) == ([], {3})
