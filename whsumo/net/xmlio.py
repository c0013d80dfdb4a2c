"""Writing SUMO XML with ElementTree: number formatting and indented files with a header comment."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.assets import asset_dir


def num(value: float, digits: int = 4) -> str:
    """A float as SUMO reads it: rounded to `digits` decimals, no trailing zeros, no "-0"."""
    text = f"{round(float(value), digits):.{digits}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def write_xml(root: ET.Element, path: Path, comment: str | None = None) -> None:
    """Write `root` to `path`, indented, UTF-8, with an optional leading comment."""
    ET.indent(root, space="    ")
    body = ET.tostring(root, encoding="unicode")
    head = '<?xml version="1.0" encoding="UTF-8"?>\n'
    if comment:
        head += f"<!-- {comment} -->\n"
    path.write_text(head + body + "\n", encoding="utf-8")


def template(name: str) -> ET.Element:
    """The root element of shipped SUMO asset `name` from sumo_net/ (a fresh, mutable copy)."""
    return ET.parse(asset_dir("sumo_net") / name).getroot()
