"""Shared test fixtures: a tiny warehouse (30 m x 18 m, 8 robots, 15 tasks) as a scenario file."""

from __future__ import annotations

from pathlib import Path

import pytest
from sumoguard import (
    pytest_configure,
    pytest_fixture_setup,
    pytest_runtest_call,
    pytest_runtest_setup,
)
from tomlhelp import TINY_TOML

__all__ = [  # the hooks of sumoguard
    "pytest_configure",
    "pytest_fixture_setup",
    "pytest_runtest_call",
    "pytest_runtest_setup",
]


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    """The tiny scenario written under this test's tmp_path."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_TOML)
    return path


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory) -> Path:
    """The tiny scenario written once per test module."""
    path = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    path.write_text(TINY_TOML)
    return path


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A test that starts SUMO or a browser takes seconds: it is `slow` too, out of the fast
    lane (`pytest -m "not slow"`)."""
    for item in items:
        if item.get_closest_marker("sumo") or item.get_closest_marker("browser"):
            item.add_marker(pytest.mark.slow)
