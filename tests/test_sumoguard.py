"""The guard of tests/sumoguard.py: a test that starts SUMO without the `sumo` marker fails."""

from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pytest
import sumoguard

INNER = """
import subprocess
import sys

import pytest

FAKE = {fake!r}


def test_unmarked_starts_netconvert():
    subprocess.run([FAKE, "--version"], check=True)


@pytest.mark.sumo
def test_marked_starts_netconvert():
    subprocess.run([FAKE], check=True)


def test_unmarked_starts_python():
    subprocess.run([sys.executable, "-c", "pass"], check=True)
"""


@pytest.mark.slow
def test_an_unmarked_test_that_starts_a_sumo_program_fails(tmp_path):
    fake = tmp_path / "bin" / "netconvert"  # a stand-in: the guard goes by the program's name
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    (tmp_path / "test_inner.py").write_text(INNER.format(fake=str(fake)))
    tests = str(Path(__file__).parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([tests, os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-p",
            "sumoguard",
            "-p",
            "no:cacheprovider",
            "-q",
            "-rf",
            "test_inner.py",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    assert "1 failed, 2 passed" in done.stdout
    failed = [line for line in done.stdout.splitlines() if line.startswith("FAILED")]
    assert len(failed) == 1 and "test_unmarked_starts_netconvert" in failed[0]
    assert "started SUMO (netconvert) without the sumo marker" in done.stdout


def test_a_client_library_start_is_seen(monkeypatch):
    fake = types.ModuleType("fake_sumo_client")
    fake.start = lambda command: f"started {command}"
    monkeypatch.setitem(sys.modules, "fake_sumo_client", fake)
    sumoguard._watch("fake_sumo_client")
    try:
        assert fake.start("sumo -c x") == "started sumo -c x"  # the call still goes through
        assert sumoguard._started[-1] == "fake_sumo_client.start"
    finally:
        sumoguard._started.clear()  # this test started no SUMO: nothing for the guard to fail
