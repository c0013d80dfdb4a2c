"""A TOML writer for tests (tomllib only reads): scenario-shaped data to a scenario file; and
the tiny scenario the fixtures use."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

# A tiny warehouse (30 m x 18 m, 8 robots, 15 tasks); conftest.py writes it for the fixtures.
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


def _value(v: Any) -> str:
    """One TOML value."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def toml_text(data: dict[str, Any]) -> str:
    """Just enough of a TOML writer for scenario-shaped data (tables, scalars, lists)."""

    lines: list[str] = []

    def table(prefix: str, tbl: dict[str, Any]) -> None:
        scalars = {k: v for k, v in tbl.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {_value(v)}" for k, v in scalars.items())
        for k, v in tbl.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    return "\n".join(lines) + "\n"


def write_scenario(path: Path, data: dict[str, Any]) -> Path:
    """`data` (e.g. `whsumo.config.to_dict(scenario)`) written as a scenario file at `path`."""
    path.write_text(toml_text(data), encoding="utf-8")
    return path
