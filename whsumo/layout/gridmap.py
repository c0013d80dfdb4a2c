"""Grid map files: the MovingAI `.map` format, the Kiva-style maps of the lifelong-MAPF literature
and a bare grid, read into a `GridMap` (the rows of characters and where each came from).

Formats, told apart by their first line:
- MovingAI (and the competition maps): `type octile`, `height H`, `width W`, `map`, then H rows
  of W characters;
- Kiva-style: `rows,cols`, then three count lines (endpoints, agents, max steps), then the rows;
- bare: the rows alone (a floor drawn by hand); lines starting with `#` before the first row are
  comments, unless `#` is a map symbol.
This module reads characters only; what each symbol means is the scenario's `[layout.symbols]`
(`whsumo.layout.mapfloor`). Map positions are `row:col`, 0-based, row 0 the first grid line (as
in MovingAI and RHCR); error messages name the file's own line and column (1-based). Bad files
raise `InputError(file, "line L:col C", reason)`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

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
        return f"{row}:{col} (line {self.first_line + row}, col {col + 1})"

    def at(self, row: int, col: int) -> str:
        """Map position row:col as an error message names it: `line L:col C` of the file."""
        return f"line {self.first_line + row}:col {col + 1}"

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
