"""Scenario keys of map floors (`[layout] generator = "map"`) and task files: defaults, paths
relative to the scenario file, round trips through `with_overrides`, and bad values."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from whsumo.config import (
    DEFAULT_SYMBOLS,
    MapLayoutConfig,
    TaskSpec,
    load_scenario,
    parse_scenario,
    read_task_file,
    to_dict,
)
from whsumo.errors import InputError


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_and_relative_map_path(tmp_path: Path) -> None:
    write(tmp_path / "floors" / "x.map", "@@@\n")
    scenario = load_scenario(
        write(tmp_path / "s.toml", '[layout]\ngenerator = "map"\nmap = "floors/x.map"\n')
    )
    layout = scenario.layout
    assert isinstance(layout, MapLayoutConfig)
    assert Path(layout.map) == (tmp_path / "floors" / "x.map").resolve()
    assert (layout.cell_m, layout.lanes_per_cell, layout.open_pitch, layout.robot_stations) == (
        1.0,
        1,
        3,
        "symbols",
    )
    assert layout.symbols == DEFAULT_SYMBOLS


def test_symbols_extend_the_defaults_and_round_trip(tmp_path: Path) -> None:
    raw = {
        "layout": {
            "generator": "map",
            "map": "x.map",
            "lanes_per_cell": 2,
            "robot_stations": "free",
            "symbols": {"S": "travel", "$": "working"},
        }
    }
    scenario = parse_scenario(raw)
    assert scenario.layout.symbols["S"] == "travel"
    assert scenario.layout.symbols["$"] == "working"
    assert scenario.layout.symbols["@"] == "blocked"
    again = scenario.with_overrides(fleet={"robots": 3})
    assert again.layout == scenario.layout
    assert to_dict(again)["layout"]["symbols"]["$"] == "working"


@pytest.mark.parametrize(
    ("layout", "key", "reason"),
    [
        ({"generator": "map"}, "layout.map", "is required"),
        ({"generator": "file", "map": "x"}, "layout.generator", "known: grid, map"),
        ({"generator": "map", "map": "x", "lanes_per_cell": 3}, "layout.lanes_per_cell", "<= 2"),
        ({"generator": "map", "map": "x", "open_pitch": 1}, "layout.open_pitch", ">= 2"),
        (
            {"generator": "map", "map": "x", "robot_stations": "all"},
            "layout.robot_stations",
            "must be",
        ),
        (
            {"generator": "map", "map": "x", "symbols": {"ab": "travel"}},
            "layout.symbols.ab",
            "one printable",
        ),
        (
            {"generator": "map", "map": "x", "symbols": {"x": "pod"}},
            "layout.symbols.x",
            "must be one of",
        ),
        ({"generator": "map", "map": "x", "face_cells": 4}, "layout.face_cells", "unknown key"),
    ],
)
def test_bad_map_layout(layout: dict, key: str, reason: str) -> None:
    with pytest.raises(InputError) as info:
        parse_scenario({"layout": layout}, source="s.toml")
    assert info.value.key == key
    assert reason in info.value.reason


def test_task_file(tmp_path: Path) -> None:
    write(
        tmp_path / "orders.csv", "publish,pickup,working\n2, d8 ,w4\n# a comment\n\n3,04:7,12:0\n"
    )
    scenario = load_scenario(write(tmp_path / "s.toml", '[tasks]\nfile = "orders.csv"\n'))
    assert scenario.tasks.fixed == (TaskSpec(2, "d8", "w4"), TaskSpec(3, "4:7", "12:0"))
    assert scenario.tasks.count == 2
    assert scenario.with_overrides(seed=5).tasks == scenario.tasks


@pytest.mark.parametrize(
    ("text", "key", "reason"),
    [
        ("publish,pickup,working\n1,a\n", "line 2", "expected 3 fields"),
        ("x,a,b\n", "line 1:col 1", "publish must be a whole number"),
        ("1,,b\n", "line 1:col 2", "empty station"),
        ("²,a,b\n", "line 1:col 1", "publish must be a whole number"),
        ("1,a,b\n٣,a,b\n", "line 2:col 1", "publish must be a whole number"),
        ("9" * 5000 + ",a,b\n", "line 1:col 1", "publish must be a whole number"),
        ("publish,pickup,working\n", "", "holds no tasks"),
    ],
)
def test_bad_task_file(tmp_path: Path, text: str, key: str, reason: str) -> None:
    path = write(tmp_path / "t.csv", text)
    with pytest.raises(InputError) as info:
        read_task_file(path)
    assert (info.value.source, info.value.key) == (str(path), key)
    assert reason in info.value.reason


def test_task_file_and_fixed_list_exclude_each_other(tmp_path: Path) -> None:
    write(tmp_path / "t.csv", "1,a,b\n")
    with pytest.raises(InputError, match="either in a file or as a fixed list"):
        load_scenario(
            write(
                tmp_path / "s.toml",
                '[tasks]\nfile = "t.csv"\nfixed = [{ publish = 1, pickup = "a", working = "b" }]\n',
            )
        )


def test_a_task_file_is_a_regular_file_of_ascii_positions(tmp_path: Path) -> None:
    fifo = tmp_path / "t.csv"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="a FIFO"):
        read_task_file(fifo)
    if Path("/dev/zero").exists():
        with pytest.raises(InputError, match="a character device") as info:
            load_scenario(write(tmp_path / "s.toml", '[tasks]\nfile = "/dev/zero"\n'))
        assert info.value.source == "/dev/zero"
    # only ASCII row:col is a map position; "٣:٤" stays a (so far unknown) station name
    tasks = read_task_file(write(tmp_path / "u.csv", "1,٣:٤,07:1\n"))
    assert tasks == (TaskSpec(1, "٣:٤", "7:1"),)
