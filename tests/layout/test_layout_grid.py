"""The grid generator: station counts and names of the shipped floors, scaling, and a property
test over the generator's parameter space (every floor it accepts meets all five criteria)."""

from __future__ import annotations

from collections import defaultdict

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from whsumo.config import STATION_KINDS, Scenario, parse_scenario
from whsumo.errors import InputError
from whsumo.layout import CRITERIA, CellKind, Layout, build_layout, validate_layout
from whsumo.layout.criteria import check_all


def blocks_of(layout: Layout, kind: str) -> dict[str, list]:
    blocks: dict[str, list] = defaultdict(list)
    for station in layout.stations_of_kind(kind):
        blocks[station.area].append(station)
    return blocks


def assert_counts(scenario: Scenario, layout: Layout) -> None:
    for kind in STATION_KINDS:
        spec = getattr(scenario.layout, kind)
        stations = layout.stations_of_kind(kind)
        assert len(stations) == spec.blocks * spec.block_size, kind
        assert [s.index for s in stations] == list(range(len(stations)))
        blocks = blocks_of(layout, kind)
        assert len(blocks) == spec.blocks, kind
        assert {len(b) for b in blocks.values()} == {spec.block_size}, kind


def assert_bays(layout: Layout) -> None:
    """Stations are dead-end bays, one per cell, entered from and left to one lane cell."""
    cells = [s.cell for s in layout.stations]
    assert len(set(cells)) == len(cells)
    assert len(layout.station_by_name) == len(layout.stations)
    for s in layout.stations:
        assert layout.kind[s.cell] == CellKind.BAY
        assert layout.kind[s.access] == CellKind.LANE
        assert list(layout.graph.in_edges(s.cell)) == [(s.access, s.cell)]
        assert list(layout.graph.out_edges(s.cell)) == [(s.cell, s.access)]
    assert int((layout.kind == CellKind.BAY).sum()) == len(layout.stations)


def test_paper_counts(paper) -> None:
    scenario, layout = paper
    assert len(layout.stations_of_kind("robot")) == 1008
    assert len(layout.stations_of_kind("task")) == 3528
    assert len(layout.stations_of_kind("working")) == 432
    assert layout.floor_m == (160.0, 100.0)
    assert layout.cell_m == 1.0
    assert_counts(scenario, layout)
    assert [c.name for c in validate_layout(layout, scenario)] == list(CRITERIA)


def test_paper_bays(paper) -> None:
    assert_bays(paper[1])


def test_paper_blocks_sit_on_one_face_each(paper) -> None:
    # Without split_blocks a block is a contiguous run of bays along one street face.
    layout = paper[1]
    for kind in STATION_KINDS:
        for area, stations in blocks_of(layout, kind).items():
            ys = {int(layout.y[s.cell]) for s in stations}
            xs = sorted(int(layout.x[s.cell]) for s in stations)
            assert len(ys) == 1, area
            assert xs == list(range(xs[0], xs[0] + len(xs))), area
            assert len({s.access for s in stations}) == len(stations)


def test_paper_working_stations_are_near_the_walls(paper) -> None:
    layout = paper[1]
    mid = layout.width_cells / 2
    working = [abs(int(layout.x[s.cell]) - mid) for s in layout.stations_of_kind("working")]
    task = [abs(int(layout.x[s.cell]) - mid) for s in layout.stations_of_kind("task")]
    assert min(working) > sum(task) / len(task)


@pytest.mark.slow
def test_paper_x4_counts(paper_x4) -> None:
    scenario, layout = paper_x4
    assert layout.floor_m == (320.0, 200.0)
    assert len(layout.stations_of_kind("robot")) == 4032
    assert len(layout.stations_of_kind("task")) == 4 * 3528
    assert len(layout.stations_of_kind("working")) == 4 * 432
    assert scenario.fleet.robots == 4032
    assert_counts(scenario, layout)
    assert all(c.ok for c in validate_layout(layout, scenario))


@pytest.mark.slow
def test_paper_x4_bays(paper_x4) -> None:
    assert_bays(paper_x4[1])


