"""Helpers of the SUMO export tests (imported by name: tests/ is not a package)."""

from __future__ import annotations

import subprocess
from pathlib import Path

from whsumo.config import Scenario, parse_scenario
from whsumo.net import sumo_binary

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def robot_for(cell_m: float) -> dict[str, float]:
    """A robot body and drive scaled to a cell: 0.8 cell long, one cell per second."""
    return {
        "length_m": 0.8 * cell_m,
        "width_m": 0.6 * cell_m,
        "max_speed": cell_m,
        "accel": cell_m,
        "decel": 1.5 * cell_m,
    }


def small_grid(**layout) -> Scenario:
    """A small grid floor (4 x 3 pods of 4-cell faces at 0.5 m) with a few robots."""
    raw = {
        "name": "small",
        "seed": 7,
        "layout": {
            "floor_m": [10.0, 7.0],
            "cell_m": 0.5,
            "face_cells": 4,
            "robot": {"blocks": 2, "block_size": 4},
            "task": {"blocks": 4, "block_size": 4},
            "working": {"blocks": 2, "block_size": 2},
            **layout,
        },
        "fleet": {"robots": 5},
        "robot": robot_for(layout.get("cell_m", 0.5)),
        "tasks": {"count": 3},
        "sim": {"max_steps": 50},
    }
    return parse_scenario(raw, source="<small>")


def run_sumo(sumocfg: Path, *extra: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run the packaged sumo binary on `sumocfg`; returns the finished process (not checked)."""
    return subprocess.run(
        [str(sumo_binary("sumo")), "-c", str(sumocfg), *extra],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
