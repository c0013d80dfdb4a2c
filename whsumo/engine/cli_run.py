"""The `whsumo run` subcommand: options shared by every engine, and the call into the engine."""

from __future__ import annotations

import argparse


def add_run_parser(sub, add_scenario) -> None:
    """Register `whsumo run` (filled in by the engine issues)."""
    run = sub.add_parser("run", help="run a scenario (engine: discrete)")
    add_scenario(run, optional=True)
    run.set_defaults(handler=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    raise NotImplementedError("whsumo run is not built yet")
