"""Map files: the three formats read to the same grid, and every malformed file is one
`InputError` naming the file, the line and column, and the reason."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from maphelp import KIVA

from whsumo.cli import main
from whsumo.config import DEFAULT_SYMBOLS
from whsumo.errors import InputError
from whsumo.layout import gridmap
from whsumo.layout.gridmap import parse_map, read_map
from whsumo.layout.mapimport import import_map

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


# RHCR's .grid: 3 rows x 4 columns, one line per cell (id = x*cols + y, x the row). Weights
# are the moves col+1, row-1, col-1, row+1 and wait; the top row is one-way eastbound.
GRID_FILE = """Grid size (x, y)
3,4
id,type,station,x,y,weight_to_NORTH,weight_to_WEST,weight_to_SOUTH,weight_to_EAST,weight_for_WAIT
0,Induct,1000,0,0,1,inf,inf,1,1
1,Travel,None,0,1,1,inf,inf,1,1
2,Travel,None,0,2,1,inf,inf,1,1
3,Travel,None,0,3,inf,inf,inf,1,1
4,Home,None,1,0,inf,1,inf,1,1
5,Obstacle,None,1,1,inf,inf,inf,inf,inf
6,Obstacle,None,1,2,inf,inf,inf,inf,inf
7,Endpoint,None,1,3,inf,1,inf,1,1
8,Eject,10000,2,0,1,1,inf,inf,1
9,Travel,None,2,1,1,inf,1,inf,1
10,Travel,None,2,2,1,inf,1,inf,2.5
11,Eject,10000,2,3,inf,1,1,inf,1
"""


def test_rhcr_grid_reads_cell_types_as_symbols() -> None:
    grid = parse_map(GRID_FILE, "s.grid")
    assert grid.format == "rhcr-grid"
    assert grid.rows == ("t...", "r@@e", "w..w")
    # the moves closed between free cells: westwards along the top row (1:0, 2:1, 3:2)
    assert grid.header == {"height": 3, "width": 4, "one_way_moves": 3, "weighted_moves": 0}
    assert grid.at(2, 3) == "line 15:col 1"  # the cell's own line
    assert grid.where(0, 1) == "0:1 (line 5, col 1)"


def test_rhcr_grid_weights_other_than_one_are_counted() -> None:
    text = GRID_FILE.replace("9,Travel,None,2,1,1,", "9,Travel,None,2,1,3,")
    assert parse_map(text, "s.grid").header["weighted_moves"] == 1


@pytest.mark.parametrize(
    ("change", "key", "reason"),
    [
        (("3,4\n", "3,x\n"), "line 2:col 1", "expected rows,cols after 'Grid size'"),
        (("id,type,", "id,kind,"), "line 3:col 1", "expected the column header"),
        (("5,Obstacle,None,1,1", "6,Obstacle,None,1,1"), "line 9:col 1", "expected cell id 5"),
        (("5,Obstacle,None,1,1", "5,Obstacle,None,1,2"), "line 9:col 17", "is at x,y 1,1"),
        (("5,Obstacle,", "5,Pod,"), "line 9:col 3", "unknown cell type 'Pod'"),
        ((",2.5\n", ",-2\n"), "line 14:col 32", "a weight is a number >= 0 or 'inf'"),
        (("11,Eject,10000,2,3,inf,1,1,inf,1\n", ""), "line 15:col 1", "needs 12 cell lines"),
        (("2,3,inf,1,1,inf,1\n", "2,3,inf,1,1,inf,1\n12,Travel\n"), "line 16:col 1", "more than"),
        (("2,Travel,None,0,2,1,", "2,Travel,None,0,2,"), "line 6:col 1", "10 fields, got 9"),
    ],
)
def test_bad_rhcr_grids(change: tuple[str, str], key: str, reason: str) -> None:
    assert change[0] in GRID_FILE
    with pytest.raises(InputError) as info:
        parse_map(GRID_FILE.replace(*change, 1), "s.grid")
    assert (info.value.source, info.value.key) == ("s.grid", key)
    assert reason in info.value.reason


# One small map per MovingAI domain, drawn with that domain's symbols.
DOMAINS = {
    "warehouse": ("@@@@@@@\n@.....@\n@.@@@.@\n@.....@\n@@@@@@@", 12),
    "sortation": ("@@@@@@@\nE.....E\n@.S.S.@\n@.....@\n@@@@@@@", 17),
    "random": ("@.@..\n..@.@\n.....\n@...@\n..@..", 18),
    "room": ("@@@@@@@\n@..@..@\n@.....@\n@..@..@\n@@@@@@@", 13),
    "maze": ("@@@@@@@\n@.@...@\n@.@.@.@\n@...@.@\n@@@@@@@", 11),
    "game": ("TTTTTTT\nT..S.WT\nO.GG..T\nT.@.SWT\nTTTTTTT", 12),
    "city": ("..@@...\n.......\n@@.@@@.\n.......\n...@@..", 26),
}


@pytest.mark.parametrize("domain", sorted(DOMAINS))
def test_every_movingai_domain_reads(domain: str) -> None:
    rows, free = DOMAINS[domain]
    text = f"type octile\nheight 5\nwidth 7\nmap\n{rows}\n"
    grid = parse_map(text.replace("width 7", f"width {len(rows.split()[0])}"), f"{domain}.map")
    assert grid.format == "movingai"
    assert int(gridmap.passable(grid, DEFAULT_SYMBOLS).sum()) == free


def test_game_swamp_is_drivable_and_water_is_not() -> None:
    grid = parse_map("type octile\nheight 1\nwidth 5\nmap\n.SW.G\n", "game.map")
    assert gridmap.passable(grid, DEFAULT_SYMBOLS).tolist() == [[True, True, False, True, True]]
    travel = {**DEFAULT_SYMBOLS, "S": "travel"}  # the swamp as plain floor: the same cells
    assert gridmap.passable(grid, travel).tolist() == [[True, True, False, True, True]]


def test_a_symbol_no_table_declares_is_refused_in_one_line() -> None:
    grid = parse_map("type octile\nheight 2\nwidth 3\nmap\n..@\n.%%\n", "odd.map")
    with pytest.raises(InputError) as info:
        gridmap.passable(grid, DEFAULT_SYMBOLS)
    assert (info.value.source, info.value.key) == ("odd.map", "line 6:col 2")
    assert info.value.reason.startswith("unknown symbol '%' (2 cells)")


def grid_file(rows: list[str]) -> str:
    """A `.grid` file of the map `rows` (symbols of RHCR_CELL_TYPES), every move open."""
    types = {symbol: kind for kind, symbol in gridmap.RHCR_CELL_TYPES.items()}
    head = "Grid size (x, y)\n{},{}\nid,type,station,x,y,n,w,s,e,wait\n"
    cols = len(rows[0])
    lines = [
        f"{r * cols + c},{types[ch]},None,{r},{c},1,1,1,1,1"
        for r, row in enumerate(rows)
        for c, ch in enumerate(row)
    ]
    return head.format(len(rows), cols) + "\n".join(lines) + "\n"


def test_a_grid_file_imports_as_its_map_does(tmp_path: Path) -> None:
    rows = KIVA.split("\n")[4:-1]
    (tmp_path / "kiva.map").write_text(KIVA, encoding="utf-8")
    (tmp_path / "kiva.grid").write_text(grid_file(rows), encoding="utf-8")
    from_map = import_map(tmp_path / "kiva.map", robots=6)
    from_grid = import_map(tmp_path / "kiva.grid", robots=6)
    assert read_map(tmp_path / "kiva.grid").rows == tuple(rows)
    assert from_grid.cells == from_map.cells > 0
    assert from_grid.layout.kind.tolist() == from_map.layout.kind.tolist()


def test_a_broken_grid_file_is_one_line_through_the_cli(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.grid"
    path.write_text(GRID_FILE.replace("5,Obstacle,", "5,Pod,"), encoding="utf-8")
    out = tmp_path / "bad.toml"
    assert main(["import", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "line 9:col 3: unknown cell type 'Pod'" in err
    assert not out.exists()
