"""The scenario's knobs rendered for people and tools, all from the declarations in
`whsumo.config`: the JSON Schema editors validate scenario files with (`whsumo schema`), the key
table of docs/scenario-keys.md (`whsumo schema --markdown`), and commented scenario TOML with
every key written out (what `whsumo import` writes). TOML values go through one writer,
tomli-w, so any name or path (quotes, backslashes, newlines) is escaped and reads back as it was.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import tomli_w

from whsumo.config import Scenario, scenario_type
from whsumo.knobs import Knob, knobs, tables

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
COMMENT_COLUMN = 25


def json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (TOML read as JSON-shaped data)."""
    schema = scenario_type().json_schema()
    # A station-block table may give only some keys: the rest come from its kind's defaults (the
    # property's "default"), so neither key is required on its own.
    schema["$defs"]["BlockSpec"].pop("required", None)
    _without_null(schema)
    return {
        "$schema": SCHEMA_DIALECT,
        "title": "whsumo scenario",
        "description": "A whsumo scenario file (TOML). Unknown keys are errors; every key has "
        "a default. Generated from whsumo's declarations by `whsumo schema`.",
        **{k: v for k, v in schema.items() if k not in ("title", "description")},
    }


def _without_null(node: Any) -> None:
    """TOML has no null: an optional key (`X | None`, unset when left out) is just an X."""
    if isinstance(node, list):
        for item in node:
            _without_null(item)
    if not isinstance(node, dict):
        return
    members = node.get("anyOf", [])
    if {"type": "null"} in members and len(members) == 2:
        del node["anyOf"]
        node.update(next(m for m in members if m != {"type": "null"}))
        if node.get("default", 0) is None:
            del node["default"]
    if isinstance(node.get("default"), dict):  # a table's default: its unset keys left out
        node["default"] = {k: v for k, v in node["default"].items() if v is not None}
    for value in node.values():
        _without_null(value)


def toml_value(value: Any) -> str:
    """One TOML value, on one line: scalars by tomli-w (escaped), lists and inline tables
    built from them."""
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    return tomli_w.dumps({"v": value})[len("v = ") : -1]


def toml_key(key: str) -> str:
    """A key as TOML writes it: bare when it can be, else quoted and escaped."""
    return tomli_w.dumps({key: 0})[: -len(" = 0\n")]


def _comment(text: str) -> str:
    """`text` fit for a TOML comment: one line, no control characters, whatever it held."""
    return " ".join("".join(ch if ch.isprintable() else " " for ch in text).split())


def _line(head: str, comment: str) -> str:
    comment = _comment(comment)
    return f"{head:<{COMMENT_COLUMN}} # {comment}" if comment else head


def _comment_of(knob: Knob) -> str:
    return f"{knob.description} ({knob.unit})" if knob.unit else knob.description


def _variant_knobs(data: dict[str, Any]) -> list[Knob]:
    """The knobs of a scenario's data: only the layout variant its generator names."""
    variant = data.get("layout", {}).get("generator", "grid")
    return [k for k in knobs(Scenario) if k.variant in ("", variant)]


def _grouped(items: Iterable[Knob]) -> dict[tuple[str, tuple[str, ...]], list[Knob]]:
    """Knobs by (layout variant, table), tables in the order they first appear (parents
    first)."""
    out: dict[tuple[str, tuple[str, ...]], list[Knob]] = {}
    for knob in items:
        out.setdefault((knob.variant, knob.path[:-1]), []).append(knob)
    return out


def _lookup(data: dict[str, Any], path: tuple[str, ...]) -> tuple[bool, Any]:
    node: Any = data
    for part in path:
        if not isinstance(node, dict) or part not in node:
            return False, None
        node = node[part]
    return True, node


def scenario_toml(
    data: dict[str, Any], header: Iterable[str] = (), notes: dict[str, str] | None = None
) -> str:
    """`data` (scenario-shaped, as `whsumo.config.to_dict` gives it) as a commented scenario
    file: every declared key in declaration order with its meaning and unit as a comment; a key
    missing from `data` (an unset rate, the task file) is written commented out. `header` lines
    open the file (as comments); `notes` replace the comment of a dotted key, or of one entry of
    a table of strings (e.g. "layout.symbols.@")."""
    notes = notes or {}
    variant = data.get("layout", {}).get("generator", "grid")
    described = {path: text for (v, path), text in tables(Scenario).items() if v in ("", variant)}
    lines = [f"# {_comment(h)}" for h in header]
    subtables: list[tuple[tuple[str, ...], Knob, dict[str, Any]]] = []
    for (_, table), members in _grouped(_variant_knobs(data)).items():
        if table:
            dotted = ".".join(table)
            lines += ["", _line(f"[{dotted}]", notes.get(dotted, described.get(table, "")))]
        for knob in members:
            present, value = _lookup(data, knob.path)
            comment = notes.get(knob.key, _comment_of(knob))
            if isinstance(knob.default, dict):  # a table of its own, after this table's keys
                subtables.append((knob.path, knob, value if present else {}))
            elif present:
                lines.append(_line(f"{toml_key(knob.name)} = {toml_value(value)}", comment))
            else:
                lines.append(_line(f"# {toml_key(knob.name)} = <{knob.type_text()}>", comment))
        for path, knob, entries in subtables:
            lines += ["", _line(f"[{'.'.join(path)}]", notes.get(knob.key, _comment_of(knob)))]
            for key, value in entries.items():
                head = f"{toml_key(key)} = {toml_value(value)}"
                lines.append(_line(head, notes.get(f"{knob.key}.{key}", "")))
        subtables.clear()
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    return _comment(text).replace("|", "\\|")


def key_table() -> str:
    """docs/scenario-keys.md: every key, by table, with type, default, range, unit, flag and
    meaning."""
    lines = [
        "# Scenario keys",
        "",
        "Every key a scenario file (TOML) may hold, generated from the declarations in",
        "`whsumo/config.py` by `whsumo schema --markdown -o docs/scenario-keys.md` (a test fails",
        "when this page and the declarations differ). A key left out takes its default; an",
        "unknown key is an error. The same declarations give the JSON Schema for editors",
        "(`whsumo schema -o scenario.schema.json`), the `whsumo run` flags (column *flag*) and",
        "the scenario `whsumo import` writes. Rules between keys (a block fits a street face,",
        "`sim.step_length_s` divides `sim.control_step_s`, ...) are checked on load too.",
    ]
    described = tables(Scenario)
    for (variant, table), members in _grouped(knobs(Scenario)).items():
        title = f"`[{'.'.join(table)}]`" if table else "Top level"
        if variant and len(table) == 1:
            title += f' (generator = "{variant}")'
        lines += ["", f"## {title}", ""]
        text = described.get((variant, table), "")
        if text:
            lines += [text[0].upper() + text[1:] + ".", ""]
        lines += [
            "| key | type | default | range | unit | flag | meaning |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for knob in members:
            default = "unset" if knob.default is None else f"`{toml_value(knob.default)}`"
            cells = (
                f"`{knob.name}`",
                knob.type_text(),
                default,
                knob.range_text(),
                knob.unit,
                f"`{knob.option}`" if knob.option else "",
                knob.description,
            )
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"
