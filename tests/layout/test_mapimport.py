"""`import_map`: the commented scenario it writes loads back to the same scenario, its report
counts what the floor holds, and bad maps or symbols are one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from maphelp import KIVA, SORTATION, write_map

from whsumo.config import load_scenario
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.layout.mapimport import import_map, symbols_option


def test_import_kiva_style_map(tmp_path: Path) -> None:
    (tmp_path / "floors").mkdir()
    path = write_map(tmp_path / "floors", KIVA)
    report = import_map(path, scenario_path=tmp_path / "kiva.toml")
    assert report.map_format == "kiva"
    assert report.stations == {
        "robot": KIVA.count("r"),
        "task": KIVA.count("e"),
        "working": KIVA.count("w"),
    }
    assert report.scenario.fleet.robots == 36  # the Kiva header's agents
    assert all(c.ok for c in report.criteria)
    assert report.lanes == len(report.layout.links) and report.dropped == ()
    text = report.summary()
    assert "stations: 36 robot, 48 task, 18 working; robots: 36" in text and "ok   C2" in text
    (tmp_path / "kiva.toml").write_text(report.scenario_toml, encoding="utf-8")
    assert 'map = "floors/floor.map"' in report.scenario_toml
    loaded = load_scenario(tmp_path / "kiva.toml")
    assert loaded == report.scenario
    assert build_layout(loaded).n_cells == report.cells


def test_import_open_floor_parks_robots_in_free_cells(tmp_path: Path) -> None:
    report = import_map(write_map(tmp_path, SORTATION), robots=6)
    assert report.scenario.layout.robot_stations == "free"
    assert report.scenario.fleet.robots == 6
    assert any("no robot homes" in note for note in report.notes)
    assert report.stations["robot"] >= 6


def test_import_with_symbols_and_two_lanes(tmp_path: Path) -> None:
    report = import_map(
        write_map(tmp_path, KIVA), symbols={"e": "working", "w": "task"}, lanes_per_cell=2, robots=4
    )
    assert report.stations["working"] == KIVA.count("e")
    assert tomllib.loads(report.scenario_toml)["layout"]["symbols"]["e"] == "working"
    assert report.scenario.layout.lanes_per_cell == 2
    assert report.scenario.robot.length_m == pytest.approx(0.4)


def test_import_too_many_robots_fails_c1_in_the_report(tmp_path: Path) -> None:
    report = import_map(write_map(tmp_path, KIVA), robots=1000)
    assert [c.name for c in report.criteria if not c.ok] == ["C1"]


@pytest.mark.parametrize(
    ("symbols", "text", "source", "key"),
    [
        ({"rr": "robot"}, KIVA, "--symbols", "layout.symbols.rr"),
        ({"r": "pod"}, KIVA, "--symbols", "layout.symbols.r"),
        ({}, KIVA.replace("e", "x", 1), "floor.map", "line 6:col 6"),
    ],
)
def test_import_errors(tmp_path: Path, symbols: dict, text: str, source: str, key: str) -> None:
    with pytest.raises(InputError) as info:
        import_map(write_map(tmp_path, text), symbols=symbols)
    assert Path(info.value.source).name == source and info.value.key == key


def test_symbols_option() -> None:
    assert symbols_option("r=working, x=blocked") == {"r": "working", "x": "blocked"}
    assert symbols_option("") == {}
    with pytest.raises(InputError) as info:
        symbols_option("rx=working")
    assert (info.value.source, info.value.key) == ("--symbols", "rx=working")
