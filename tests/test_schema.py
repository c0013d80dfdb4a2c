"""The renderings of the knobs' declarations: the committed key table is what the declarations
generate, the JSON Schema says every key's type and bounds, and the TOML writer round-trips
every shipped scenario and any string."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from whsumo.cli import main
from whsumo.config import (
    MAX_CELL_M,
    MAX_ROBOTS,
    Scenario,
    load_scenario,
    parse_scenario,
    shipped_scenario,
    to_dict,
)
from whsumo.knobs import knobs
from whsumo.schema import json_schema, key_table, scenario_toml, toml_value

REPO = Path(__file__).resolve().parents[1]


def test_the_committed_key_table_is_what_the_declarations_generate() -> None:
    page = (REPO / "docs" / "scenario-keys.md").read_text(encoding="utf-8")
    assert page == key_table(), "regenerate: whsumo schema --markdown -o docs/scenario-keys.md"


def test_the_key_table_lists_every_knob_with_its_range() -> None:
    table = key_table()
    for knob in knobs(Scenario):
        assert f"| `{knob.name}` |" in table, knob.key
    assert "| `robots` | integer | `1008` | >= 1 and <= 1000000 | robots | `--robots` |" in table


VARIANTS = {"grid": "#/$defs/LayoutConfig", "map": "#/$defs/MapLayoutConfig"}


def _property(schema: dict, path: tuple[str, ...], variant: str) -> dict:
    node = schema
    for part in path:
        refs = [r["$ref"] for r in node.get("oneOf", [])]
        ref = node.get("$ref") or (VARIANTS[variant] if VARIANTS.get(variant) in refs else None)
        if ref:
            node = schema["$defs"][ref.split("/")[-1]]
        node = node["properties"][part]
    return node


def test_the_json_schema_has_every_knob_with_its_bounds() -> None:
    schema = json_schema()
    assert schema["additionalProperties"] is False
    for knob in knobs(Scenario):
        prop = _property(schema, knob.path, knob.variant)
        assert prop.get("description") == knob.description, knob.key
    robots = _property(schema, ("fleet", "robots"), "")
    assert (robots["type"], robots["minimum"], robots["maximum"]) == ("integer", 1, MAX_ROBOTS)
    cell = _property(schema, ("layout", "cell_m"), "grid")
    assert (cell["exclusiveMinimum"], cell["maximum"], cell["x-unit"]) == (0.0, MAX_CELL_M, "m")
    assert "source" not in schema["properties"]  # where a scenario came from is no key


def test_whsumo_schema_writes_the_schema(tmp_path: Path, capsys) -> None:
    out = tmp_path / "scenario.schema.json"
    assert main(["schema", "-o", str(out)]) == 0
    assert json.loads(out.read_text()) == json_schema()
    assert main(["schema", "--markdown"]) == 0
    assert capsys.readouterr().out.endswith(key_table())


@pytest.mark.parametrize("name", ["paper", "lab", "paper10x"])
def test_scenario_toml_round_trips_a_shipped_scenario(name: str) -> None:
    scenario = load_scenario(shipped_scenario(name))
    text = scenario_toml(to_dict(scenario), header=["a header"])
    assert text.startswith("# a header\n")
    assert parse_scenario(tomllib.loads(text)) == scenario


@pytest.mark.parametrize(
    "text",
    ['say "hi"', "back\\slash", "new\nline", "tab\tand\r\nreturn", "\x00\x1f\x7f", "é ✓ 倉庫", ""],
)
def test_any_string_round_trips(text: str) -> None:
    written = f"name = {toml_value(text)}\n"
    assert "\n" not in written[:-1]
    assert tomllib.loads(written)["name"] == text
    raw = {"name": text, "description": text}
    lines = scenario_toml(to_dict(parse_scenario(raw)), header=[f"header {text}"])
    assert parse_scenario(tomllib.loads(lines)).name == text
