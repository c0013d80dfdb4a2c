"""`whsumo run` from the command line: files written, options applied, bad input refused."""

from __future__ import annotations

import json

from whsumo.cli import main


def test_run_lab_writes_the_run_folder(tmp_path, capsys):
    out = tmp_path / "lab"
    assert main(["run", "lab", "--engine", "discrete", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks_finished"] == 12 and summary["conflicts"] == 0
    assert summary["config"]["name"] == "lab" and summary["seed"] == 1
    assert {"whsumo", "python", "eclipse-sumo"} <= set(summary["versions"])
    header = (out / "tasks.csv").read_text().splitlines()[0]
    assert header == "task,published,assigned,picked,finished,robot,pickup,working"
    steps = (out / "steps.csv").read_text().splitlines()
    assert len(steps) == summary["steps"] + 1
    text = capsys.readouterr().out
    assert "tasks finished     12 / 12" in text and "0 conflicts" in text


def test_options_override_the_scenario(tmp_path):
    out = tmp_path / "small"
    code = main(["run", "paper", "--robots", "40", "--tasks", "10", "--frequency", "0.5",
                 "--level", "2", "--fm", "0.05", "--k", "2", "--kh", "0", "--kl", "0",
                 "--seed", "7", "--out", str(out), "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0
    assert summary["robots"] == 40 and summary["tasks_published"] == 10
    assert summary["fm"] == 0.05 and summary["fc"] == 0.25  # f_c from level 2, f_m overridden
    options = summary["options"]
    assert (options["k"], options["kh"], options["kl"], options["seed"]) == (2, 0.0, 0.0, 7)


def test_bad_option_value_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["run", "lab", "--fm", "2", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "uncertainty.fm" in err[0]
    assert not (tmp_path / "x").exists()


def test_too_many_robots_fails_c1(tmp_path, capsys):
    assert main(["run", "lab", "--robots", "13", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "C1" in err or "fleet.robots" in err
