"""The paper's planner on a two-way grid floor, in the lock-step world: tile sectors with many
crossings between neighbours, stations on road cells (a robot served there stands in the road),
robot stations on home cells. Every task is finished, no planner error, no deadlock."""

from __future__ import annotations

from pathlib import Path

import pytest

from whsumo.api import Summary, run
from whsumo.config import Scenario, load_scenario, parse_scenario, shipped_scenario
from whsumo.layout import TwoWayLayout, build_layout, validate_layout
from whsumo.plan.controller import HierarchicalController
from whsumo.plan.floor_index import FloorIndex

# 11 x 20: pods in two rows of blocks, pick faces (t) in one-cell passages through them,
# homes (r) along the top and bottom aisles, working stations (w, E) on the right and bottom.
FLOOR = """\
@@@@@@@@@@@@@@@@@@@@
@rrrr........rrrr..@
@..................@
@.@@t@@t@@.@@t@@t@.w
@.@@t@@t@@.@@t@@t@.@
@..................w
@.@@t@@t@@.@@t@@t@.@
@.@@t@@t@@.@@t@@t@.w
@..................@
@rrrr....EE...rrrr.@
@@@@@@@@@@@@@@@@@@@@
"""


def scenario(tmp_path: Path, robots: int, tasks: int, level: int) -> Scenario:
    path = tmp_path / "floor.map"
    path.write_text(FLOOR, encoding="utf-8")
    raw = {
        "name": "two-way",
        "seed": 3,
        "layout": {"generator": "map", "map": str(path), "floor": "two-way"},
        "fleet": {"robots": robots},
        "tasks": {"count": tasks, "frequency": 0.5},
        "robot": {"length_m": 0.8, "width_m": 0.6, "max_speed": 1.0, "accel": 1.0, "decel": 1.5},
        "uncertainty": {"level": level},
        "sim": {"max_steps": 3000},
        "planner": {"deadlock_steps": 200},
    }
    return parse_scenario(raw, source="<test>")


def test_the_floor_has_many_crossings_per_sector_pair(tmp_path: Path) -> None:
    layout = build_layout(scenario(tmp_path, 4, 4, 0))
    assert isinstance(layout, TwoWayLayout)
    floor = FloorIndex(layout)
    assert max(len(c) for c in floor.crossings.values()) > 1
    for (a, b), pairs in floor.crossings.items():
        assert (b, a) in floor.crossings
        for exit_cell, entry in pairs:
            assert floor.sector_of[exit_cell] == a and floor.sector_of[entry] == b
            assert floor.entry_of_exit[(exit_cell, b)] == entry
            assert exit_cell in floor.exits_of_entry[entry]
    assert not floor.junction_cells  # branch cells are road cells: robots may wait there


def clean(summary: Summary, tasks: int) -> None:
    assert summary.outcome == "finished", summary.deadlock_detail
    assert summary.tasks_finished == summary.tasks_published == tasks
    assert summary.planner_errors == 0 and summary.deadlocks == 0


@pytest.mark.slow
@pytest.mark.parametrize(("robots", "tasks"), [(4, 12), (16, 60)])
def test_level_0(tmp_path: Path, robots: int, tasks: int) -> None:
    s = scenario(tmp_path, robots, tasks, 0)
    validate_layout(build_layout(s), s)
    summary = run(s, engine="discrete").summary
    clean(summary, tasks)
    assert summary.safety_stops == 0


@pytest.mark.slow
def test_level_1(tmp_path: Path) -> None:
    clean(run(scenario(tmp_path, 16, 60, 1), engine="discrete").summary, 60)


def test_detours_only_where_sectors_meet_at_several_crossings(tmp_path: Path) -> None:
    two_way = scenario(tmp_path, 4, 4, 0)
    lab = load_scenario(shipped_scenario("lab"))
    assert HierarchicalController(two_way, build_layout(two_way)).routing.detours
    assert not HierarchicalController(lab, build_layout(lab)).routing.detours
