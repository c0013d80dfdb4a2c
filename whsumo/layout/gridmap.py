"""Grid map files: the MovingAI `.map` format, the Kiva-style maps of the lifelong-MAPF literature,
RHCR's `.grid` cell lists and a bare grid, read into a `GridMap` (the rows of characters and
where each came from).

Formats, told apart by their first line:
- MovingAI (and the competition maps): `type octile`, `height H`, `width W`, `map`, then H rows
  of W characters;
- Kiva-style: `rows,cols`, then three count lines (endpoints, agents, max steps), then the rows;
- RHCR `.grid` (its sorting-centre and weighted Kiva maps): `Grid size (x, y)`, then `rows,cols`,
  a column header (`id,type,station,x,y,` five move weights), then one line per cell in row-major
  order (`id = x*cols + y`: x is the row, y the column). A cell's type becomes a symbol of
  `DEFAULT_SYMBOLS`: `Obstacle` `@`, `Travel` `.`, `Endpoint` `e`, `Home` `r`, `Induct` `t` (a
  task station: a parcel is put on the robot there) and `Eject` `w` (a working station: the
  chute where the parcel leaves). The station column (which chute an eject cell feeds) and the
  weights are not kept: RHCR's loader reads weight j as the cost of the move col+1, row-1,
  col-1, row+1, wait (not in the header's order), `inf` closing the move; whsumo's floors make
  their own directions, so the header counts what is dropped: `one_way_moves` (moves between
  two free cells closed one way) and `weighted_moves` (finite weights other than 1);
- bare: the rows alone (a floor drawn by hand); lines starting with `#` before the first row are
  comments, unless `#` is a map symbol.
This module reads characters only; what each symbol means is the scenario's `[layout.symbols]`
(`whsumo.layout.mapfloor`; `passable` applies a symbol table). Map positions are `row:col`,
0-based, row 0 the first grid line (as in MovingAI and RHCR); error messages name the file's own
line and column (1-based; in a `.grid` file the line of the cell). Bad files raise
`InputError(file, "line L:col C", reason)`.

MovingAI's domains read the same way; what their symbols mean is `DEFAULT_SYMBOLS`: `.` and `G`
travel, `@`, `O` and `T` (trees) blocked, `W` (water: passable only from water, so a robot
starting on the ground never reaches it) blocked, `S` a task cell (LoRR's service point). In a
game map `S` is swamp, passable from the ground: on a two-way floor either meaning leaves it
drivable, only the task model differs (its cells are goal cells); declare `S = "travel"` for a
game map to keep them out of the goals. Warehouse, sortation, random, room, maze and street
(city) maps use `@`, `.`, `T`, `E` and `S` only. A symbol no table declares is refused in one
line naming it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from whsumo.errors import InputError
from whsumo.inputs import read_text_file, shown_path, whole_number

# Refuse what memory cannot hold: a whsumo cell costs about a kilobyte in the floor model and
# its graph.
MAX_MAP_CELLS = 4_000_000
MAX_FILE_BYTES = 64 * 1024 * 1024

_KIVA_HEADER = re.compile(r"^\s*([0-9]+)\s*,\s*([0-9]+)\s*$")  # ASCII digits: \d takes others
_MOVINGAI_KEYS = ("type", "height", "width")


@dataclass(frozen=True)
class GridMap:
    """A grid of characters: `rows[r][c]` is the symbol at map position r:c."""

    source: str
    format: str  # "movingai", "kiva" or "bare"
    rows: tuple[str, ...]
    first_line: int  # the file line (1-based) of row 0
    header: dict[str, int] = field(default_factory=dict, compare=False)

    @property
    def height(self) -> int:
        return len(self.rows)

    @property
    def width(self) -> int:
        return len(self.rows[0]) if self.rows else 0

    def symbols(self) -> dict[str, int]:
        """How often each symbol occurs."""
        counts: dict[str, int] = {}
        for row in self.rows:
            for ch in set(row):
                counts[ch] = counts.get(ch, 0) + row.count(ch)
        return counts

    def where(self, row: int, col: int) -> str:
        """Where map position row:col is, for a message: `r:c (line L, col C)`."""
        line, column = self._file_position(row, col)
        return f"{row}:{col} (line {line}, col {column})"

    def at(self, row: int, col: int) -> str:
        """Map position row:col as an error message names it: `line L:col C` of the file."""
        line, column = self._file_position(row, col)
        return f"line {line}:col {column}"

    def _file_position(self, row: int, col: int) -> tuple[int, int]:
        if self.format == "rhcr-grid":  # one line per cell
            return self.first_line + row * self.width + col, 1
        return self.first_line + row, col + 1

    def cells_text(self, cells, limit: int = 8) -> str:
        """Map positions as an error message names them (`at`), at most `limit` of them."""
        cells = list(cells)
        shown = ", ".join(self.at(*p) for p in cells[:limit])
        return shown + (f" and {len(cells) - limit} more" if len(cells) > limit else "")

    def error(self, row: int, col: int, reason: str) -> InputError:
        """An error at map position row:col; `reason` names other cells with `at` too."""
        return InputError(self.source, self.at(row, col), reason)


def read_map(path: str | Path, comments: bool = True) -> GridMap:
    """Read a map file in any of the three formats (see the module docstring); `comments`
    False when `#` is a map symbol, so a bare map's first row is a row, not a comment."""
    text = read_text_file(path, "map file", MAX_FILE_BYTES)
    return parse_map(text, shown_path(path), comments)


