"""Layer 7, the command line: `whsumo validate | export | import | run | sweep | report | view |
replay | schema`, a thin shell over the Python API.

Every subcommand returns an exit code: 0 on success, 2 for bad input (one line on stderr naming
file, key and reason, never a traceback), 1 when a run ends without finishing its tasks, 130 on
Ctrl-C. CLI code lives only in this package: `floor` (validate, export, import), `run`,
`sweep` (sweep, report), `watch` (view, replay), `schema`; `common` holds what they share.
The handlers import the API they call when they run, not when the parser is built, so
`whsumo --help` loads neither SUMO nor numba nor networkx.
"""

from __future__ import annotations

import argparse
import os
import sys

from whsumo.cli import floor, run, schema, sweep, watch
from whsumo.errors import InputError, SimError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="whsumo",
        description="Simulate a robotic warehouse in SUMO, coordinated by the hierarchical "
        "planner of Liu et al. 2018.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    floor.add_parsers(sub)
    run.add_parser(sub)
    sweep.add_parsers(sub)
    watch.add_parsers(sub)
    schema.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `whsumo` command; returns the exit code."""
    _printable_paths()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except InputError as exc:
        print(f"whsumo: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("whsumo: interrupted", file=sys.stderr)
        return 130
    except SimError as exc:  # SUMO refused or lost something: a bug report, not bad input
        print(f"whsumo: SUMO error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `whsumo run | head`: the reader left, nothing is wrong
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0
    except Exception as exc:
        if not _from_sumo_client(exc):
            raise
        # e.g. sumo-gui closed during a --gui run: traci's connection is gone
        print(f"whsumo: SUMO error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


def _printable_paths() -> None:
    """A file name that is not UTF-8 (held as surrogates) prints as escapes on a strict UTF-8
    terminal instead of ending the command with a traceback."""
    for stream in (sys.stdout, sys.stderr):
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")


def _from_sumo_client(exc: BaseException) -> bool:
    """Raised by libsumo or traci themselves (not wrapped by the sim layer)."""
    return type(exc).__module__.split(".")[0] in ("libsumo", "traci")
