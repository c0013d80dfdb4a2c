"""What a run and a sweep show while they work: on a terminal a bar that says what it is doing
before the first step; elsewhere (piped, a log) plain lines on stderr, never on stdout."""

from __future__ import annotations

import io
import re

from rich.console import Console

from whsumo.cli import main
from whsumo.cli.progress import RunLines, round_steps, run_progress

COUNTS = {"finished": 0, "total": 12, "waiting": 1, "lost": 0}


def test_a_run_not_on_a_terminal_prints_a_line_every_n_steps(tmp_path, capsys):
    argv = ["run", "lab", "--engine", "discrete", "--out", str(tmp_path / "r")]
    assert main([*argv, "--progress-every", "20"]) == 0
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert [line.split(" (")[0] for line in lines[:2]] == [
        "lab: building and checking the floor: done",
        "lab: setting up the controller: done",
    ]
    told = [int(m.group(1)) for m in re.finditer(r"^lab: step (\d+): ", err, re.M)]
    steps = int(re.search(r"over (\d+) steps", out).group(1))
    assert told == [1, *range(20, steps + 1, 20), *([steps] if steps % 20 else [])]
    assert lines[-1].startswith(f"lab: step {steps}: 12/12 tasks finished")
    assert "step" not in out.splitlines()[0] and "building" not in out  # stdout: results only


def test_the_line_interval_is_chosen_from_the_first_seconds_of_stepping():
    stream = io.StringIO()
    now = [0.0]
    display = RunLines("paper", stream, clock=lambda: now[0])
    display.stage("building and checking the floor")
    now[0] = 2.0
    display.stage("first control step")
    for step in range(1, 1201):
        now[0] += 0.05  # 20 steps/s: a line about every 20 s is every 500 steps (25 s)
        display.step(step, COUNTS)
    display.close()
    lines = stream.getvalue().splitlines()
    assert lines[0] == "paper: building and checking the floor: done (2.0 s)"
    assert lines[1].startswith("paper: step 1: ")
    assert [line.split(" (")[0] for line in lines if "a line every" in line] == [
        "paper: a line every 500 steps"
    ]
    text = stream.getvalue()
    told = [int(m.group(1)) for m in re.finditer(r"^paper: step (\d+):", text, re.M)]
    assert told == [1, 500, 1000, 1200]


def test_round_steps():
    assert [round_steps(n) for n in (0.3, 1, 2.9, 4, 80, 400, 1200, 40_000)] == [
        1,
        1,
        2,
        5,
        100,
        500,
        1000,
        50_000,
    ]


class ClosedPipe(io.StringIO):
    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")


def test_a_reader_that_leaves_ends_the_lines_not_the_run():
    display = RunLines("lab", ClosedPipe(), every=1)
    display.stage("building and checking the floor")
    display.stage("setting up the controller")
    for step in range(1, 5):
        display.step(step, COUNTS)
    display.close()
    assert display.stream is None


def test_the_bar_says_what_the_run_is_doing_before_its_first_step():
    buffer = io.StringIO()
    display = run_progress("lab", console=Console(file=buffer, force_terminal=True, width=160))
    display.stage("exporting the SUMO network")
    display.bar.refresh()
    assert "exporting the SUMO network..." in buffer.getvalue()
    display.step(1, COUNTS)
    display.close()
    assert re.findall(r"step (\d+) waiting", buffer.getvalue())[-1] == "1"


def test_a_sweep_not_on_a_terminal_prints_a_line_per_run(tiny, tmp_path, capsys):
    argv = ["sweep", str(tiny), "--experiments", "B", "--levels", "0,1", "--trials", "1"]
    assert main([*argv, "--workers", "1", "--out", str(tmp_path / "s")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert [line.split(" (")[0] for line in err] == [
        "sweep: 2 runs, 0 complete already",
        "sweep: 1/2 runs done, last B-f5-l0-t1-heat",
        "sweep: 2/2 runs done, last B-f5-l1-t1-heat",
    ]


def test_a_stage_that_fails_prints_no_line_before_the_error(tmp_path, capsys):
    argv = ["run", "lab", "--engine", "discrete", "--robots", "50", "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    assert capsys.readouterr().err.splitlines() == [
        "whsumo: error: lab (shipped): C1: 50 robots (fleet.robots) but only 12 robot stations"
    ]