def parse_map(text: str, source: str = "<memory>", comments: bool = True) -> GridMap:
    """A `GridMap` from the text of a map file (`source` names it in errors; `comments` as
    for `read_map`)."""
    lines = [line.rstrip("\r") for line in text.split("\n")]
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise InputError(source, "", "empty map file")
    head = lines[first].strip()
    if head.split()[0].lower() in _MOVINGAI_KEYS:
        return _movingai(lines, first, source)
    if (size := _KIVA_HEADER.match(head)) is not None:
        return _kiva(lines, first, source, size)
    if head.lower().startswith("grid size"):
        return _rhcr_grid(lines, first, source)
    return _bare(lines, source, comments)


def _movingai(lines: list[str], first: int, source: str) -> GridMap:
    header: dict[str, int] = {}
    where: dict[str, int] = {}
    i = first
    while i < len(lines):
        words = lines[i].split()
        if not words:
            i += 1
            continue
        key = words[0].lower()
        if key == "map":
            break
        if key not in _MOVINGAI_KEYS or len(words) != 2:
            raise InputError(
                source,
                f"line {i + 1}:col 1",
                f"expected 'type', 'height', "
                f"'width' or 'map' in the MovingAI header, got {lines[i].strip()!r}",
            )
        if key != "type":
            value = whole_number(words[1])
            if value is None or value < 1:
                raise InputError(
                    source,
                    f"line {i + 1}:col {len(words[0]) + 2}",
                    f"{key} must be a positive integer (digits 0-9), got {words[1]!r}",
                )
            header[key] = value
            where[key] = i + 1
        i += 1
    else:
        raise InputError(
            source, f"line {len(lines)}:col 1", "the MovingAI header has no 'map' line"
        )
    for key in ("height", "width"):
        if key not in header:
            raise InputError(source, f"line {i + 1}:col 1", f"the MovingAI header has no {key}")
    _check_size(source, header["height"], header["width"], f"line {where['height']}:col 1")
    grid = _grid(lines, i + 1, source)
    _check_header(grid, header["height"], header["width"], where["height"], where["width"])
    return GridMap(source, "movingai", grid.rows, grid.first_line, header)


def _kiva(lines: list[str], first: int, source: str, size: re.Match[str]) -> GridMap:
    rows, cols = (whole_number(v) for v in size.groups())
    if rows is None or cols is None:  # more digits than any map has
        raise InputError(source, f"line {first + 1}:col 1", "rows,cols too large for memory")
    _check_size(source, rows, cols, f"line {first + 1}:col 1")
    header = {"height": rows, "width": cols}
    i = first + 1
    for name in ("endpoints", "agents", "maxtime"):
        count = whole_number(lines[i]) if i < len(lines) else None
        if count is None:
            got = lines[i].strip() if i < len(lines) else "the end of the file"
            raise InputError(
                source,
                f"line {i + 1}:col 1",
                f"the Kiva header needs a count of {name} here (one whole number, digits "
                f"0-9), got {got!r}",
            )
        header[name] = count
        i += 1
    grid = _grid(lines, i, source)
    _check_header(grid, rows, cols, first + 1, first + 1)
    return GridMap(source, "kiva", grid.rows, grid.first_line, header)


