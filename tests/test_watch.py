"""Watching a run afterwards, in the real tools: replay through SUMO (headless, checked, and in
sumo-gui under Xvfb), the browser viewer on a real run, and view pages for a sweep."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from whsumo.api import replay, run
from whsumo.cli import main
from whsumo.cli.watch import replay_bar
from whsumo.config import load_scenario
from whsumo.metrics.trajectory import load_trajectory
from whsumo.sim import COMMANDS_FILE, SumoSim, read_commands

sys.path.insert(0, str(Path(__file__).resolve().parent / "metrics"))
from browserhelp import (  # noqa: E402
    close_to,
    expected_codes,
    find_chromium,
    hex_rgb,
    isolated,
    open_chromium,
    pixel,
    screenshot,
    wait_ready,
)

pytestmark = pytest.mark.sumo
ROBOT_COLOUR = np.array([200, 30, 120])  # the export's robot colour in sumo-gui


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory) -> Path:
    """The lab in SUMO, with its run folder (trajectory, commands, export)."""
    folder = tmp_path_factory.mktemp("watch") / "lab"
    run(load_scenario("lab"), engine="sumo", out_dir=folder)
    return folder


def test_headless_replay_of_the_lab_ends_where_the_run_did(lab_run, capsys):
    assert main(["replay", str(lab_run)]) == 0
    out = capsys.readouterr().out
    assert "every robot ended where the run left it (7/7)" in out


def test_headless_replay_of_a_paper_run_ends_where_the_run_did(tmp_path):
    scenario = load_scenario("paper").with_overrides(tasks={"count": 300})
    summary = run(scenario, engine="sumo", out_dir=tmp_path / "p").summary
    assert summary.outcome == "finished"
    result = replay(tmp_path / "p")
    assert (result.robots, result.same, result.steps) == (1008, 1008, summary.steps)


def test_a_replay_that_ends_elsewhere_says_so(lab_run, tmp_path, capsys):
    copy = tmp_path / "lab"
    shutil.copytree(lab_run, copy)
    check = copy / "sumo" / "replay.json"
    data = json.loads(check.read_text())
    data["pos"][0] += 0.5  # as if the run had left robot 0 half a metre further on
    check.write_text(json.dumps(data))
    assert main(["replay", str(copy)]) == 1
    assert "1 of 7 robots ended ELSEWHERE" in capsys.readouterr().out


def _one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("whsumo: error: "), lines
    return lines[0]


@pytest.mark.parametrize(
    "damage, says",
    [
        (
            lambda d: (d / "sumo" / "replay.json").write_text('{"steps": 3'),
            "replay.json: is damaged",
        ),
        (lambda d: (d / "sumo" / "commands.jsonl.gz").write_bytes(b"not gzip"), "cannot be read"),
    ],
    ids=["replay-check", "command-log"],
)
def test_a_damaged_replay_input_is_bad_input_naming_the_file(
    lab_run, tmp_path, capsys, damage, says
):
    copy = tmp_path / "lab"
    shutil.copytree(lab_run, copy)
    damage(copy)
    assert main(["replay", str(copy)]) == 2
    assert says in _one_error_line(capsys)


def test_replay_from_the_step_after_the_last_is_refused(lab_run, capsys, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":404")  # checked before sumo-gui would start
    steps = json.loads((lab_run / "summary.json").read_text())["steps"]
    assert main(["replay", str(lab_run), "--gui", "--from", str(steps)]) == 2
    assert f"0 to {steps - 1}" in _one_error_line(capsys)


@pytest.mark.parametrize(
    "options, says",
    [
        (["--from", "5"], "--from: is for watching in sumo-gui (--gui)"),
        (["--gui", "--speed", "1e-300"], "--speed: must be at least 0.01"),
        (["--gui", "--speed", "nan"], "--speed: must be at least 0.01"),
        (
            ["--gui", "--from", "5", "--snapshot", "/nonexistent/x.png"],
            "--snapshot: /nonexistent is not a folder",
        ),
        (["--gui", "--snapshot", "x.jpg"], "--snapshot: must be a .png file"),
        (
            ["--gui", "--snapshot", "x.png", "--snapshot-size", "100x100"],
            "--snapshot-size: must be 200x150 to 8000x8000 pixels",
        ),
        (["--gui", "--snapshot-size", "800x600"], "--snapshot-size: is the size of"),
    ],
)
def test_bad_replay_options_are_one_line_each(lab_run, capsys, monkeypatch, options, says):
    monkeypatch.setenv("DISPLAY", ":404")  # every check comes before sumo-gui would start
    assert main(["replay", str(lab_run), *options]) == 2
    assert says in _one_error_line(capsys)


@pytest.mark.parametrize("robots", [6, 8])
def test_a_replay_check_for_another_fleet_is_bad_input(lab_run, tmp_path, capsys, robots):
    copy = tmp_path / "lab"
    shutil.copytree(lab_run, copy)
    check = copy / "sumo" / "replay.json"
    data = json.loads(check.read_text())
    data["lanes"] = (data["lanes"] * 2)[:robots]
    data["pos"] = (data["pos"] * 2)[:robots]
    check.write_text(json.dumps(data))
    assert main(["replay", str(copy)]) == 2
    assert f"it lists {robots} robots, the run has 7" in _one_error_line(capsys)


def test_a_headless_replay_shows_its_progress(lab_run):
    calls = []
    result = replay(lab_run, progress=lambda step, steps: calls.append((step, steps)))
    assert result.identical
    assert calls == [(s, result.steps) for s in range(1, result.steps + 1)]
    console = Console(file=io.StringIO(), force_terminal=True, width=100)
    update, close = replay_bar(False, console)
    update(3, 107)
    close()
    assert "3/107" in console.file.getvalue()
    assert replay_bar(True, console)[0] is None  # --quiet


def test_viewing_a_damaged_trajectory_is_bad_input_and_writes_no_page(lab_run, tmp_path, capsys):
    copy = tmp_path / "lab"
    shutil.copytree(lab_run, copy)
    (copy / "view.html").unlink(missing_ok=True)
    (copy / "trajectory.npz").write_bytes(b"PK\x03\x04 truncated")
    assert main(["view", str(copy)]) == 2
    assert "trajectory.npz: cannot be read" in _one_error_line(capsys)
    assert not (copy / "view.html").exists()


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed")
def test_sumo_gui_replays_the_lab_and_draws_the_robots_where_the_run_had_them(lab_run, tmp_path):
    data = load_trajectory(lab_run / "trajectory.npz")
    unit = float(data["xy_unit_m"])
    xy = np.stack([data["x_cm"], data["y_cm"]], axis=2) * unit  # (frames, robots, 2)
    moved = np.hypot(*np.moveaxis(xy[1:] - xy[:-1], 2, 0))  # (frames - 1, robots)
    # The picture is taken after the first SUMO step of control step step + 1: robots that
    # stand still from frame `step` to the next are exactly where both frames put them. Look
    # where some robots drive and at least three stand.
    step = next(
        s
        for s in range(len(moved) - 1, 0, -1)
        if (moved[s] < 0.01).sum() >= 3 and (moved[s] > 0.05).any()
    )
    picture = tmp_path / "replay.png"
    done = subprocess.run(
        [
            "xvfb-run",
            "-a",
            "-s",
            "-screen 0 1280x900x24",
            sys.executable,
            "-m",
            "whsumo.cli",
            "replay",
            str(lab_run),
            "--gui",
            "--from",
            str(step),
            "--speed",
            "1000",
            "--snapshot",
            str(picture),
            "--snapshot-size",
            "1200x800",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    # the replay stops at the picture, and traci's connection retries are not shown
    assert done.stdout.strip() == f"replay: step {step} of {lab_run} in sumo-gui saved to {picture}"
    from PIL import Image

    assert Image.open(picture).size == (1200, 800)
    image = np.asarray(Image.open(picture).convert("RGB")).astype(int)
    here = xy[step]
    still = np.flatnonzero(moved[step] < 0.01)
    robot_pixels = np.all(np.abs(image - ROBOT_COLOUR) <= 12, axis=2)
    ys, xs = np.nonzero(np.all(np.abs(image - np.array([0, 120, 255])) <= 20, axis=2))
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()  # the sector outlines' box
    width_m, height_m = (float(v) for v in data["floor_m"])
    for robot in still:
        x_m, y_m = here[robot]
        x = int(round(x0 + x_m * (x1 - x0) / width_m))
        y = int(round(y1 - y_m * (y1 - y0) / height_m))
        window = robot_pixels[y - 2 : y + 3, x - 2 : x + 3]
        assert window.any(), (int(robot), x_m, y_m)


found = find_chromium()


@pytest.mark.browser
def test_the_viewer_draws_a_real_runs_robots_where_its_trajectory_puts_them(lab_run, tmp_path):
    if isinstance(found, str):
        pytest.skip(found)
    assert main(["view", str(lab_run)]) == 0
    data = load_trajectory(lab_run / "trajectory.npz")
    session = open_chromium(*found, profile=tmp_path / "profile")
    try:
        session.get((lab_run / "view.html").as_uri())
        wait_ready(session)
        palette = [
            hex_rgb(c) for c in session.execute_script("return window.whsumoViewer.colours;")
        ]
        checked = 0
        for step in (0, 30, 60):
            state = session.execute_script(f"return window.whsumoViewer.seek({step});")
            view = session.execute_script("return window.whsumoViewer.transform();")
            image = screenshot(session)
            frame = state["frame"]
            codes = expected_codes(data, frame)
            unit = float(data["xy_unit_m"])
            for robot in range(len(codes)):
                if not isolated(data, frame, robot, float(data["cell_m"])):
                    continue
                x_m = data["x_cm"][frame, robot] * unit
                y_m = data["y_cm"][frame, robot] * unit
                x = view["ox"] + x_m * view["scale"]
                y = view["oy"] + (view["floorH"] - y_m) * view["scale"]
                assert close_to(pixel(image, view["dpr"], x, y), palette[codes[robot]])
                checked += 1
        errors = [e for e in session.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
    finally:
        session.quit()
    assert checked >= 10


def test_a_sweep_that_keeps_trajectories_gets_a_viewer_per_run_and_links_them(tmp_path):
    out = tmp_path / "sw"
    sweep = ["sweep", "lab", "--experiments", "B", "--levels", "0,1", "--trials", "1"]
    sweep += ["--engine", "discrete", "--workers", "1", "--quiet", "--out", str(out)]
    assert main(sweep) == 0  # first without trajectories
    assert not list(out.glob("runs/*/trajectory.npz"))
    tasks = {p.parent.name: p.read_bytes() for p in out.glob("runs/*/tasks.csv")}
    code = main([*sweep, "--keep", "trajectories"])  # the complete runs run again, watchable
    assert code == 0
    pages = sorted(out.glob("runs/*/view.html"))
    assert len(pages) == 2 and all((p.parent / "trajectory.npz").is_file() for p in pages)
    assert main(["report", str(out)]) == 0
    html = (out / "report.html").read_text()
    assert all(f"runs/{p.parent.name}/view.html" in html for p in pages)
    assert {p.parent.name: p.read_bytes() for p in out.glob("runs/*/tasks.csv")} == tasks
    assert main(["view", str(out)]) == 0  # pages for a whole sweep folder, again


def test_a_replay_reads_the_fleet_as_the_run_did_and_ends_where_it_did(lab_run):
    """SUMO's getters are not always free of effects on what it does next (a 10,080-robot run
    replayed without the reads ended elsewhere), so `whsumo replay` reads the fleet before the
    first step and after every step, as the run did."""
    expected = json.loads((lab_run / "sumo" / "replay.json").read_text())
    with SumoSim(lab_run / "sumo") as sim:
        reads = []
        read = sim.read_states
        sim.read_states = lambda: reads.append(sim.control_steps) or read()
        sim.replay(read_commands(lab_run / "sumo" / COMMANDS_FILE), expected["steps"], reads=True)
        final = read()
    assert reads == list(range(expected["steps"] + 1))
    assert [final.lane_id(r) for r in range(len(final.lane))] == expected["lanes"]
    assert np.allclose(final.pos, expected["pos"], atol=1e-3)
