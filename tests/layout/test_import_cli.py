"""`whsumo import`, `validate --picture` and map floors through the whole CLI: a map becomes a
scenario that validates, exports, runs and reports; broken maps are one line, exit 2, nothing
written."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from docshelp import console_block
from maphelp import KIVA, SORTATION

from whsumo.cli import main
from whsumo.config import Scenario, load_scenario
from whsumo.knobs import knobs
from whsumo.layout.mapimport import import_map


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
    assert summary["tasks_finished"] == 12 and summary["planner_errors"] == 0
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
        # bounded before any work starts: a 1e300 m cell would keep netconvert busy for ever
        ("--cell-m", "1e300", "--cell-m: layout.cell_m: must be > 0.0 and <= 100.0, got 1e+300"),
        ("--cell-m", "inf", "--cell-m: layout.cell_m: must be a finite number, got inf"),
        ("--cell-m", "nan", "--cell-m: layout.cell_m: must be a finite number, got nan"),
        # the key the user gave and why, not a key derived from it (sim.max_steps)
        (
            "--robots",
            "1000000000",
            "--robots: fleet.robots: must be an integer >= 1 and <= 1000000, got 1000000000",
        ),
        ("--robots", "0", "--robots: fleet.robots: must be an integer >= 1"),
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


def whsumo(tmp_path: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    """`whsumo ARGS` in its own process, in `tmp_path`, with a strict UTF-8 stdout."""
    return subprocess.run(
        [sys.executable, "-m", "whsumo.cli", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,  # a map that blocks the reader fails here instead of hanging the suite
        env={**os.environ, "PYTHONIOENCODING": "utf-8", **(env or {})},
    )


def one_error_line(done: subprocess.CompletedProcess, *says: str) -> str:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert all(s in lines[0] for s in says), lines[0]
    return lines[0]


HOSTILE = {  # name -> (how to make it in a folder, what the error says)
    "fifo": (lambda d: os.mkfifo(d / "bad.map"), "not a regular file (a FIFO)"),
    "superscript-height": (
        lambda d: (d / "bad.map").write_text("type octile\nheight ²\nwidth 4\nmap\n@@@@\n"),
        "line 2:col 8",
    ),
    "kiva-count": (
        lambda d: (d / "bad.map").write_text("3,4\n²\n1\n5\n@@@@\n@..@\n@@@@\n"),
        "line 2:col 1",
    ),
    "folder": (lambda d: (d / "bad.map").mkdir(), "a folder"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_hostile_map_is_one_line_and_nothing_written(tmp_path, case):
    make, says = HOSTILE[case]
    make(tmp_path)
    done = whsumo(tmp_path, "import", "bad.map", "-o", "bad.toml")
    one_error_line(done, "bad.map", says)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.map"]


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero here")
def test_a_device_as_a_map_is_refused_unread(tmp_path):
    done = whsumo(tmp_path, "import", "/dev/zero", "-o", "z.toml")
    one_error_line(done, "/dev/zero", "a character device")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_folder_name_that_is_not_utf8(tmp_path):
    folder = tmp_path / os.fsdecode(b"maps\xff")
    folder.mkdir()
    (folder / "kiva.map").write_text(KIVA)
    # a scenario elsewhere would have to name the folder, which TOML (UTF-8) cannot hold
    done = whsumo(tmp_path, "import", os.path.join(folder, "kiva.map"), "-o", "kiva.toml")
    one_error_line(done, "maps\\xff/kiva.map", "not UTF-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name]
    # beside the map it names the map by its file name; the report prints the folder
    scenario = folder / "kiva.toml"
    done = whsumo(tmp_path, "import", os.path.join(folder, "kiva.map"), "-o", str(scenario))
    assert done.returncode == 0, done.stderr
    assert "maps\\xff/kiva.toml" in done.stdout
    assert 'map = "kiva.map"' in scenario.read_text(encoding="utf-8")
    done = whsumo(tmp_path, "validate", str(scenario))
    assert done.returncode == 0, done.stderr
    run = ["run", str(scenario), "--engine", "discrete", "--tasks", "2", "--quiet"]
    done = whsumo(tmp_path, *run, "--out", str(folder / "run"))
    assert done.returncode == 0, done.stderr
    assert "maps\\udcff/run" in done.stdout  # the summary prints the folder, escaped


def test_the_map_is_never_overwritten(tmp_path, capsys):
    (tmp_path / "m.toml").write_text(SORTATION)  # a map named like a scenario
    (tmp_path / "kiva.map").write_text(KIVA)
    os.symlink("kiva.map", tmp_path / "kiva.png")  # the map under a picture's name
    m, kiva, picture = (str(tmp_path / name) for name in ("m.toml", "kiva.map", "kiva.png"))
    assert main(["import", m, "-o", m, "--force", "--robot-stations", "free"]) == 2
    assert "m.toml: -o: is " in capsys.readouterr().err
    out = str(tmp_path / "s.toml")
    assert main(["import", kiva, "-o", out, "--picture", picture, "--force"]) == 2
    assert "kiva.png: --picture: is " in capsys.readouterr().err
    assert (tmp_path / "m.toml").read_text() == SORTATION
    assert (tmp_path / "kiva.map").read_text() == KIVA
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kiva.map", "kiva.png", "m.toml"]


def test_a_picture_is_not_replaced_without_force(tmp_path, capsys):
    (tmp_path / "kiva.map").write_text(KIVA)
    picture = tmp_path / "floor.png"
    picture.write_bytes(b"mine")
    scenario = tmp_path / "kiva.toml"
    argv = ["import", str(tmp_path / "kiva.map"), "-o", str(scenario), "--picture", str(picture)]
    assert main(argv) == 2
    assert "floor.png: --picture: exists" in capsys.readouterr().err
    assert picture.read_bytes() == b"mine" and not scenario.exists()
    assert main([*argv, "--force"]) == 0
    assert png_size(picture)[0] > 300 and scenario.is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # nothing aside left
    picture.write_bytes(b"mine")
    assert main(["validate", str(scenario), "--picture", str(picture)]) == 2
    assert picture.read_bytes() == b"mine"
    assert main(["validate", str(scenario), "--picture", str(scenario), "--force"]) == 2
    assert 'generator = "map"' in scenario.read_text()
    assert main(["validate", str(scenario), "--picture", str(picture), "--force"]) == 0
    assert png_size(picture)[0] > 300


def test_a_hash_symbol_keeps_the_first_row(tmp_path, capsys):
    (tmp_path / "hash.map").write_text(KIVA.split("\n", 4)[4].replace("@", "#"))
    argv = ["import", str(tmp_path / "hash.map"), "-o", str(tmp_path / "h.toml")]
    assert main([*argv, "--symbols", "#=blocked"]) == 0
    rows = len(KIVA.splitlines()) - 4
    assert f"bare map, {rows} x " in capsys.readouterr().out


def test_the_robot_station_error_says_what_was_asked(tmp_path, capsys):
    # every free cell is a lane: no free parking, and no robot homes drawn
    (tmp_path / "loop.map").write_text("@@@@@@@@@\n@.......@\n@.@ew@@.@\n@.......@\n@@@@@@@@@\n")
    argv = ["import", str(tmp_path / "loop.map"), "-o", str(tmp_path / "l.toml")]
    assert main([*argv, "--robot-stations", "free", "--symbols", "E=robot,R=robot"]) == 2
    err = capsys.readouterr().err.strip()
    assert "('E', 'R', 'r')" in err and "--symbols X=robot" in err
    assert "--robot-stations free" not in err and 'set robot_stations = "free"' not in err
    assert main([*argv, "--robot-stations", "symbols"]) == 2
    assert "--robot-stations free" in capsys.readouterr().err
    assert not (tmp_path / "l.toml").exists()


def test_a_station_error_names_cells_one_way(tmp_path):
    (tmp_path / "bad.map").write_text("@@@@@@@\n@.....@\n@.@@@.@\n@w...e@\n@@@@@@@\n")
    line = one_error_line(whsumo(tmp_path, "import", "bad.map", "-o", "b.toml"), "bad.map")
    assert "line 4:col 2: this working station can only be reached over line 3:col 2, " in line
    assert " 3:1" not in line  # no 0-based row:col beside the file's line:col


# What `whsumo import` takes from the map and its options; every other key is written with its
# default.
FROM_THE_MAP = {
    "name",
    "description",
    "layout.map",
    "layout.robot_stations",
    "layout.symbols",
    "fleet.robots",
    "tasks.count",
    "tasks.frequency",
    "robot.length_m",
    "robot.width_m",
    "robot.max_speed",
    "robot.accel",
    "robot.decel",
    "sim.max_steps",
}
UNCERTAINTY_MODEL_KEYS = (
    "model",
    "delay_p",
    "delay_duration",
    "delay_min",
    "delay_max",
    "delay_mean",
    "delay_sd",
    "link_model",
    "link_p",
)


def test_an_imported_scenario_holds_every_key_with_its_default(tmp_path):
    (tmp_path / "kiva.map").write_text(KIVA)
    out = tmp_path / "kiva.toml"
    assert main(["import", str(tmp_path / "kiva.map"), "-o", str(out), "--robots", "6"]) == 0
    raw = tomllib.loads(out.read_text())
    assert set(UNCERTAINTY_MODEL_KEYS) <= set(raw["uncertainty"])
    for knob in knobs(Scenario):
        if knob.variant == "grid" or knob.default is None or knob.key.startswith("tasks.file"):
            continue  # another floor's keys; unset rates and the task file are comments
        if knob.key == "tasks.sha256":
            continue  # the task file's digest, a comment with it
        node = raw
        for part in knob.path:
            assert part in node, f"{knob.key} is not written"
            node = node[part]
        if knob.key not in FROM_THE_MAP:
            expected = list(knob.default) if isinstance(knob.default, tuple) else knob.default
            assert node == expected, knob.key
    assert "# fm = " in out.read_text() and "# fc = " in out.read_text()
    report = import_map(tmp_path / "kiva.map", robots=6, scenario_path=out)
    assert load_scenario(out) == report.scenario
    assert raw["fleet"]["robots"] == 6 and raw["layout"]["map"] == "kiva.map"


@pytest.mark.parametrize("odd", ['say "hi"', "back\\slash", "new\nline", "tab\tend'"])
def test_any_map_name_round_trips(tmp_path, odd):
    folder = tmp_path / f"floors {odd}"
    folder.mkdir()
    map_file = folder / f"{odd}.map"
    map_file.write_text(KIVA)
    out = tmp_path / "odd.toml"
    assert main(["import", str(map_file), "-o", str(out), "--robots", "6"]) == 0
    scenario = load_scenario(out)
    assert scenario.layout.map == str(map_file.resolve())
    assert scenario.description == f"imported from {odd}.map"
    report = import_map(map_file, robots=6, scenario_path=out, name=odd)
    out.write_text(report.scenario_toml, encoding="utf-8")
    assert load_scenario(out).name == odd
    assert load_scenario(out) == report.scenario
