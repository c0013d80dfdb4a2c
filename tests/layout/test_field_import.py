"""The field's files through the CLI: `whsumo import MAP --floor two-way --task-model kiva`,
`whsumo import problem.json`, and `whsumo run`/`validate` of a League of Robot Runners problem
file as published; options that do not apply are one line, exit 2, nothing written."""

from __future__ import annotations

import json
import re
import tomllib

import pytest
from lorrhelp import problem

from whsumo.cli import main
from whsumo.config import load_scenario
from whsumo.layout import build_layout
from whsumo.layout.endpoints import start_cells
from whsumo.layout.mapimport import load_problem

# A Kiva-style floor as RHCR draws it: pods `@`, endpoints `e` beside them, homes `r`.
KIVA_MAP = """\
7,9
6
4
1000
.........
.eeeeee..
.@@@@@@.r
.eeeeee.r
.........
r.....r..
.........
"""


# The test problem's room with its goal symbols drawn as plain floor.
MAP_WITHOUT_GOALS = """type octile
height 5
width 6
map
@@@@@@
@....@
@....@
@....@
@@@@@@
"""


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


@pytest.mark.slow
def test_a_kiva_map_imports_as_a_two_way_floor_with_kiva_goals(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA_MAP)
    out = tmp_path / "kiva.toml"
    assert main(["import", str(tmp_path / "kiva.map"), "-o", str(out), "--task-model", "kiva"]) == 0
    printed = capsys.readouterr().out
    assert "two-way: every free map cell" in printed and "task model: kiva" in printed
    raw = tomllib.loads(out.read_text())
    assert raw["layout"]["floor"] == "two-way"
    assert raw["tasks"]["model"] == "kiva"
    assert raw["sim"]["max_steps"] == 1000  # RHCR's runs
    assert raw["fleet"]["robots"] == 4  # the header's agents, and there are 4 homes
    scenario = load_scenario(out)
    assert scenario.layout.floor == "two-way"
    # the lock-step world runs it; kiva has no end, so it stops at max_steps
    run_dir = tmp_path / "run"
    code = main(
        ["run", str(out), "--engine", "discrete", "--max-steps", "40", "--out", str(run_dir)]
    )
    assert code == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["task_model"] == "kiva"
    assert summary["goals"] > 0
    assert " goals reached, " in capsys.readouterr().err  # kiva goals have no total
    assert summary["planner_errors"] == 0 and summary["collisions"] == 0
    if summary["faults"].startswith("no faults"):  # nothing delays a robot: a planner bug
        assert summary["safety_stops"] == 0


def test_the_paper_model_on_a_map_without_working_stations_is_refused(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA_MAP)
    out = tmp_path / "kiva.toml"
    code = main(["import", str(tmp_path / "kiva.map"), "-o", str(out), "--floor", "two-way"])
    assert code == 2
    err = one_line_error(capsys)
    assert "tasks.model" in err and "--task-model kiva" in err
    assert not out.exists()


