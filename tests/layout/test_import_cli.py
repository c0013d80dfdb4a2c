"""`whsumo import`, `validate --picture` and map floors through the whole CLI: a map becomes a
scenario that validates, exports, runs and reports; broken maps are one line, exit 2, nothing
written."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from docshelp import console_block
from maphelp import KIVA, SORTATION

from whsumo.cli import main


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


@pytest.mark.sumo
def test_import_writes_a_scenario_that_every_command_takes(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA)
    scenario = tmp_path / "kiva.toml"
    assert (
        main(
            [
                "import",
                str(tmp_path / "kiva.map"),
                "-o",
                str(scenario),
                "--robots",
                "6",
                "--picture",
                str(tmp_path / "kiva.png"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "stations:" in out and "ok   C1" in out and "dropped cells: none" in out
    assert png_size(tmp_path / "kiva.png")[0] > 300
    text = scenario.read_text()
    assert 'generator = "map"' in text and "# " in text  # commented, defaults filled in
    assert main(["validate", str(scenario), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robots"] == 6 and all(data["criteria"].values())
    assert main(["export", str(scenario), "-o", str(tmp_path / "sumo")]) == 0
    assert (
        main(
            [
                "run",
                str(scenario),
                "--engine",
                "discrete",
                "--tasks",
                "12",
                "--quiet",
                "--out",
                str(tmp_path / "run"),
            ]
        )
        == 0
    )
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["tasks_finished"] == 12 and summary["conflicts"] == 0
    assert main(["report", str(tmp_path / "run")]) == 0
    assert (tmp_path / "run" / "report.html").is_file()


def test_import_does_not_replace_a_file_without_force(tmp_path, capsys):
    (tmp_path / "floor.map").write_text(SORTATION)
    out = tmp_path / "floor.toml"
    out.write_text("# mine\n")
    assert main(["import", str(tmp_path / "floor.map"), "-o", str(out)]) == 2
    assert out.read_text() == "# mine\n"
    assert "--force" in capsys.readouterr().err
    assert main(["import", str(tmp_path / "floor.map"), "-o", str(out), "--force"]) == 0
    assert 'generator = "map"' in out.read_text()


def test_validate_draws_a_generated_floor_too(tmp_path, capsys):
    assert main(["validate", "lab", "--picture", str(tmp_path / "lab.png")]) == 0
    assert "picture:" in capsys.readouterr().out
    assert png_size(tmp_path / "lab.png")[0] > 300


BROKEN = {
    "ragged": ("@@@@@\n@...@\n@..@\n@@@@@\n", "line 3"),
    "header-disagrees": ("type octile\nheight 5\nwidth 4\nmap\n@@@@\n@..@\n@@@@\n", "line 2"),
    "unknown-symbol": ("@@@@@@\n@.ZZ.@\n@@@@@@\n", "col"),
    "no-task-station": ("@@@@@@@\n@.....@\n@.@@@.@\n@r...w@\n@@@@@@@\n", "task station"),
    "no-working-station": ("@@@@@@@\n@.....@\n@.@@@.@\n@r...e@\n@@@@@@@\n", "working"),
    "falls-apart": ("@@@@@@@@@@@\n@r.e@@@.w.@\n@...@@@...@\n@@@@@@@@@@@\n", "connected"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_broken_map_is_one_line_exit_2_and_nothing_written(tmp_path, case):
    text, says = BROKEN[case]
    (tmp_path / "bad.map").write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "whsumo.cli", "import", "bad.map", "-o", "bad.toml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "bad.map" in lines[0] and says in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.map"]


@pytest.mark.parametrize(
    "option, value, says",
    [
        ("--cell-m", "-1", "--cell-m: layout.cell_m: must be > 0.0"),
        ("--symbols", "e=table", "--symbols"),
    ],
)
def test_a_bad_import_option_is_named_in_the_error(tmp_path, capsys, option, value, says):
    (tmp_path / "kiva.map").write_text(KIVA)
    args = ["import", str(tmp_path / "kiva.map"), "-o", str(tmp_path / "k.toml"), option, value]
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], lines
    assert not (tmp_path / "k.toml").exists()


def test_more_robots_than_robot_stations_is_refused(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA)
    assert (
        main(
            [
                "import",
                str(tmp_path / "kiva.map"),
                "-o",
                str(tmp_path / "k.toml"),
                "--robots",
                "100000",
            ]
        )
        == 2
    )
    assert "robot" in capsys.readouterr().err
    assert not (tmp_path / "k.toml").exists()


@pytest.mark.slow
def test_a_sweep_and_its_report_take_an_imported_floor(tmp_path):
    (tmp_path / "kiva.map").write_text(KIVA)
    scenario = tmp_path / "kiva.toml"
    assert main(["import", str(tmp_path / "kiva.map"), "-o", str(scenario), "--robots", "6"]) == 0
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "sweep",
                str(scenario),
                "--experiments",
                "B",
                "--levels",
                "0,1",
                "--trials",
                "1",
                "--tasks",
                "8",
                "--frequency",
                "0.5",
                "--workers",
                "1",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert len(list(out.glob("runs/*/summary.json"))) == 2
    assert main(["report", str(out)]) == 0
    assert list(out.glob("*.png"))  # the figures, the imported floor's heat map among them


def test_the_floor_rules_page_shows_what_import_prints_for_its_example(
    tmp_path, capsys, monkeypatch
):
    docs = Path(__file__).resolve().parents[2] / "docs"
    monkeypatch.chdir(docs / "examples")
    argv = ["import", "floor-rules.map", "-o", str(tmp_path / "rules.toml"), "--robots", "4"]
    assert main(argv) == 0
    printed = capsys.readouterr().out.splitlines()
    shown = console_block(docs / "floors.md")
    # the page shows every line but the scenario's path, and the read time may differ
    printed = [line for line in printed if not line.lstrip().startswith("scenario:")]
    strip_time = [line.split(", read in")[0] for line in shown]
    assert strip_time == [line.split(", read in")[0] for line in printed]
