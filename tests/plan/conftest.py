"""Shared fixtures of the planner tests: the lab floor, built once per session."""

from __future__ import annotations

import pytest

from whsumo.config import Scenario, load_scenario, shipped_scenario
from whsumo.layout import Layout, build_layout


@pytest.fixture(scope="session")
def lab() -> tuple[Scenario, Layout]:
    scenario = load_scenario(shipped_scenario("lab"))
    return scenario, build_layout(scenario)