# RHCR's cell types (SortingGraph, KivaGraph) as symbols of DEFAULT_SYMBOLS.
RHCR_CELL_TYPES: dict[str, str] = {
    "Obstacle": "@",
    "Travel": ".",
    "Endpoint": "e",
    "Home": "r",
    "Induct": "t",
    "Eject": "w",
}
# RHCR's weight j is the cost of the move by _RHCR_MOVES[j] (row step, col step); j = 4 waits.
_RHCR_MOVES = ((0, 1), (-1, 0), (0, -1), (1, 0))
_RHCR_COLUMNS = ("id", "type", "station", "x", "y")


def _rhcr_grid(lines: list[str], first: int, source: str) -> GridMap:
    size_line = first + 1
    size = _KIVA_HEADER.match(lines[size_line]) if size_line < len(lines) else None
    if size is None:
        got = lines[size_line].strip() if size_line < len(lines) else "the end of the file"
        raise InputError(
            source,
            f"line {size_line + 1}:col 1",
            f"expected rows,cols after 'Grid size', got {got!r}",
        )
    rows, cols = (whole_number(v) for v in size.groups())
    if rows is None or cols is None:  # more digits than any map has
        raise InputError(source, f"line {size_line + 1}:col 1", "rows,cols too large for memory")
    if not rows or not cols:
        raise InputError(source, f"line {size_line + 1}:col 1", "rows and cols must be >= 1")
    _check_size(source, rows, cols, f"line {size_line + 1}:col 1")
    head_line = first + 2
    names = (
        [n.strip().lower() for n in lines[head_line].split(",")] if head_line < len(lines) else []
    )
    if tuple(names[:5]) != _RHCR_COLUMNS or len(names) != 10:
        raise InputError(
            source,
            f"line {head_line + 1}:col 1",
            "expected the column header id,type,station,x,y and five weights",
        )
    start = head_line + 1
    cells = lines[start : start + rows * cols]
    if len(cells) < rows * cols or not cells[-1].strip():
        found = sum(1 for line in cells if line.strip())
        raise InputError(
            source,
            f"line {start + found + 1}:col 1",
            f"rows,cols {rows},{cols} needs {rows * cols} cell lines, the file has {found}",
        )
    extra = next((k for k in range(start + rows * cols, len(lines)) if lines[k].strip()), None)
    if extra is not None:
        raise InputError(
            source,
            f"line {extra + 1}:col 1",
            f"more than the {rows * cols} cell lines of rows,cols",
        )
    symbols, weights = [], []
    for i, line in enumerate(cells):
        symbol, weight = _rhcr_cell(line, i, cols, start + i + 1, source)
        symbols.append(symbol)
        weights.append(weight)
    grid_rows = tuple("".join(symbols[r * cols : (r + 1) * cols]) for r in range(rows))
    one_way, weighted = _dropped_moves(symbols, weights, rows, cols)
    header = {
        "height": rows,
        "width": cols,
        "one_way_moves": one_way,
        "weighted_moves": weighted,
    }
    return GridMap(source, "rhcr-grid", grid_rows, start + 1, header)


def _dropped_moves(
    symbols: list[str], weights: list[list[float | None]], rows: int, cols: int
) -> tuple[int, int]:
    """How many moves between two free cells a `.grid` closes (`inf`) or weighs other than 1."""
    one_way = weighted = 0
    for i, weight in enumerate(weights):
        r, c = divmod(i, cols)
        if symbols[i] == "@":
            continue
        for (dr, dc), w in zip(_RHCR_MOVES, weight[:4], strict=True):
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or symbols[nr * cols + nc] == "@":
                continue
            if w is None:
                one_way += 1
            elif w != 1.0:
                weighted += 1
    return one_way, weighted


