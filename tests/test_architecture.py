"""The architecture as facts: layer contract, SUMO only in sim/, no cycles, lint and types clean.

The contracts live in pyproject.toml (`[tool.importlinter]`); this runs them, and ruff, on the
repository the tests run from, so a change that breaks the layer order fails here and in CI.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def _tool(name: str) -> Path:
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{name} is not installed next to {sys.executable}: pip install '.[test]'")
    return path


def test_import_contracts_are_kept():
    done = subprocess.run(
        [str(_tool("lint-imports")), "--no-cache"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    kept = [line for line in done.stdout.splitlines() if line.endswith(" KEPT")]
    assert len(kept) == 4, done.stdout


@pytest.mark.slow
def test_mypy_finds_no_type_error_in_the_package():
    done = subprocess.run(
        [str(_tool("mypy")), "--no-incremental"],  # the files and settings: pyproject.toml
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-5000:] + done.stderr[-2000:]
    assert "Success: no issues found" in done.stdout, done.stdout[-3000:]


def test_the_code_is_ruff_formatted():
    done = subprocess.run(
        [str(_tool("ruff")), "format", "--check", "whsumo", "tests", "tools", "docs"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:]


def test_ruff_finds_nothing():
    done = subprocess.run(
        [str(_tool("ruff")), "check", "whsumo", "tests", "tools"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:]
