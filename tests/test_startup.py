"""`import whsumo` and `whsumo --help` stay light: SUMO, numba and networkx load when a command
needs them, not before (each fresh interpreter here lists what it ended up importing)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numba", "libsumo", "traci", "networkx")

PROBE = """
import contextlib, io, json, sys
{body}
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)))
"""

HELP = """
from whsumo.cli import main
for argv in {argvs!r}:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        main(argv)
"""

COMMANDS = ("validate", "export", "import", "run", "sweep", "report", "view", "replay")


def _heavy_after(body: str) -> list[str]:
    """The heavy modules a fresh interpreter has imported after running `body`."""
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(body=body, heavy=HEAVY)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.splitlines()[-1])


def test_import_whsumo_loads_no_simulator_no_compiler_no_graphs():
    assert _heavy_after("import whsumo, whsumo.cli") == []


def test_help_loads_no_simulator_no_compiler_no_graphs():
    """`whsumo --help` and every `whsumo COMMAND --help`, one after the other."""
    argvs = [["--help"], *([command, "--help"] for command in COMMANDS)]
    assert _heavy_after(HELP.format(argvs=argvs)) == []


@pytest.mark.slow
def test_the_api_still_loads_them_when_it_is_used():
    """The probe sees these modules when they are imported: the tests above could fail."""
    loaded = _heavy_after("import whsumo; whsumo.api.replay; from whsumo import export, run")
    assert loaded == sorted(HEAVY)