def test_lab_counts_and_names(lab) -> None:
    scenario, layout = lab
    assert layout.floor_m == (5.4, 4.2)
    assert layout.cell_m == 0.3
    assert_counts(scenario, layout)
    assert_bays(layout)
    names = {kind: sorted(s.name for s in layout.stations_of_kind(kind)) for kind in STATION_KINDS}
    assert names["robot"] == sorted(f"p{i}" for i in range(1, 13))
    assert names["task"] == sorted(f"{a}{i}" for a in "abcd" for i in range(1, 9))
    assert names["working"] == sorted(f"w{a}.{i}" for a in range(1, 5) for i in range(1, 5))
    for area in "abcd":
        assert [s.name for s in layout.area_stations(area)] == [f"{area}{i}" for i in range(1, 9)]
    assert all(c.ok for c in validate_layout(layout, scenario))


def test_lab_start_and_task_stations_exist(lab) -> None:
    scenario, layout = lab
    starts = [layout.station_by_name[name] for name in scenario.fleet.start]
    assert [s.name for s in starts] == ["p7", "p11", "p4", "p12", "p6", "p5", "p9"]
    assert {s.kind for s in starts} == {"robot"}
    for task in scenario.tasks.fixed:
        assert layout.station_by_name[task.pickup].kind == "task"
        assert len(layout.area_stations(task.working)) == 4


def test_default_names_when_no_areas() -> None:
    scenario = parse_scenario(
        {
            "name": "n",
            "layout": {
                "floor_m": [20.0, 12.0],
                "face_cells": 4,
                "robot": {"blocks": 2, "block_size": 2},
                "task": {"blocks": 1, "block_size": 3},
                "working": {"blocks": 1, "block_size": 1},
            },
            "fleet": {"robots": 1},
        }
    )
    layout = build_layout(scenario)
    assert sorted(s.name for s in layout.stations) == [
        "R1.1",
        "R1.2",
        "R2.1",
        "R2.2",
        "T1.1",
        "T1.2",
        "T1.3",
        "W1.1",
    ]


def test_too_many_blocks_names_layout() -> None:
    scenario = parse_scenario(
        {
            "name": "n",
            "layout": {
                "floor_m": [20.0, 12.0],
                "face_cells": 4,
                "robot": {"blocks": 2, "block_size": 2},
                "task": {"blocks": 20, "block_size": 3},
                "working": {"blocks": 1, "block_size": 1},
            },
            "fleet": {"robots": 1},
        },
        source="f.toml",
    )
    with pytest.raises(InputError) as info:
        build_layout(scenario)
    assert info.value.key == "layout"
    assert "need 23 street faces" in info.value.reason


# --- property test over the generator's parameter space -----------------------------------------


@st.composite
def grid_scenarios(draw) -> dict:
    layout = {
        "floor_m": [draw(st.floats(6.0, 40.0)), draw(st.floats(6.0, 40.0))],
        "cell_m": draw(st.sampled_from([0.3, 0.5, 1.0])),
        "face_cells": draw(st.integers(2, 12)),
        "split_blocks": draw(st.booleans()),
    }
    for kind in STATION_KINDS:
        layout[kind] = {"blocks": draw(st.integers(1, 4)), "block_size": draw(st.integers(1, 12))}
    robot_stations = layout["robot"]["blocks"] * layout["robot"]["block_size"]
    return {
        "name": "prop",
        "layout": layout,
        "fleet": {"robots": draw(st.integers(1, robot_stations))},
    }


# No example database: tests write nothing outside tmp_path.
@pytest.mark.slow
@settings(
    max_examples=30, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(grid_scenarios())
def test_generated_floors_meet_every_criterion(raw: dict) -> None:
    try:
        scenario = parse_scenario(raw, source="prop.toml")
        layout = build_layout(scenario)
    except InputError as exc:
        # Only the layout's own sizes can make a floor impossible.
        assert exc.source == "prop.toml"
        assert exc.key.startswith("layout")
        assert "\n" not in str(exc)
        return
    checks = check_all(layout, scenario.fleet.robots)
    assert [c.name for c in checks] == list(CRITERIA)
    assert [c.reason for c in checks if not c.ok] == []
    assert_counts(scenario, layout)
    assert_bays(layout)
    assert layout.floor_m[0] <= raw["layout"]["floor_m"][0] + 1e-6
    assert layout.floor_m[1] <= raw["layout"]["floor_m"][1] + 1e-6
