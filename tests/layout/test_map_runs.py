"""Map floors run: each test floor is validated and run in both engines until every task is
finished, with no conflict, collision, teleport or deadlock."""

from __future__ import annotations

from pathlib import Path

import pytest
from maphelp import (
    DIRECTED,
    KIVA,
    SORTATION,
    THROUGH,
    map_scenario,
    run_floor,
    write_map,
)

from whsumo.api import Summary
from whsumo.layout import build_layout, validate_layout
from whsumo.layout.mapgen import floor_map

FLOORS = {
    "kiva": (KIVA, 1, {}),
    "kiva-two-lanes": (KIVA, 2, {}),
    "sortation": (SORTATION, 1, {"robot_stations": "free"}),
    "directed": (DIRECTED, 1, {}),
    "through": (THROUGH, 1, {}),
}


def scenario_for(tmp_path: Path, name: str, small_grid=None):
    if name == "generated":
        text, lanes, layout = floor_map(build_layout(small_grid)), 1, {}
    else:
        text, lanes, layout = FLOORS[name]
    return map_scenario(
        write_map(tmp_path, text, f"{name}.map"), robots=4, lanes_per_cell=lanes, tasks=10, **layout
    )


def assert_clean(summary: Summary) -> None:
    assert summary.outcome == "finished", summary.deadlock_detail
    assert summary.tasks_finished == summary.tasks_published == 10
    assert summary.planner_errors == 0 and summary.deadlocks == 0
    assert summary.collisions in (0, None) and summary.teleports in (0, None)


@pytest.mark.parametrize("name", [*FLOORS, "generated"])
def test_discrete(tmp_path: Path, name: str, small_grid) -> None:
    scenario = scenario_for(tmp_path, name, small_grid)
    validate_layout(build_layout(scenario), scenario)
    assert_clean(run_floor(scenario, "discrete"))


@pytest.mark.sumo
@pytest.mark.parametrize("name", [*FLOORS, "generated"])
def test_sumo(tmp_path: Path, name: str, small_grid) -> None:
    assert_clean(run_floor(scenario_for(tmp_path, name, small_grid), "sumo"))


@pytest.fixture(scope="module")
def small_grid():
    from whsumo.config import parse_scenario

    return parse_scenario(
        {
            "layout": {
                "floor_m": [10.0, 7.0],
                "cell_m": 0.5,
                "face_cells": 4,
                "robot": {"blocks": 2, "block_size": 4},
                "task": {"blocks": 4, "block_size": 4},
                "working": {"blocks": 2, "block_size": 2},
            }
        }
    )
