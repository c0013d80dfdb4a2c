"""What the subcommands share: the parser that reports a mistake in one line, the scenario
argument and the scenario overrides, and how a shipped scenario is named in messages."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any, NoReturn

from whsumo.assets import asset_dir
from whsumo.config import RUN_OPTION_NAMES
from whsumo.errors import InputError

DEFAULT_SCENARIO = "paper"


class Parser(argparse.ArgumentParser):
    """An argument parser whose mistakes are one line naming the option and the reason, exit
    code 2, e.g. `whsumo run: error: --robots: invalid int value: 'abc'; see whsumo run --help`;
    argparse's own prints the whole usage block first. `commands`: the subcommands' parsers
    by name (the top-level parser's)."""

    commands: dict[str, argparse.ArgumentParser] = {}  # noqa: RUF012 - set once, per parser

    def error(self, message: str) -> NoReturn:
        message = message.removeprefix("argument ")
        self.exit(2, f"{self.prog}: error: {message}; see {self.prog} --help\n")


def shipped_names() -> list[str]:
    """The scenarios shipped with whsumo, by name (paper first: the default)."""
    names = sorted(p.stem for p in asset_dir("scenarios").glob("*.toml"))
    return sorted(names, key=lambda n: n != DEFAULT_SCENARIO)


def shipped_labels(text: str) -> str:
    """`text` with the file of a shipped scenario named as the user named it: "lab (shipped)",
    not the path inside the installed package."""
    for path in sorted(asset_dir("scenarios").glob("*.toml"), key=lambda p: -len(str(p))):
        text = text.replace(str(path), f"{path.stem} (shipped)")
    return text


def print_error(line: str) -> None:
    """One error line on stderr, as every command reports bad input."""
    print(f"whsumo: error: {shipped_labels(line)}", file=sys.stderr)


def check_processes(option: str, count: int) -> None:
    """A process count the machine can hold: at least 1, at most 4 per core (each is a Python
    with the floor in memory; 10^6 of them would take the machine down before the first step)."""
    most = 4 * (os.cpu_count() or 1)
    if not 1 <= count <= most:
        raise InputError(option, "", f"must be 1 to {most} (4 per core here), got {count}")


def add_scenario(parser: argparse.ArgumentParser, optional: bool = False) -> None:
    """The positional scenario argument (a file, or a shipped name)."""
    names = ", ".join(shipped_names())
    if optional:
        parser.add_argument(
            "scenario",
            nargs="?",
            default=DEFAULT_SCENARIO,
            help=f"scenario file, or a shipped name: {names} (default: {DEFAULT_SCENARIO})",
        )
    else:
        parser.add_argument("scenario", help=f"scenario file, or a shipped name: {names}")


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """The scenario overrides every run accepts (also every run of a sweep)."""
    group = parser.add_argument_group("scenario overrides")
    group.add_argument(
        "--robots", type=int, help="fleet size (robots start spread over the robot stations)"
    )
    group.add_argument("--tasks", type=int, help="number of online tasks")
    group.add_argument("--frequency", type=float, help="tasks published per control step")
    group.add_argument(
        "--level",
        type=int,
        choices=range(0, 6),
        metavar="L",
        help="uncertainty level 1-5 of the paper (0 = no faults)",
    )
    group.add_argument(
        "--fm", type=float, help="fraction of robots delayed each step (overrides the level)"
    )
    group.add_argument(
        "--fc",
        type=float,
        help="probability a disconnected robot reconnects each step (overrides the level)",
    )
    group.add_argument("--k", type=int, help="K-step redundancy")
    group.add_argument(
        "--kh", type=float, help="heat weight k_h (0 with --kl 0: shortest-path baseline)"
    )
    group.add_argument("--kl", type=float, help="abnormal-robot weight k_l")
    group.add_argument("--horizon", type=int, help="space-time planning window (steps)")
    group.add_argument(
        "--no-rolling",
        action="store_true",
        help="baseline: plan each leg once and wait on conflict, no rolling replanning",
    )
    group.add_argument("--max-steps", type=int, help="stop a run that has not finished by then")
    group.add_argument(
        "--step-length",
        type=float,
        metavar="S",
        help="SUMO step length in seconds (default: the scenario's sim."
        "step_length_s); several SUMO steps make one control step",
    )
    group.add_argument("--seed", type=int, help="root seed of every random draw")


def run_options(args: argparse.Namespace) -> dict[str, Any]:
    """The run options the user gave, as the plain dict `whsumo.config.apply_overrides`
    takes (unset ones left out)."""
    options = {name: getattr(args, name, None) for name in RUN_OPTION_NAMES}
    return {k: v for k, v in options.items() if v is not None and v is not False}
