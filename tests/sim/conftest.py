"""Shared fixtures of the SUMO co-simulation tests: small 1 m-cell exports, made once."""

from __future__ import annotations

import pytest
from simhelp import export_grid


@pytest.fixture(scope="session")
def strip(tmp_path_factory):
    """(scenario, layout, export dir) of a 30 m x 14 m floor with 12 m lanes and 6 robots."""
    return export_grid(tmp_path_factory.mktemp("strip") / "out", name="strip")


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """(scenario, layout, export dir) of a 20 m x 14 m floor with 4 m lanes and 5 robots."""
    return export_grid(
        tmp_path_factory.mktemp("tiny") / "out",
        name="tiny",
        face_cells=4,
        floor_m=(20.0, 14.0),
        robots=5,
    )


@pytest.fixture(scope="session")
def strip_net(strip):
    import sumolib

    return sumolib.net.readNet(str(strip[2] / "strip.net.xml"), withInternal=True)


@pytest.fixture(scope="session")
def tiny_net(tiny):
    import sumolib

    return sumolib.net.readNet(str(tiny[2] / "tiny.net.xml"), withInternal=True)
