"""A small sweep with its baseline and a single run on the tiny floor (tests/conftest.py), each
made once per module."""

from __future__ import annotations

from pathlib import Path

import pytest

from whsumo.cli import main


@pytest.fixture(scope="module")
def sweep_dir(tiny_file: Path, tmp_path_factory) -> Path:
    """Experiments A (frequencies 1, 2) and B (levels 0, 1) with 2 trials and the baseline."""
    out = tmp_path_factory.mktemp("sweep")
    code = main(
        [
            "sweep",
            str(tiny_file),
            "--out",
            str(out),
            "--frequencies",
            "1,2",
            "--levels",
            "0,1",
            "--frequency",
            "2",
            "--trials",
            "2",
            "--baseline",
            "--workers",
            "1",
            "--quiet",
        ]
    )
    assert code == 0
    return out


@pytest.fixture(scope="module")
def run_dir(tiny_file: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "tiny-run"
    assert main(["run", str(tiny_file), "--level", "1", "--out", str(out), "--quiet"]) == 0
    return out
