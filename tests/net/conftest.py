"""Shared fixtures of the SUMO export tests: scenarios built in memory and exports under tmp."""

from __future__ import annotations

import pytest
from exporthelp import SCENARIOS, small_grid

from whsumo.config import Scenario, load_scenario
from whsumo.layout import build_layout
from whsumo.net import export_scenario


@pytest.fixture(scope="session")
def lab_scenario() -> Scenario:
    return load_scenario(SCENARIOS / "lab.toml")


@pytest.fixture(scope="session")
def paper_scenario() -> Scenario:
    return load_scenario(SCENARIOS / "paper.toml")


@pytest.fixture(scope="session", params=["lab", "small"])
def exported(request, tmp_path_factory, lab_scenario):
    """(scenario, layout, result) of the lab and of the small grid, exported once per session."""
    scenario = lab_scenario if request.param == "lab" else small_grid()
    layout = build_layout(scenario)
    result = export_scenario(scenario, tmp_path_factory.mktemp(request.param) / "out")
    return scenario, layout, result


@pytest.fixture(scope="session")
def exported_net(exported):
    import sumolib

    return sumolib.net.readNet(str(exported[2].net_file), withInternal=True)
