"""The League of Robot Runners' agent and task files, as published (a minimal reader).

An agent file is a count line, then one start location per line; a task file is a count
line, then one task per line: its errand locations in order, comma separated. A location is
a map position `row*width+col` (row 0 the map's first grid line). Whether a location is a
free cell of the floor is the floor's to say (`cell_of_location`); here a file is checked for
what it says itself: numbers, and as many lines as its count. Each problem is one
`InputError` naming the file, the line and the reason.
"""

from __future__ import annotations

from pathlib import Path

from whsumo.errors import InputError
from whsumo.inputs import read_text_file, shown_path, whole_number

MAX_LORR_FILE_BYTES = 64 * 1024 * 1024


def read_agent_file(path: str | Path) -> tuple[int, ...]:
    """The start locations of a LoRR agent file, robot 0 first."""
    return tuple(row[0] for row in _rows(path, "agent file", one_per_line=True))


def read_task_file(path: str | Path) -> tuple[tuple[int, ...], ...]:
    """The tasks of a LoRR task file, each its errand locations in order."""
    return _rows(path, "task file", one_per_line=False)


def _rows(path: str | Path, what: str, one_per_line: bool) -> tuple[tuple[int, ...], ...]:
    source = shown_path(path)
    text = read_text_file(path, what, MAX_LORR_FILE_BYTES)
    lines = text.splitlines()
    if not lines or whole_number(lines[0].strip()) is None:
        got = repr(lines[0][:40]) if lines else "nothing"
        raise InputError(source, "line 1", f"must be the count of lines that follow, got {got}")
    count = int(lines[0].strip())
    body = [line for line in lines[1:] if line.strip()]
    if len(body) < count:
        raise InputError(source, "", f"says {count} lines follow but {len(body)} do")
    rows: list[tuple[int, ...]] = []
    for number, line in enumerate(lines[1:], start=2):
        if len(rows) == count:
            break
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        if one_per_line and len(fields) != 1:
            raise InputError(source, f"line {number}", f"expected one location, got {line!r}")
        values = [whole_number(f) for f in fields]
        for field, value in zip(fields, values, strict=True):
            if value is None:
                raise InputError(
                    source, f"line {number}", f"a location is a whole number >= 0, got {field!r}"
                )
        rows.append(tuple(int(v) for v in values if v is not None))
    return tuple(rows)