def _rhcr_cell(
    line: str, index: int, cols: int, line_no: int, source: str
) -> tuple[str, list[float | None]]:
    """One cell line of a `.grid` file: its symbol and its five weights (None for `inf`)."""
    fields = line.split(",")

    def col(k: int) -> str:  # the file column where field k starts
        return f"line {line_no}:col {sum(len(f) + 1 for f in fields[:k]) + 1}"

    if len(fields) != 10:
        raise InputError(source, col(0), f"a cell line has 10 fields, got {len(fields)}")
    cell_id, x, y = (whole_number(fields[k]) for k in (0, 3, 4))
    if cell_id != index:
        raise InputError(source, col(0), f"expected cell id {index}, got {fields[0].strip()!r}")
    if (x, y) != divmod(index, cols):
        r, c = divmod(index, cols)
        raise InputError(
            source,
            col(3),
            f"cell {index} is at x,y {r},{c} (id = x*cols + y), got {fields[3]},{fields[4]}",
        )
    kind = fields[1].strip()
    if kind not in RHCR_CELL_TYPES:
        raise InputError(
            source,
            col(1),
            f"unknown cell type {kind!r}; RHCR's are {', '.join(RHCR_CELL_TYPES)}",
        )
    weights: list[float | None] = []
    for k in range(5, 10):
        text = fields[k].strip()
        if text == "inf":
            weights.append(None)
            continue
        try:
            value = float(text)
        except ValueError:
            value = -1.0
        if not 0.0 <= value < float("inf"):
            raise InputError(
                source, col(k), f"a weight is a number >= 0 or 'inf', got {fields[k].strip()!r}"
            )
        weights.append(value)
    return RHCR_CELL_TYPES[kind], weights


def passable(grid: GridMap, symbols) -> np.ndarray:
    """Which map cells a robot may stand on under the symbol table `symbols` (symbol ->
    meaning, `whsumo.config.SymbolMeaning`): every meaning but "blocked", as a (height, width)
    bool array. A symbol the table does not declare is an `InputError` at its first cell."""
    codes = np.frombuffer("".join(grid.rows).encode("utf-32-le"), dtype=np.uint32)
    codes = codes.reshape(grid.height, grid.width)
    free = np.zeros(codes.shape, dtype=bool)
    for code in np.unique(codes).tolist():
        ch = chr(code)
        if ch not in symbols:
            r, c = np.argwhere(codes == code)[0].tolist()
            raise grid.error(
                r,
                c,
                f"unknown symbol {ch!r} ({grid.symbols()[ch]} cells); declare it in "
                "[layout.symbols] as travel, blocked or a station kind",
            )
        if symbols[ch] != "blocked":
            free |= codes == code
    return free


def _bare(lines: list[str], source: str, comments: bool) -> GridMap:
    start = 0
    while start < len(lines) and (
        not lines[start].strip() or (comments and lines[start].startswith("#"))
    ):
        start += 1
    grid = _grid(lines, start, source)
    _check_size(source, grid.height, grid.width, f"line {grid.first_line}:col 1")
    return GridMap(source, "bare", grid.rows, grid.first_line)


def _grid(lines: list[str], start: int, source: str) -> GridMap:
    """The rows from line index `start` to the last non-empty line; all of one width."""
    end = len(lines)
    while end > start and not lines[end - 1].strip():
        end -= 1
    rows = lines[start:end]
    if not rows:
        raise InputError(source, f"line {start + 1}:col 1", "the map has no grid rows")
    width = len(rows[0])
    for k, row in enumerate(rows):
        if not row:
            raise InputError(source, f"line {start + k + 1}:col 1", "empty line inside the grid")
        if len(row) != width:
            col = min(len(row), width) + 1
            raise InputError(
                source,
                f"line {start + k + 1}:col {col}",
                f"ragged row: {len(row)} characters, the first grid row has {width}",
            )
        bad = next((c for c, ch in enumerate(row) if ch.isspace() or not ch.isprintable()), None)
        if bad is not None:
            raise InputError(
                source,
                f"line {start + k + 1}:col {bad + 1}",
                f"blank or control character {row[bad]!r} in the grid",
            )
    return GridMap(source, "", tuple(rows), start + 1)


def _check_header(
    grid: GridMap, height: int, width: int, height_line: int, width_line: int
) -> None:
    if grid.height != height:
        raise InputError(
            grid.source,
            f"line {height_line}:col 1",
            f"the header says {height} rows, the grid has {grid.height}",
        )
    if grid.width != width:
        raise InputError(
            grid.source,
            f"line {width_line}:col 1",
            f"the header says {width} columns, the grid has {grid.width}",
        )


def _check_size(source: str, height: int, width: int, key: str) -> None:
    if height * width > MAX_MAP_CELLS:
        raise InputError(
            source,
            key,
            f"a {height} x {width} map ({height * width} cells) is too "
            f"large for memory (at most {MAX_MAP_CELLS} cells)",
        )


def symbol_list(symbols) -> str:
    """Map symbols as a message lists them: `'E', 'w'` (sorted, each quoted), "" for none."""
    return ", ".join(repr(s) for s in sorted(symbols))
