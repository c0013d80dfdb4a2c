"""Map files: the three formats read to the same grid, and every malformed file is one
`InputError` naming the file, the line and column, and the reason."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from whsumo.errors import InputError
from whsumo.layout import gridmap
from whsumo.layout.gridmap import parse_map, read_map

GRID = ["@@@@", "@..@", "@e.@", "@@@@"]


def test_movingai() -> None:
    grid = parse_map("type octile\nheight 4\nwidth 4\nmap\n" + "\n".join(GRID) + "\n", "m.map")
    assert grid.format == "movingai"
    assert grid.rows == tuple(GRID)
    assert (grid.height, grid.width, grid.first_line) == (4, 4, 5)
    assert grid.where(2, 1) == "2:1 (line 7, col 2)"


def test_kiva_style_header() -> None:
    grid = parse_map("4,4\n1\n2\n5000\n" + "\n".join(GRID) + "\n", "k.map")
    assert grid.format == "kiva"
    assert grid.rows == tuple(GRID)
    assert grid.header == {"height": 4, "width": 4, "endpoints": 1, "agents": 2, "maxtime": 5000}


def test_bare_grid_with_comments_and_crlf() -> None:
    grid = parse_map("# drawn by hand\r\n" + "\r\n".join(GRID) + "\r\n\r\n", "b.map")
    assert grid.format == "bare"
    assert grid.rows == tuple(GRID)
    assert grid.first_line == 2
    assert grid.symbols() == {"@": 12, ".": 3, "e": 1}


@pytest.mark.parametrize(
    ("text", "key", "reason"),
    [
        ("", "", "empty map file"),
        (
            "type octile\nheight 4\nwidth 4\nmap\n@@@@\n@..\n@..@\n@@@@\n",
            "line 6:col 4",
            "ragged row: 3 characters, the first grid row has 4",
        ),
        (
            "type octile\nheight 5\nwidth 4\nmap\n" + "\n".join(GRID),
            "line 2:col 1",
            "the header says 5 rows, the grid has 4",
        ),
        (
            "type octile\nheight 4\nwidth 3\nmap\n" + "\n".join(GRID),
            "line 3:col 1",
            "the header says 3 columns, the grid has 4",
        ),
        ("type octile\nheight x\nwidth 4\nmap\n", "line 2:col 8", "height must be a positive"),
        ("type octile\nheight 4\nwidth 4\n" + "\n".join(GRID), "line 4:col 1", "expected 'type'"),
        ("type octile\nheight 4\nwidth 4\nmap\n", "line 5:col 1", "the map has no grid rows"),
        ("4,4\n1\nmany\n5000\n" + "\n".join(GRID), "line 3:col 1", "count of agents"),
        ("@@@@\n@. @\n@@@@\n", "line 2:col 3", "blank or control character"),
        ("@@@@\n\n@..@\n@@@@\n", "line 2:col 1", "empty line inside the grid"),
        ("type octile\nheight 5000\nwidth 5000\nmap\n", "line 2:col 1", "too large for memory"),
    ],
)
def test_bad_maps(text: str, key: str, reason: str) -> None:
    with pytest.raises(InputError) as info:
        parse_map(text, "bad.map")
    assert info.value.source == "bad.map"
    assert info.value.key == key
    assert reason in info.value.reason
    assert "\n" not in str(info.value)


def test_read_map_file(tmp_path: Path) -> None:
    path = tmp_path / "x.map"
    path.write_text("\n".join(GRID) + "\n", encoding="utf-8")
    assert read_map(path).rows == tuple(GRID)
    with pytest.raises(InputError, match="no such map file"):
        read_map(tmp_path / "missing.map")
    path.write_bytes(b"@@\xff@\n")
    with pytest.raises(InputError, match="not UTF-8"):
        read_map(path)


def test_file_too_large_is_refused_while_reading(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "big.map"
    path.write_text("\n".join(GRID) + "\n", encoding="utf-8")
    monkeypatch.setattr(gridmap, "MAX_FILE_BYTES", 8)
    with pytest.raises(InputError, match="too large for memory"):
        read_map(path)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("type octile\nheight ²\nwidth 4\nmap\n" + "\n".join(GRID), "line 2:col 8"),
        ("type octile\nheight 4\nwidth ٤\nmap\n" + "\n".join(GRID), "line 3:col 7"),
        ("type octile\nheight " + "9" * 5000 + "\nwidth 4\nmap\n", "line 2:col 8"),
        ("4,4\n²\n2\n5000\n" + "\n".join(GRID), "line 2:col 1"),
        ("4,4\n1\n2\n٥\n" + "\n".join(GRID), "line 4:col 1"),
        ("9" * 5000 + ",4\n1\n2\n5\n" + "\n".join(GRID), "line 1:col 1"),
    ],
)
def test_header_numbers_are_ascii_digits(text: str, key: str) -> None:
    with pytest.raises(InputError) as info:  # int() would take "٤" or fail on "²"
        parse_map(text, "bad.map")
    assert (info.value.source, info.value.key) == ("bad.map", key)


def test_hash_rows_are_rows_when_hash_is_a_symbol() -> None:
    text = "####\n#..#\n#e.#\n####\n"
    assert parse_map(text, "b.map", comments=False).rows == tuple(text.split())
    with pytest.raises(InputError, match="the map has no grid rows"):
        parse_map(text, "b.map")  # as comments, every line goes


def test_only_regular_files_are_read_as_maps(tmp_path: Path) -> None:
    fifo = tmp_path / "f.map"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="a FIFO"):
        read_map(fifo)
    with pytest.raises(InputError, match="a folder"):
        read_map(tmp_path)
