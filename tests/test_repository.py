"""Rules of the repository's history: commit subjects stay under 72 characters.

Checked from b22f7a1 on (the commits before it are as they were written). Outside a git checkout
of this repository (an unpacked sdist, say) there is no history to check, and the test says so.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SINCE = "b22f7a1"
LIMIT = 72  # a subject of LIMIT characters or more fails


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def _history() -> list[tuple[str, str]]:
    """(short hash, subject) of every commit after SINCE, or skip when there is none to read."""
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    top = _git("rev-parse", "--show-toplevel")
    if top.returncode != 0 or Path(top.stdout.strip()).resolve() != ROOT:
        pytest.skip(f"{ROOT} is not a git checkout of whsumo")
    if _git("rev-parse", "--verify", "--quiet", f"{SINCE}^{{commit}}").returncode != 0:
        pytest.skip(f"the history does not reach {SINCE} (a shallow clone?)")
    log = _git("log", "--format=%h%x00%s", f"{SINCE}..HEAD")
    assert log.returncode == 0, log.stderr
    return [tuple(line.split("\0", 1)) for line in log.stdout.splitlines()]


def test_commit_subjects_are_under_72_characters():
    long = [f"{sha} ({len(s)}): {s}" for sha, s in _history() if len(s) >= LIMIT]
    assert not long, "commit subjects of 72 characters or more:\n" + "\n".join(long)
