"""The paper floor exports and loads in SUMO; random small floors export to nets SUMO runs."""

from __future__ import annotations

import pytest
from exporthelp import robot_for, run_sumo
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from whsumo.config import parse_scenario
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.net import export_scenario


@pytest.mark.sumo
def test_paper_exports_and_loads(paper_scenario, tmp_path):
    result = export_scenario(paper_scenario, tmp_path / "paper")
    layout = build_layout(paper_scenario)
    assert result.edges == len(layout.links) == 1126
    assert result.junctions == len(layout.junctions) == 300
    assert result.stations == 4968 and result.sectors == 300
    assert result.netconvert_warnings == ()
    done = run_sumo(result.sumocfg, "--end", "2")
    assert done.returncode == 0, done.stderr
    assert "Warning" not in done.stderr and "Error" not in done.stderr, done.stderr


@pytest.mark.sumo
@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    cell_m=st.sampled_from([0.3, 0.5, 1.0]),
    face=st.integers(2, 8),
    columns=st.integers(1, 3),
    rows=st.integers(1, 3),
    robot_blocks=st.integers(1, 2),
    task_blocks=st.integers(1, 3),
    split=st.booleans(),
)
def test_random_small_floors_run_in_sumo(
    tmp_path_factory, cell_m, face, columns, rows, robot_blocks, task_blocks, split
):
    width = (columns * (face + 2) + 2) * cell_m
    height = (rows * 4 + 2) * cell_m
    raw = {
        "name": "random",
        "seed": 3,
        "layout": {
            "floor_m": [width, height],
            "cell_m": cell_m,
            "face_cells": face,
            "split_blocks": split,
            "robot": {"blocks": robot_blocks, "block_size": min(face, 3)},
            "task": {"blocks": task_blocks, "block_size": min(face, 4)},
            "working": {"blocks": 1, "block_size": min(face, 2)},
        },
        "fleet": {"robots": robot_blocks},
        "tasks": {"count": 1},
        "robot": robot_for(cell_m),
        "sim": {"max_steps": 20},
    }
    try:
        scenario = parse_scenario(raw, source="<random>")
        layout = build_layout(scenario)
    except InputError:
        assume(False)
    result = export_scenario(scenario, tmp_path_factory.mktemp("random") / "out", layout=layout)
    assert result.edges == len(layout.links) and result.junctions == len(layout.junctions)
    assert result.netconvert_warnings == ()
    done = run_sumo(result.sumocfg, "--end", "3")
    assert done.returncode == 0, done.stderr
    assert "Warning" not in done.stderr and "Error" not in done.stderr, done.stderr
