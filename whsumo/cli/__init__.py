"""Layer 7, the command line: `whsumo validate | export | import | run | sweep | report | view |
replay | schema`, a thin shell over the Python API.

Every subcommand returns an exit code: 0 on success, 2 for bad input or a place that cannot be
written (one line on stderr naming file, key and reason, never a traceback), 1 when a run ends
without finishing its tasks, 130 on Ctrl-C. A command writes its files before it prints, so a
reader that leaves early (`| head`) never costs a file. CLI code lives only in this package:
`floor` (validate, export, import), `run`, `sweep` (sweep, report), `watch` (view, replay),
`schema`; `common` holds what they share. The handlers import the API they call when they run,
not when the parser is built, so `whsumo --help` loads neither SUMO nor numba nor networkx.
"""

from __future__ import annotations

import os
import platform
import sys
from importlib import metadata

from whsumo._version import __version__
from whsumo.cli import floor, run, schema, sweep, watch
from whsumo.cli.common import Parser, print_error
from whsumo.errors import InputError, SimError


def version() -> str:
    """What `whsumo --version` prints: whsumo's version, and the SUMO and Python it runs on."""
    try:
        sumo = metadata.version("eclipse-sumo")
    except metadata.PackageNotFoundError:
        sumo = "not installed"
    return f"whsumo {__version__} (SUMO {sumo}, Python {platform.python_version()})"


def build_parser() -> Parser:
    """The `whsumo` parser, its subcommands in `commands`."""
    parser = Parser(
        prog="whsumo",
        description="Simulate a robotic warehouse in SUMO, coordinated by the hierarchical "
        "planner of Liu et al. 2018. `whsumo COMMAND --help` tells what a command takes.",
    )
    parser.add_argument("--version", action="version", version=version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    floor.add_parsers(sub)
    run.add_parser(sub)
    sweep.add_parsers(sub)
    watch.add_parsers(sub)
    schema.add_parser(sub)
    parser.commands = sub.choices
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `whsumo` command; returns the exit code."""
    _printable_paths()
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # argparse would blame the top level; the subcommand's options are meant
        command = parser.commands[args.command]
        command.error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return int(args.handler(args) or 0)
    except InputError as exc:
        print_error(exc.one_line())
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
    except OSError as exc:  # a place that cannot be written (full, read-only) or read
        print_error(f"{exc.filename or 'whsumo'}: {exc.strerror or exc}")
        return 2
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
