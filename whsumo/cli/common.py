"""What the subcommands share: the scenario argument and the scenario overrides."""

from __future__ import annotations

import argparse
from typing import Any

from whsumo.config import OVERRIDE_NOTES, RUN_KNOBS, RUN_OPTION_NAMES, option_dest
from whsumo.knobs import Knob

DEFAULT_SCENARIO = "paper"


def add_scenario(parser: argparse.ArgumentParser, optional: bool = False) -> None:
    """The positional scenario argument (a file, or a shipped name)."""
    if optional:
        parser.add_argument(
            "scenario",
            nargs="?",
            default=DEFAULT_SCENARIO,
            help=f"scenario file, or a shipped name: paper, lab (default: {DEFAULT_SCENARIO})",
        )
    else:
        parser.add_argument("scenario", help="scenario file, or a shipped name: paper, lab")


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """The scenario overrides every run accepts (also every run of a sweep): one flag per knob
    declared with `option=` in whsumo.config, its help made from the declaration."""
    group = parser.add_argument_group("scenario overrides")
    for knob in RUN_KNOBS:
        dest = option_dest(knob)
        if knob.kind is bool:
            group.add_argument(knob.option, dest=dest, action="store_true", help=_help(knob))
        else:
            group.add_argument(
                knob.option,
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
