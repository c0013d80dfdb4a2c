"""The commands a run gave SUMO, kept so SUMO can be driven through the same run again.

`CommandLog(path)` is what `SumoSim.recording` appends every command to (control step, command
name, arguments); it writes one gzip-compressed JSON line per control step, so a long run never
holds its commands in memory. `read_commands(path)` yields them back in order, for
`SumoSim.replay`. Plain JSON: readable without whsumo, and safe to load.
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Iterator
from pathlib import Path

COMMANDS_FILE = "commands.jsonl.gz"


class CommandLog:
    """Appends (step, name, args) commands to a gzip JSON-lines file, a line per step."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._handle = gzip.open(self.path, "wt", encoding="utf-8", compresslevel=5)
        self._step: int | None = None
        self._pending: list = []
        self.count = 0

    def append(self, command: tuple[int, str, tuple]) -> None:
        step, name, args = command
        if step != self._step:
            self._flush()
            self._step = step
        self._pending.append([name, list(args)])
        self.count += 1

    def _flush(self) -> None:
        if self._pending:
            self._handle.write(
                json.dumps([self._step, self._pending], separators=(",", ":")) + "\n"
            )
            self._pending = []

    def close(self) -> None:
        """Write what is pending and close the file (idempotent)."""
        if not self._handle.closed:
            self._flush()
            self._handle.close()


def read_commands(path: str | Path) -> Iterator[tuple[int, str, tuple]]:
    """The commands of a `CommandLog` file, in the order they were given."""
    with gzip.open(path, "rt", encoding="utf-8") as handle:
        for line in handle:
            step, commands = json.loads(line)
            for name, args in commands:
                yield step, name, tuple(tuple(a) if isinstance(a, list) else a for a in args)
