"""The independent collision monitor through whole SUMO runs: what it catches and the junction
rule that keeps it at 0.

On the lab floor without rolling planning, two robots once entered one junction on connections
SUMO's foe matrix calls compatible (a turn round and a left turn through the same cell) and
drove into each other, centres 0.14 m apart, while SUMO counted no collision. With the grant
taken from SUMO's foe matrix alone, as it was, the monitor must count that crash and the run
must be unsafe; with the body rule of `whsumo.plan.junction_geometry` there is none.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from whsumo.cli import main
from whsumo.engine import sumo_world
from whsumo.plan.junction_geometry import JunctionBodies

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

LAB_NO_ROLLING = ["run", "lab", "--engine", "sumo", "--no-rolling", "--seed", "1", "--quiet"]


def _sumo_foes_only(table, length_m):
    """The grant as it was: no body foes, no stop-line clearances."""
    n = len(table.connections)
    return JunctionBodies(np.zeros((n, n), dtype=bool), tuple({} for _ in range(n)))


def test_robots_driven_into_each_other_are_counted_where_sumo_counts_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(sumo_world, "_bodies", _sumo_foes_only)
    assert main([*LAB_NO_ROLLING, "--out", str(tmp_path)]) == 1  # unsafe
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "unsafe" and not summary["safe"]
    assert summary["collisions"] >= 1 and summary["sumo_collisions"] == 0
    time, a, b, gap = summary["sumo"]["contacts_first"][0]
    assert a != b and gap < 0.8 and 0 < time <= summary["steps"]


def test_the_body_rule_keeps_the_same_run_free_of_contacts(tmp_path):
    assert main([*LAB_NO_ROLLING, "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert (summary["collisions"], summary["sumo_collisions"]) == (0, 0)
    assert summary["sumo"]["contacts_first"] == []
