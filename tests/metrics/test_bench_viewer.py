"""tools/bench_viewer.py on a real run folder given by a relative path (it failed: a relative
path has no file URI for the browser)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from browserhelp import find_chromium

from whsumo.cli import main

REPO = Path(__file__).resolve().parents[2]
found = find_chromium()


@pytest.mark.browser
def test_bench_viewer_takes_a_relative_run_folder(tmp_path):
    if isinstance(found, str):
        pytest.skip(found)
    argv = ["run", "lab", "--engine", "discrete", "--quiet", "--out", str(tmp_path / "run")]
    assert main(argv) == 0
    done = bench_viewer(tmp_path, "--run", "run")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("run: 7 robots x ")
    assert "frames/s" in done.stdout  # the page loaded and played in the browser


def test_bench_viewer_on_a_folder_without_a_run_is_one_line(tmp_path):
    done = bench_viewer(tmp_path, "--run", "nothing")
    assert done.returncode == 2
    assert done.stderr == "bench_viewer: error: nothing: no trajectory.npz (not a run folder?)\n"


def bench_viewer(cwd, *args: str) -> subprocess.CompletedProcess:
    """`tools/bench_viewer.py ARGS` in its own process, run from `cwd`."""
    return subprocess.run(
        [sys.executable, str(REPO / "tools" / "bench_viewer.py"), *args],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
