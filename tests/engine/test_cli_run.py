"""`whsumo run` from the command line: files written, options applied, bad input refused."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys

import pytest
import traci

import whsumo.api
from whsumo.api import run
from whsumo.cli import main
from whsumo.cli.run import print_summary
from whsumo.config import load_scenario, shipped_scenario


@pytest.mark.slow
def test_run_lab_writes_the_run_folder(tmp_path, capsys):
    out = tmp_path / "lab"
    assert main(["run", "lab", "--engine", "discrete", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks_finished"] == 12
    assert summary["planner_errors"] == 0 and summary["safety_stops"] == 0  # level 0
    assert summary["config"]["name"] == "lab" and summary["seed"] == 1
    assert {"whsumo", "python", "eclipse-sumo"} <= set(summary["versions"])
    header = (out / "tasks.csv").read_text().splitlines()[0]
    assert header == "task,published,assigned,picked,finished,robot,pickup,working"
    steps = (out / "steps.csv").read_text().splitlines()
    assert len(steps) == summary["steps"] + 1
    text = capsys.readouterr().out
    assert "tasks finished     12 / 12" in text and "0 planner errors" in text


@pytest.mark.sumo
def test_options_override_the_scenario(tmp_path):
    out = tmp_path / "small"
    code = main(
        [
            "run",
            "paper",
            "--robots",
            "40",
            "--tasks",
            "10",
            "--frequency",
            "0.5",
            "--level",
            "2",
            "--fm",
            "0.05",
            "--k",
            "2",
            "--kh",
            "0",
            "--kl",
            "0",
            "--seed",
            "7",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0
    assert summary["robots"] == 40 and summary["tasks_published"] == 10
    assert summary["fm"] == 0.05 and summary["fc"] == 0.25  # f_c from level 2, f_m overridden
    planner = summary["config"]["planner"]
    assert (planner["k"], planner["kh"], planner["kl"], summary["seed"]) == (2, 0.0, 0.0, 7)


def test_bad_option_value_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["run", "lab", "--fm", "2", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "uncertainty.fm" in err[0]
    assert not (tmp_path / "x").exists()


def test_too_many_robots_fails_c1(tmp_path, capsys):
    assert main(["run", "lab", "--robots", "13", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "C1" in err or "fleet.robots" in err


# -- the SUMO engine's own options -----------------------------------------------------------


@pytest.mark.sumo
def test_sumo_output_keeps_sumo_files_in_the_run_folder(tmp_path, capsys):
    out = tmp_path / "lab"
    assert (
        main(["run", "lab", "--sumo-output", "--step-length", "0.2", "--out", str(out), "--quiet"])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["engine"] == "sumo" and summary["controller"] == "whsumo"
    assert (summary["collisions"], summary["teleports"], summary["emergency_brakes"]) == (0, 0, 0)
    assert summary["config"]["sim"]["step_length_s"] == 0.2
    for name in ("statistics.xml", "summary.xml", "tripinfo.xml", "lab.sumocfg"):
        assert (out / "sumo" / name).stat().st_size > 0, name
    assert "0 collisions, 0 teleports, 0 emergency brakes" in capsys.readouterr().out


def test_gui_without_a_display_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "lab", "--gui", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--gui" in err[0] and "display" in err[0]


def test_sumo_options_need_the_sumo_engine(tmp_path, capsys):
    for extra in (["--gui"], ["--sumo-output"], ["--step-length", "0.1"], ["--controller", "sumo"]):
        assert (
            main(
                [
                    "run",
                    "lab",
                    "--engine",
                    "discrete",
                    *extra,
                    "--quiet",
                    "--out",
                    str(tmp_path / "x"),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and ("--engine" in err[0] or "--controller" in err[0])
    assert main(["run", "lab", "--step-length", "0", "--quiet"]) == 2
    assert "step_length" in capsys.readouterr().err
    assert main(["run", "lab", "--step-length", "0.3", "--quiet"]) == 2  # 1 s is not 3 x 0.3 s
    assert "sim.step_length_s: must divide control_step_s" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.sumo
def test_controller_sumo_runs_the_baseline(tmp_path, capsys):
    out = tmp_path / "base"
    code = main(["run", "lab", "--controller", "sumo", "--out", str(out), "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "sumo"
    assert code == (0 if summary["outcome"] == "finished" and not summary["collisions"] else 1)
    assert "sumo controller" in capsys.readouterr().out


@pytest.mark.sumo
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed")
def test_gui_run_under_xvfb_matches_the_headless_run(tmp_path):
    """--gui drives sumo-gui over traci: the same robots, the same tasks as through libsumo."""
    gui, headless = tmp_path / "gui", tmp_path / "headless"
    done = subprocess.run(
        [
            "xvfb-run",
            "-a",
            sys.executable,
            "-m",
            "whsumo.cli",
            "run",
            "lab",
            "--gui",
            "--quiet",
            "--out",
            str(gui),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert main(["run", "lab", "--quiet", "--out", str(headless)]) == 0
    assert (gui / "tasks.csv").read_text() == (headless / "tasks.csv").read_text()


def test_a_deadlock_is_reported_with_the_robots_and_where_they_stand(tmp_path, capsys):
    summary = run(load_scenario(shipped_scenario("lab")), engine="discrete").summary
    summary = dataclasses.replace(
        summary,
        outcome="deadlock",
        deadlocks=1,
        deadlocked_robots=[4],
        deadlock_detail=[
            {
                "robot": 4,
                "state": "to_pickup",
                "cell": 17,
                "x": 3,
                "y": 5,
                "goal": 40,
                "waiting_steps": 301,
                "lane": "e7_0",
                "pos": 1.5,
            }
        ],
    )
    print_summary(summary, tmp_path)
    text = capsys.readouterr().out
    assert "lab on discrete: DEADLOCK after" in text and "deadlocked robots: [4]" in text
    assert "robot 4 (to_pickup) at cell 17 (x 3, y 5) on e7_0 at 1.5 m, no progress for 301" in text


def test_sumo_gui_closed_mid_run_is_one_line_and_exit_1(tmp_path, capsys, monkeypatch):
    """What traci raises when the user closes sumo-gui during a --gui run."""

    def closed(*args, **kwargs):
        raise traci.exceptions.FatalTraCIError("Connection closed by SUMO.")

    monkeypatch.setattr(whsumo.api, "run", closed)
    assert main(["run", "lab", "--quiet", "--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["whsumo: SUMO error: FatalTraCIError: Connection closed by SUMO."]


def test_the_summary_keeps_one_column_and_gives_times_in_seconds(capsys):
    summary = run(load_scenario(shipped_scenario("lab")), engine="discrete").summary
    print_summary(summary, None)
    lines = capsys.readouterr().out.splitlines()[1:]
    assert len(lines) >= 8
    for line in lines:  # "  label              value": every value starts in column 21
        assert line[:2] == "  " and line[2] != " " and line[20] == " " and line[21] != " ", line
    text = "\n".join(lines)
    step_s = summary.config["sim"]["control_step_s"]
    makespan = summary.makespan
    whole = round(makespan * step_s)
    shown = f"{whole} s" if whole < 60 else f"{whole // 60} min {whole % 60:02d} s"
    assert f"makespan           {makespan} steps ({shown});" in text
    assert "disconnected robots per step" in text and "lost" not in text
    assert "n.a." not in text
