"""Scenario files: round trip, overrides, the shipped scenarios' numbers, and every bad input.

Bad files are written under tmp_path from a small valid scenario, changed one key at a time, so
each case proves that exactly that key is named in a one-line error.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest
from tomlhelp import toml_text

from whsumo.config import (
    RUN_KNOBS,
    UNCERTAINTY_LEVELS,
    Scenario,
    apply_overrides,
    load_scenario,
    option_dest,
    parse_scenario,
    shipped_scenario,
    to_dict,
)
from whsumo.errors import CriterionError, InputError
from whsumo.layout import build_layout, validate_layout

REPO = Path(__file__).resolve().parents[1]

# A floor small enough to build in milliseconds: 40 x 40 m, 4 x 9 pods (72 faces of 6 bays).
SMALL: dict[str, Any] = {
    "name": "small",
    "seed": 7,
    "layout": {
        "floor_m": [40.0, 40.0],
        "cell_m": 1.0,
        "face_cells": 6,
        "split_blocks": False,
        "robot": {"blocks": 2, "block_size": 4},
        "task": {"blocks": 4, "block_size": 6},
        "working": {"blocks": 2, "block_size": 3, "areas": ["w1", "w2"]},
    },
    "fleet": {"robots": 5},
    "tasks": {"count": 10, "frequency": 0.5},
}


def with_key(dotted: str, new: Any) -> dict[str, Any]:
    """SMALL with one dotted key set (created if missing)."""
    data = copy.deepcopy(SMALL)
    *parents, last = dotted.split(".")
    node = data
    for part in parents:
        node = node.setdefault(part, {})
    node[last] = new
    return data


def write(tmp_path: Path, data: dict[str, Any] | str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else toml_text(data), encoding="utf-8")
    return path


def load_build_validate(path: Path) -> Scenario:
    """Everything `whsumo validate` does to a file, minus printing."""
    scenario = load_scenario(path)
    validate_layout(build_layout(scenario), scenario)
    return scenario


def test_small_scenario_is_valid(tmp_path: Path) -> None:
    # The bad cases below are only meaningful if the unchanged file passes.
    scenario = load_build_validate(write(tmp_path, SMALL, "small.toml"))
    assert scenario.layout.robot.blocks == 2
    assert scenario.fleet.robots == 5
    assert scenario.source == str(tmp_path / "small.toml")


# (case id, file content, key the message must name, reason fragment)
BAD_FILES = [
    ("malformed", 'name = "x"\n[layout\ncell_m = 1.0\n', "", "malformed TOML"),
    ("malformed-value", "seed = = 3\n", "", "malformed TOML"),
    ("unknown-top", with_key("colour", "red"), "colour", "unknown key"),
    ("unknown-section", with_key("bogus.x", 1), "bogus", "unknown key"),
    (
        "unknown-nested",
        with_key("layout.robot.colour", "red"),
        "layout.robot.colour",
        "unknown key",
    ),
    (
        "unknown-task-key",
        with_key("tasks.fixed", [{"publish": 1, "pickup": "T1.1", "working": "w1", "priority": 2}]),
        "tasks.fixed[0].priority",
        "unknown key",
    ),
    ("type-str-for-int", with_key("fleet.robots", "many"), "fleet.robots", "must be an integer"),
    (
        "type-float-for-int",
        with_key("layout.face_cells", 6.0),
        "layout.face_cells",
        "must be an integer",
    ),
    ("type-str-for-float", with_key("layout.cell_m", "1m"), "layout.cell_m", "must be a number"),
    ("type-table", with_key("fleet", 3), "fleet", "must be a table"),
    ("type-list-item", with_key("tasks.fixed", [3]), "tasks.fixed[0]", "must be a table"),
    ("type-floor", with_key("layout.floor_m", "40x40"), "layout.floor_m", "must be a list"),
    (
        "floor-three",
        with_key("layout.floor_m", [40.0, 40.0, 3.0]),
        "layout.floor_m",
        "[width, height]",
    ),
    ("floor-bool", with_key("layout.floor_m", [True, 40.0]), "layout.floor_m", "[width, height]"),
    ("zero-cell", with_key("layout.cell_m", 0.0), "layout.cell_m", "must be > 0"),
    ("negative-cell", with_key("layout.cell_m", -0.5), "layout.cell_m", "must be > 0"),
    ("inf-cell", with_key("layout.cell_m", math.inf), "layout.cell_m", "got inf"),
    ("nan-frequency", with_key("tasks.frequency", math.nan), "tasks.frequency", "got nan"),
    ("inf-frequency", with_key("tasks.frequency", math.inf), "tasks.frequency", "got inf"),
    ("zero-floor", with_key("layout.floor_m", [0.0, 40.0]), "layout.floor_m", "> 0"),
    ("negative-floor", with_key("layout.floor_m", [40.0, -1.0]), "layout.floor_m", "> 0"),
    ("inf-floor", with_key("layout.floor_m", [math.inf, 40.0]), "layout.floor_m", "finite"),
    ("zero-blocks", with_key("layout.task.blocks", 0), "layout.task.blocks", ">= 1"),
    (
        "negative-block-size",
        with_key("layout.robot.block_size", -3),
        "layout.robot.block_size",
        ">= 1",
    ),
    ("zero-robots", with_key("fleet.robots", 0), "fleet.robots", ">= 1"),
    ("zero-speed", with_key("robot.max_speed", 0.0), "robot.max_speed", "> 0"),
    ("negative-step", with_key("sim.control_step_s", -1.0), "sim.control_step_s", "> 0"),
    ("step-over-control", with_key("sim.step_length_s", 2.0), "sim.step_length_s", "<= 1.0"),
    (
        "output-interval-below-step",
        with_key("sim.output_interval_s", 0.1),
        "sim.output_interval_s",
        ">= 0.25",
    ),
    ("level-range", with_key("uncertainty.level", 6), "uncertainty.level", "<= 5"),
    ("fm-range", with_key("uncertainty.fm", 1.5), "uncertainty.fm", ">= 0.0 and <= 1.0"),
    (
        "unknown-generator",
        with_key("layout.generator", "hex"),
        "layout.generator",
        "unknown generator",
    ),
    (
        "areas-count",
        with_key("layout.working.areas", ["w1"]),
        "layout.working.areas",
        "must list 2",
    ),
    (
        "areas-duplicate",
        with_key("layout.task.areas", ["a", "b", "a", "c"]),
        "layout.task.areas",
        "unique",
    ),
    (
        "block-longer-than-face",
        with_key("layout.task.block_size", 7),
        "layout.task.block_size",
        "do not fit a street face",
    ),
    ("blocks-do-not-fit", with_key("layout.task.blocks", 80), "layout", "do not fit the floor"),
    (
        "floor-holds-no-grid",
        with_key("layout.floor_m", [7.0, 40.0]),
        "layout.floor_m",
        "holds no street grid",
    ),
    (
        "area-name-clash",
        with_key("layout.task.areas", ["R1", "t2", "t3", "t4"]),
        "layout.task.areas",
        "already used",
    ),
    ("start-count", with_key("fleet.start", ["R1.1"]), "fleet.start", "lists 1 stations"),
    (
        "start-unknown",
        with_key("fleet.start", ["R1.1", "R1.2", "R1.3", "R1.4", "zz"]),
        "fleet.start",
        "'zz' is not a robot station",
    ),
    (
        "start-not-robot",
        with_key("fleet.start", ["R1.1", "R1.2", "R1.3", "R1.4", "T1.1"]),
        "fleet.start",
        "'T1.1' is not a robot station",
    ),
    (
        "pickup-unknown",
        with_key("tasks.fixed", [{"publish": 1, "pickup": "nope", "working": "w1"}]),
        "tasks.fixed[0].pickup",
        "not a task station",
    ),
    (
        "working-unknown",
        with_key("tasks.fixed", [{"publish": 1, "pickup": "T1.1", "working": "T1.2"}]),
        "tasks.fixed[0].working",
        "neither a working station nor a working area",
    ),
    (
        "pickup-missing",
        with_key("tasks.fixed", [{"publish": 1, "working": "w1"}]),
        "tasks.fixed[0].pickup",
        "is required",
    ),
    ("more-robots-than-stations", with_key("fleet.robots", 9), "C1", "9 robots (fleet.robots)"),
    # every number is bounded before any work starts
    ("huge-cell", with_key("layout.cell_m", 1e300), "layout.cell_m", "<= 100.0, got 1e+300"),
    ("huge-fleet", with_key("fleet.robots", 10**9), "fleet.robots", "<= 1000000"),
    ("huge-floor", with_key("layout.floor_m", [1e9, 40.0]), "layout.floor_m", "<= 10000"),
    (
        "too-many-cells",  # the floor's cells: refused by the layout's memory limit
        with_key("layout.cell_m", 0.001),
        "layout.floor_m",
        "(1.6e+09 cells) is more than the limit",
    ),
    ("huge-weight", with_key("planner.kh", 1e30), "planner.kh", "<= 1000000.0"),
    ("inf-speed", with_key("robot.max_speed", math.inf), "robot.max_speed", "a finite number"),
    ("source-is-no-key", with_key("source", "elsewhere.toml"), "source", "unknown key"),
    (
        "bernoulli-rate",
        with_key("uncertainty", {"model": "bernoulli", "delay_p": 2.0}),
        "uncertainty.delay_p",
        "<= 1.0",
    ),
]


@pytest.mark.parametrize(
    ("content", "key", "reason"), [c[1:] for c in BAD_FILES], ids=[c[0] for c in BAD_FILES]
)
def test_bad_file_is_one_line_naming_file_key_reason(
    tmp_path: Path, content: Any, key: str, reason: str
) -> None:
    path = write(tmp_path, content)
    with pytest.raises(InputError) as info:
        load_build_validate(path)
    error = info.value
    message = str(error)
    assert "\n" not in message
    assert error.source == str(path)
    assert message.startswith(f"{path}: ")
    assert error.key == key
    if key:
        assert f": {key}: " in message
    assert reason in error.reason


def test_more_robots_than_stations_is_a_c1_criterion_error(tmp_path: Path) -> None:
    with pytest.raises(CriterionError) as info:
        load_build_validate(write(tmp_path, with_key("fleet.robots", 9)))
    assert info.value.criterion == "C1"
    assert "only 8 robot stations" in info.value.reason


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.toml"
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: no such scenario file"


def test_folder_is_not_a_scenario(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="is a folder, not a scenario file"):
        load_scenario(tmp_path)


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "dotted",
    [
        "layout.cell_m",
        "layout.face_cells",
        "layout.robot.blocks",
        "fleet.robots",
        "seed",
        "tasks.frequency",
        "planner.kh",
        "planner.k",
        "uncertainty.level",
        "uncertainty.fc",
        "robot.accel",
        "sim.max_steps",
    ],
)
def test_booleans_are_not_numbers(tmp_path: Path, dotted: str) -> None:
    path = write(tmp_path, with_key(dotted, True))
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.key == dotted
    assert info.value.reason.endswith("got a boolean")


@pytest.mark.parametrize("dotted", ["layout.split_blocks", "planner.rolling"])
def test_numbers_are_not_booleans(tmp_path: Path, dotted: str) -> None:
    with pytest.raises(InputError) as info:
        load_scenario(write(tmp_path, with_key(dotted, 1)))
    assert info.value.key == dotted
    assert "must be a boolean" in info.value.reason


def test_integer_accepted_where_a_number_is_meant(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, with_key("layout.cell_m", 1)))
    assert scenario.layout.cell_m == 1.0
    assert isinstance(scenario.layout.cell_m, float)


def test_name_defaults_to_file_stem(tmp_path: Path) -> None:
    data = copy.deepcopy(SMALL)
    del data["name"]
    assert load_scenario(write(tmp_path, data, "my_floor.toml")).name == "my_floor"


# --- round trip ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper", "lab"])
def test_round_trip_shipped(name: str) -> None:
    scenario = load_scenario(shipped_scenario(name))
    again = parse_scenario(to_dict(scenario), source="x")
    assert again == scenario
    assert to_dict(again) == to_dict(scenario)


def test_round_trip_through_toml(tmp_path: Path) -> None:
    scenario = load_scenario(shipped_scenario("lab"))
    again = load_scenario(write(tmp_path, to_dict(scenario), "lab.toml"))
    assert again == scenario
    assert again.tasks.fixed == scenario.tasks.fixed


def test_round_trip_keeps_explicit_rates() -> None:
    scenario = parse_scenario({"name": "r", "uncertainty": {"level": 3, "fc": 0.5}})
    raw = to_dict(scenario)
    assert (raw["uncertainty"]["level"], raw["uncertainty"]["fc"]) == (3, 0.5)
    assert "fm" not in raw["uncertainty"]  # from the level: left out, not written as None
    assert parse_scenario(raw) == scenario
    assert scenario.uncertainty.rates == (0.02, 0.5)


def test_uncertainty_levels_follow_the_design() -> None:
    assert UNCERTAINTY_LEVELS[1] == (0.01, 0.3)
    assert UNCERTAINTY_LEVELS[2] == (0.015, 0.25)  # the paper's 0.05 is a misprint
    assert UNCERTAINTY_LEVELS[5] == (0.03, 0.1)
    assert load_scenario(shipped_scenario("paper")).uncertainty.rates == (0.01, 0.3)


# --- overrides ----------------------------------------------------------------------------------


def test_override_makes_a_new_scenario_and_leaves_the_old_one() -> None:
    scenario = load_scenario(shipped_scenario("paper"))
    before = to_dict(scenario)
    changed = scenario.with_overrides(fleet={"robots": 250}, seed=9)
    assert changed is not scenario
    assert changed.fleet.robots == 250 and changed.seed == 9
    assert scenario.fleet.robots == 1008 and scenario.seed == 1
    assert to_dict(scenario) == before
    assert changed.source == scenario.source
    # Everything not overridden is carried over.
    assert changed.layout == scenario.layout and changed.planner == scenario.planner


def test_configs_are_frozen() -> None:
    scenario = load_scenario(shipped_scenario("lab"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.fleet.robots = 3  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.layout.robot.blocks = 3  # type: ignore[misc]


def test_override_of_a_nested_table_keeps_its_other_keys() -> None:
    lab = load_scenario(shipped_scenario("lab"))
    changed = lab.with_overrides(layout={"robot": {"block_size": 10}})
    assert changed.layout.robot.block_size == 10
    assert changed.layout.robot.blocks == 1
    assert changed.layout.robot.areas == ("p",)
    assert changed.layout.task == lab.layout.task
    assert changed.layout.floor_m == lab.layout.floor_m
    assert lab.layout.robot.block_size == 12


def test_bad_override_names_the_override_and_key() -> None:
    scenario = load_scenario(shipped_scenario("lab"))
    with pytest.raises(InputError) as info:
        scenario.with_overrides(layout={"robot": {"colour": "red"}})
    assert str(info.value) == "--override: layout.robot.colour: unknown key"
    with pytest.raises(InputError) as info:
        scenario.with_overrides(fleet={"robots": -2})
    assert info.value.key == "fleet.robots"


def test_override_with_a_non_table_is_an_input_error() -> None:
    scenario = parse_scenario({"name": "x"})
    with pytest.raises(InputError) as info:
        scenario.with_overrides(fleet=5)  # type: ignore[arg-type]
    assert info.value.key == "fleet"
    assert "must be a table" in info.value.reason


# --- the shipped scenarios say what the issue says ----------------------------------------------


def test_paper_scenario_numbers() -> None:
    s = load_scenario(REPO / "scenarios" / "paper.toml")
    assert s.layout.floor_m == (160.0, 100.0) and s.layout.cell_m == 1.0
    assert (s.layout.robot.blocks, s.layout.robot.block_size) == (84, 12)
    assert (s.layout.task.blocks, s.layout.task.block_size) == (294, 12)
    assert (s.layout.working.blocks, s.layout.working.block_size) == (54, 8)
    assert s.fleet.robots == 1008 and s.fleet.start == "spread"
    assert s.tasks.count == 3000 and s.tasks.fixed == ()
    assert (s.planner.k, s.planner.kh, s.planner.kl) == (3, 10.0, 50.0)


def test_lab_scenario_numbers() -> None:
    s = load_scenario(REPO / "scenarios" / "lab.toml")
    assert s.layout.floor_m == (5.4, 4.2) and s.layout.cell_m == 0.3
    assert (s.layout.robot.blocks, s.layout.robot.block_size) == (1, 12)
    assert (s.layout.task.blocks, s.layout.task.block_size, s.layout.task.areas) == (
        4,
        8,
        ("a", "b", "c", "d"),
    )
    assert (s.layout.working.blocks, s.layout.working.block_size) == (4, 4)
    assert s.fleet.robots == 7
    assert s.fleet.start == ("p7", "p11", "p4", "p12", "p6", "p5", "p9")
    # Table I of the paper.
    assert [t.publish for t in s.tasks.fixed] == [2, 2, 2, 2, 2, 8, 8, 14, 14, 20, 20, 26]
    assert [t.pickup for t in s.tasks.fixed] == [
        "d8",
        "a7",
        "c2",
        "a2",
        "d3",
        "b4",
        "d6",
        "b8",
        "a5",
        "a5",
        "b2",
        "a2",
    ]
    assert [t.working for t in s.tasks.fixed] == [
        f"w{n}" for n in (4, 2, 3, 1, 1, 4, 4, 2, 1, 3, 2, 1)
    ]
    assert s.tasks.count == 12


# --- the run options generated from the knobs ---------------------------------------------------


@pytest.mark.parametrize("declared", RUN_KNOBS, ids=lambda k: k.option)
def test_every_run_option_replaces_its_key(declared) -> None:
    scenario = parse_scenario(SMALL, source="small.toml")
    dest = option_dest(declared)
    if declared.kind is bool:
        value, expected = True, not declared.default
    else:
        low = declared.bounds.get("ge", declared.bounds.get("gt", 0))
        expected = value = declared.kind(low + 1) if declared.kind is int else 0.5
        if dest == "step_length":
            expected = value = 0.5
    changed = apply_overrides(scenario, {dest: value})
    node: Any = changed
    for part in declared.path:
        node = getattr(node, part)
    assert node == expected
    assert to_dict(scenario) == to_dict(parse_scenario(SMALL, source="small.toml"))


def test_a_bad_run_option_names_its_flag_and_key() -> None:
    scenario = parse_scenario(SMALL, source="small.toml")
    with pytest.raises(InputError) as info:
        apply_overrides(scenario, {"max_steps": 10**12})
    assert str(info.value) == (
        "--max-steps: sim.max_steps: must be an integer >= 1 and <= 10000000, got 1000000000000"
    )
    with pytest.raises(InputError) as info:
        apply_overrides(scenario, {"fc": math.inf})
    assert str(info.value) == "--fc: uncertainty.fc: must be a finite number, got inf"
