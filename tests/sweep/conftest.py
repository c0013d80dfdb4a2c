"""A tiny floor (30 m x 18 m, 8 robots, 15 tasks) as a scenario file under tmp_path."""

from __future__ import annotations

from pathlib import Path

import pytest

TINY_TOML = """\
name = "tiny"
seed = 3
[layout]
floor_m = [30.0, 18.0]
face_cells = 6
[layout.robot]
blocks = 2
block_size = 6
[layout.task]
blocks = 6
block_size = 6
[layout.working]
blocks = 2
block_size = 4
[fleet]
robots = 8
start = "spread"
[tasks]
count = 15
"""


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_TOML)
    return path
