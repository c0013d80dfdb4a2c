"""What the subcommands share: the parser that reports a mistake in one line, the scenario
argument and the scenario overrides, and how a shipped scenario is named in messages."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Mapping
from typing import Any, NoReturn

from whsumo.assets import asset_dir
from whsumo.config import OVERRIDE_NOTES, RUN_KNOBS, RUN_OPTION_NAMES, option_dest
from whsumo.errors import InputError
from whsumo.knobs import Knob

DEFAULT_SCENARIO = "paper"


class Parser(argparse.ArgumentParser):
    """An argument parser whose mistakes are one line naming the option and the reason, exit
    code 2, e.g. `whsumo run: error: --robots: invalid int value: 'abc'; see whsumo run --help`;
    argparse's own prints the whole usage block first. `commands`: the subcommands' parsers
    by name (the top-level parser's)."""

    commands: Mapping[str, argparse.ArgumentParser] = {}  # noqa: RUF012 - set once, per parser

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
    """The scenario overrides every run accepts (also every run of a sweep): one flag per knob
    declared with `option=` in whsumo.config, its help made from the declaration."""
    group = parser.add_argument_group("scenario overrides")
    for knob in RUN_KNOBS:
        dest, flag = option_dest(knob), str(knob.option)  # RUN_KNOBS: the knobs with an option
        if knob.kind is bool:
            group.add_argument(flag, dest=dest, action="store_true", help=_help(knob))
        else:
            group.add_argument(
                flag,
                dest=dest,
                type=int if knob.kind is int else float,
                metavar="N" if knob.kind is int else "X",
                help=_help(knob),
            )


def _help(knob: Knob) -> str:
    """A flag's help from its knob: meaning, unit and range, and the key it replaces."""
    if knob.kind is bool:
        text = f"set {knob.key} = {str(not knob.default).lower()} ({knob.key}: {knob.description})"
    else:
        limits = ", ".join(filter(None, (knob.unit, knob.range_text())))
        text = f"{knob.description} ({limits}; replaces {knob.key})"
    note = OVERRIDE_NOTES.get(option_dest(knob))
    return (f"{text}; {note}" if note else text).replace("%", "%%")


def run_options(args: argparse.Namespace) -> dict[str, Any]:
    """The run options the user gave, as the plain dict `whsumo.config.apply_overrides`
    takes (unset ones left out)."""
    options = {name: getattr(args, name, None) for name in RUN_OPTION_NAMES}
    return {k: v for k, v in options.items() if v is not None and v is not False}
