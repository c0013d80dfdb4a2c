"""Shared floors: the shipped scenarios and a 4x paper floor, each built once per session."""

from __future__ import annotations

import pytest

from whsumo.config import Scenario, load_scenario, shipped_scenario
from whsumo.layout import Layout, build_layout


@pytest.fixture(scope="session")
def paper() -> tuple[Scenario, Layout]:
    scenario = load_scenario(shipped_scenario("paper"))
    return scenario, build_layout(scenario)


@pytest.fixture(scope="session")
def lab() -> tuple[Scenario, Layout]:
    scenario = load_scenario(shipped_scenario("lab"))
    return scenario, build_layout(scenario)


@pytest.fixture(scope="session")
def paper_x4(paper: tuple[Scenario, Layout]) -> tuple[Scenario, Layout]:
    """Four times the paper's floor area and blocks: only the counts change, not block sizes."""
    scenario = paper[0].with_overrides(
        layout={
            "floor_m": [320.0, 200.0],
            "robot": {"blocks": 336},
            "task": {"blocks": 1176},
            "working": {"blocks": 216},
        },
        fleet={"robots": 4032},
    )
    return scenario, build_layout(scenario)
