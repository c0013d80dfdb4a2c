"""What a newcomer meets first: `--version`, `--help`, and mistakes on the command line, each
one line naming the option and the reason, exit code 2."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from whsumo._version import __version__
from whsumo.cli import main


def error_line(capsys) -> str:
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "usage:" not in err and "Traceback" not in err
    return lines[0]


def test_version_names_whsumo_and_sumo(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"whsumo {__version__} (SUMO 1.")


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["run", "--robots", "abc"], "whsumo run: error: --robots: invalid int value: 'abc'"),
        (
            ["import", "x.map", "-o", "k.toml", "--lanes-per-cell", "3"],
            "whsumo import: error: --lanes-per-cell: invalid choice: 3 (choose from 1, 2)",
        ),
        (["sweep", "--trials", "many"], "whsumo sweep: error: --trials: invalid int value"),
        (["run", "--nosuch"], "whsumo run: error: unrecognized arguments: --nosuch"),
        (["validate"], "whsumo validate: error: the following arguments are required: scenario"),
        ([], "whsumo: error: the following arguments are required: COMMAND"),
        (["frobnicate"], "whsumo: error: COMMAND: invalid choice: 'frobnicate'"),
    ],
    ids=["type", "choice", "sweep-type", "unknown-option", "missing", "no-command", "bad-command"],
)
def test_command_line_mistakes_are_one_line_and_exit_2(capsys, argv, expected):
    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code == 2
    line = error_line(capsys)
    assert line.startswith(expected)
    assert line.endswith("--help")


def test_unknown_option_is_blamed_on_its_subcommand(capsys):
    with pytest.raises(SystemExit):
        main(["validate", "lab", "--colour", "red"])
    assert error_line(capsys) == (
        "whsumo validate: error: unrecognized arguments: --colour red; see whsumo validate --help"
    )


@pytest.mark.parametrize("command", ["validate", "export", "import", "run", "sweep", "report"])
def test_every_command_has_a_description(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out
    body = out.split("\n\n")[1]  # the paragraph after the usage block
    assert not body.startswith(("positional arguments", "options"))


@pytest.mark.parametrize("command", ["validate", "export", "run", "sweep"])
def test_help_lists_every_shipped_scenario(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "paper, lab, paper10x" in " ".join(capsys.readouterr().out.split())


def test_an_error_on_a_shipped_scenario_names_it_not_its_installed_path(capsys, tmp_path):
    code = main(["run", "lab", "--engine", "discrete", "--robots", "50", "--out", str(tmp_path)])
    assert code == 2
    line = error_line(capsys)
    assert (
        line
        == "whsumo: error: lab (shipped): C1: 50 robots (fleet.robots) but only 12 robot stations"
    )


def test_console_script_mistake_is_one_line(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "whsumo.cli", "run", "--robots", "abc"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stdout == ""
    assert done.stderr.splitlines() == [
        "whsumo run: error: --robots: invalid int value: 'abc'; see whsumo run --help"
    ]


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "lab", "--engine", "discrete", "--planner-workers", "1000000"],
        ["sweep", "lab", "--workers", "1000000"],
        ["sweep", "lab", "--workers", "0"],
    ],
    ids=["planner-workers", "sweep-workers", "no-workers"],
)
def test_process_counts_are_bounded_before_any_work(capsys, tmp_path, argv):
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    line = error_line(capsys)
    option = "--planner-workers" if "--planner-workers" in argv else "--workers"
    most = 4 * (os.cpu_count() or 1)
    assert line.startswith(f"whsumo: error: {option}: must be 1 to {most} (4 per core here), got ")
    assert not (tmp_path / "out").exists()