def test_a_problem_file_imports_with_its_starts_tasks_and_delays(tmp_path, capsys):
    path = problem(tmp_path)
    out = tmp_path / "room.toml"
    assert main(["import", str(path), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "not modelled by whsumo: agentCounter = 10" in printed
    raw = tomllib.loads(out.read_text())
    assert raw["layout"]["floor"] == "two-way"
    assert raw["layout"]["map"] == "maps/room.map"  # relative to the scenario's folder
    assert raw["fleet"] == {"robots": 3, "start_file": "agents/room_3.agents"}
    assert raw["tasks"]["model"] == "errands"
    assert raw["tasks"]["file"] == "tasks/room.tasks"
    assert raw["tasks"]["reveal"] == 1.5
    assert raw["uncertainty"]["model"] == "bernoulli"
    assert raw["uncertainty"]["delay_p"] == 0.02
    scenario = load_scenario(out)
    assert scenario.fleet.start_file == str(tmp_path / "agents" / "room_3.agents")


def test_a_problem_file_runs_as_published(tmp_path, capsys):
    path = problem(tmp_path)
    run_dir = tmp_path / "run"
    code = main(
        ["run", str(path), "--engine", "discrete", "--max-steps", "200", "--out", str(run_dir)]
    )
    assert code == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["task_model"] == "errands"
    assert summary["outcome"] == "finished"
    assert summary["tasks_finished"] == 3
    assert summary["goals"] == 6  # 2 + 1 + 3 errands
    assert summary["planner_errors"] == 0 and summary["collisions"] == 0
    if summary["faults"].startswith("no faults"):  # nothing delays a robot: a planner bug
        assert summary["safety_stops"] == 0
    assert "/3 tasks finished" in capsys.readouterr().err  # the file's count, not tasks.count
    assert main(["validate", str(path)]) == 0
    assert "skip C1: robots start on the cells of" in capsys.readouterr().out


@pytest.mark.parametrize(
    "option", [["--floor", "one-way"], ["--task-model", "kiva"], ["--cell-m", "2"]]
)
def test_map_options_do_not_apply_to_a_problem_file(tmp_path, capsys, option):
    path = problem(tmp_path)
    out = tmp_path / "room.toml"
    assert main(["import", str(path), "-o", str(out), *option]) == 2
    err = one_line_error(capsys)
    assert option[0] in err and "does not apply to a problem file" in err
    assert not out.exists()


def test_a_problem_file_naming_a_missing_map_is_one_line(tmp_path, capsys):
    path = problem(tmp_path, mapFile="maps/gone.map")
    assert main(["run", str(path), "--engine", "discrete"]) == 2
    err = one_line_error(capsys)
    assert "gone.map" in err


@pytest.mark.sumo
@pytest.mark.slow
def test_a_two_way_floor_runs_in_sumo_and_every_command_reads_the_run(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA_MAP)
    scenario = tmp_path / "kiva.toml"
    assert (
        main(["import", str(tmp_path / "kiva.map"), "-o", str(scenario), "--task-model", "kiva"])
        == 0
    )
    assert main(["export", str(scenario), "-o", str(tmp_path / "export")]) == 0
    run_dir = tmp_path / "run"
    argv = ["run", str(scenario), "--engine", "sumo", "--max-steps", "30", "--out", str(run_dir)]
    assert main(argv) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["engine"] == "sumo"
    assert summary["goals"] > 0
    # the independent monitor watched every SUMO step; SUMO's own count beside it
    assert summary["collisions"] == 0 and summary["sumo_collisions"] == 0
    assert summary["planner_errors"] == 0
    capsys.readouterr()
    assert main(["report", str(run_dir)]) == 0
    assert list(run_dir.glob("*.png"))
    assert main(["view", str(run_dir)]) == 0
    assert (run_dir / "view.html").stat().st_size > 1000
    assert main(["replay", str(run_dir), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "every robot ended where the run left it (4/4)" in printed


@pytest.mark.slow
def test_a_sweep_over_a_problem_file_counts_goals(tmp_path, capsys):
    path = problem(tmp_path)
    out = tmp_path / "sweep"
    argv = ["sweep", str(path), "--engine", "discrete", "--trials", "2", "--levels", "0,1"]
    assert main([*argv, "--max-steps", "200", "--out", str(out)]) == 0
    rows = (out / "results.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert "goals" in header and "task_model" in header
    runs = [dict(zip(header, line.split(","), strict=False)) for line in rows[1:]]
    assert len(runs) == 4 and {r["task_model"] for r in runs} == {"errands"}
    assert all(r["planner_errors"] == "0" and r["collisions"] == "0" for r in runs)


@pytest.mark.sumo
@pytest.mark.slow
def test_a_problem_file_runs_in_sumo_from_its_agent_files_starts(tmp_path):
    path = problem(tmp_path, delayConfig=None)
    run_dir = tmp_path / "run"
    argv = ["run", str(path), "--engine", "sumo", "--max-steps", "300", "--out", str(run_dir)]
    assert main(argv) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "finished"
    assert summary["tasks_finished"] == 3 and summary["goals"] == 6
    assert summary["collisions"] == 0 and summary["sumo_collisions"] == 0
    assert summary["planner_errors"] == 0
    # the robots depart from the agent file's first three locations (7, 10, 21), not from
    # robot stations (the map has none)
    layout = build_layout(load_problem(path))
    routes = next((run_dir / "sumo").glob("*.rou.xml")).read_text()
    starts = [int(edge[1:].split("_")[0]) for edge in re.findall(r'route edges="([^"]+)"', routes)]
    assert starts == [layout.cell_of_location[location] for location in (7, 10, 21)]


def test_a_problem_on_a_map_without_goal_symbols_runs_its_own_errands(tmp_path):
    # a random-domain map of the League: only `.` and `@`, the tasks name their own cells
    plain = MAP_WITHOUT_GOALS
    path = problem(tmp_path, map=plain)
    run_dir = tmp_path / "run"
    argv = ["run", str(path), "--engine", "discrete", "--max-steps", "200", "--out", str(run_dir)]
    assert main(argv) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["tasks_finished"] == 3 and summary["goals"] == 6


def test_robots_beyond_the_home_cells_start_on_endpoints_spread_evenly(tmp_path, capsys):
    # RHCR runs kiva.map's 192 homes with 200 robots; here 4 homes and 9 robots: every home
    # gets one, the other 5 start on the 12 endpoint cells, spread in map order.
    (tmp_path / "kiva.map").write_text(KIVA_MAP)
    out = tmp_path / "kiva.toml"
    args = ["import", str(tmp_path / "kiva.map"), "-o", str(out), "--task-model", "kiva"]
    assert main([*args, "--robots", "9"]) == 0
    assert "4 home cells for 9 robots: the other 5 start on endpoint cells" in (
        capsys.readouterr().out
    )
    scenario = load_scenario(out)
    layout = build_layout(scenario)
    starts = start_cells(layout, scenario)
    label = [layout.describe_cell(c) for c in starts]
    assert label[:4] == ["2:8", "3:8", "5:0", "5:6"]  # the homes, map order
    # endpoints 1:1..1:6 then 3:1..3:6; every (12 * i // 5)-th: 0, 2, 4, 7, 9
    assert label[4:] == ["1:1", "1:3", "1:5", "3:2", "3:4"]
    assert len(set(starts)) == 9


def test_more_robots_than_cells_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA_MAP)
    out = tmp_path / "kiva.toml"
    args = ["import", str(tmp_path / "kiva.map"), "-o", str(out), "--task-model", "kiva"]
    assert main([*args, "--robots", "60"]) == 2
    assert "60 robots (fleet.robots) but only 57 cells" in one_line_error(capsys)
    assert not out.exists()
