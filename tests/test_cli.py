"""`whsumo validate` (and export's input errors): exit codes, JSON, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from whsumo.cli import main
from whsumo.config import RUN_KNOBS
from whsumo.layout import CRITERIA

REPO = Path(__file__).resolve().parents[1]

SMALL = """\
name = "small"
[layout]
floor_m = [40.0, 40.0]
face_cells = 6
[layout.robot]
blocks = 2
block_size = 4
[layout.task]
blocks = 4
block_size = 6
[layout.working]
blocks = 2
block_size = 3
[fleet]
robots = {robots}
"""


def small(tmp_path: Path, robots: int = 5) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL.format(robots=robots), encoding="utf-8")
    return path


def one_line(text: str) -> str:
    lines = text.splitlines()
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


def test_validate_paper_json(capsys, monkeypatch) -> None:
    monkeypatch.chdir(REPO)
    assert main(["validate", "scenarios/paper.toml", "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    data = json.loads(out)
    assert data["robot_stations"] == 1008
    assert data["task_stations"] == 3528
    assert data["working_stations"] == 432
    assert data["robots"] == 1008
    assert data["sectors"] == 300
    assert data["entryways"] == 1126
    assert data["floor_m"] == [160.0, 100.0]
    assert data["criteria"] == {name: True for name in CRITERIA}


def test_validate_shipped_name_human_summary(capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # the name works from anywhere, not only the repo root
    assert main(["validate", "paper"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert out.startswith("paper: 160 m x 100 m floor")
    assert "1008 robot, 3528 task, 432 working; robots: 1008" in out
    for name in CRITERIA:
        assert f"ok   {name}" in out
    assert "FAIL" not in out


def test_validate_lab_json(capsys) -> None:
    assert main(["validate", "lab", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["robot_stations"], data["task_stations"], data["working_stations"]) == (12, 32, 16)
    assert data["robots"] == 7
    assert data["floor_m"] == [5.4, 4.2]
    assert all(data["criteria"].values())


def test_folder_named_like_a_shipped_scenario_does_not_shadow_it(
    capsys, tmp_path, monkeypatch
) -> None:
    (tmp_path / "lab").mkdir()
    monkeypatch.chdir(tmp_path)
    assert main(["validate", "lab", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["robots"] == 7


def test_more_robots_than_stations_fails_c1(capsys, tmp_path) -> None:
    path = small(tmp_path, robots=9)
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    line = one_line(err)
    assert line == f"whsumo: error: {path}: C1: 9 robots (fleet.robots) but only 8 robot stations"
    assert "FAIL C1" in out


def test_more_robots_than_stations_json_still_reports(capsys, tmp_path) -> None:
    assert main(["validate", str(small(tmp_path, robots=9)), "--json"]) == 2
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert data["criteria"] == {name: name != "C1" for name in CRITERIA}
    assert data["robot_stations"] == 8 and data["robots"] == 9
    assert ": C1: " in one_line(err)


def test_small_scenario_validates(capsys, tmp_path) -> None:
    assert main(["validate", str(small(tmp_path)), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["robot_stations"] == 8


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (None, "no such scenario file"),
        ('name = "x"\n[layout\n', "malformed TOML"),
        ("[fleet]\nrobots = true\n", "fleet.robots: must be an integer, got a boolean"),
        ("[layout.robot]\ncolour = 1\n", "layout.robot.colour: unknown key"),
        ("[layout]\nfloor_m = [40.0, 40.0]\n", "layout: station blocks do not fit the floor"),
        (
            "[layout]\nfloor_m = [10.0, 10.0]\n",
            "layout.floor_m: floor 10 x 10 m holds no street grid",
        ),
        ("[layout]\ncell_m = -1.0\n", "layout.cell_m: must be > 0.0"),
    ],
    ids=["missing", "malformed", "bool", "unknown-nested", "does-not-fit", "no-grid", "negative"],
)
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, content, expected) -> None:
    path = tmp_path / "bad.toml"
    if content is not None:
        path.write_text(content, encoding="utf-8")
    assert main(["validate", str(path), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    line = one_line(err)
    assert line.startswith(f"whsumo: error: {path}: ")
    assert expected in line


def test_unknown_shipped_name(capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["validate", "nosuch"]) == 2
    line = one_line(capsys.readouterr().err)
    assert "nosuch" in line and "no shipped scenario" in line


def test_export_bad_input_is_one_line(capsys, tmp_path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[fleet]\nrobots = 0\n", encoding="utf-8")
    assert main(["export", str(path), "-o", str(tmp_path / "out")]) == 2
    assert "fleet.robots: must be an integer >= 1" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "content", ['name = "x"\n[layout\n', "[fleet]\nrobots = 100000\n"], ids=["malformed", "c1"]
)
def test_console_script_has_no_traceback(tmp_path, content) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(content, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "whsumo.cli", "validate", str(path), "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == 2
    assert one_line(done.stderr).startswith(f"whsumo: error: {path}: ")


def test_run_flags_are_the_declared_knobs_and_are_bounded(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the help
    for knob in RUN_KNOBS:
        assert f"{knob.option} " in text
        flipped = str(not knob.default).lower()
        said = f"set {knob.key} = {flipped}" if knob.kind is bool else f"replaces {knob.key})"
        assert said in text, knob.key
    out = tmp_path / "run"
    args = ["run", "lab", "--engine", "discrete", "--quiet", "--out", str(out), "--level", "9"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "whsumo: error: --level: uncertainty.level: must be an integer >= 0 and <= 5, got 9"
    ]
    assert not out.exists()
