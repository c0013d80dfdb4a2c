"""Layer 7, the command line: `whsumo validate | export | run`, a thin shell over the Python API.

Every subcommand returns an exit code: 0 on success, 2 for bad input (one line on stderr naming
file, key and reason, never a traceback), 1 when a run ends without finishing its tasks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from whsumo.errors import InputError, SimError

DEFAULT_SCENARIO = "paper"


def _scenario_path(value: str) -> Path:
    """A scenario argument: a file path, or the name of a shipped scenario (paper, lab)."""
    path = Path(value)
    # is_file, not exists: a folder named like a shipped scenario (e.g. paper/) must not shadow it.
    if path.is_file() or path.suffix == ".toml" or "/" in value:
        return path
    from whsumo.config import shipped_scenario

    return shipped_scenario(value)


def _add_scenario(parser: argparse.ArgumentParser, optional: bool = False) -> None:
    if optional:
        parser.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                            help="scenario file, or a shipped name: paper, lab "
                            f"(default: {DEFAULT_SCENARIO})")
    else:
        parser.add_argument("scenario", help="scenario file, or a shipped name: paper, lab")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="whsumo",
        description="Simulate a robotic warehouse in SUMO, coordinated by the hierarchical "
        "planner of Liu et al. 2018.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    validate = sub.add_parser("validate", help="check a scenario and its floor against the "
                              "criteria C1, C2 and the three sector criteria")
    _add_scenario(validate)
    validate.add_argument("--json", action="store_true", help="print one JSON object")
    validate.set_defaults(handler=_cmd_validate)

    export = sub.add_parser("export", help="write a self-contained SUMO scenario "
                            "(.net.xml, stations, sectors, vTypes, routes, .sumocfg)")
    _add_scenario(export)
    export.add_argument("-o", "--out", required=True, help="output folder")
    export.set_defaults(handler=_cmd_export)

    from whsumo.engine.cli_run import add_run_parser

    add_run_parser(sub, _add_scenario)
    from whsumo.cli_sweep import add_sweep_parsers
    add_sweep_parsers(sub, _add_scenario)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `whsumo` command; returns the exit code."""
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
    except Exception as exc:
        if not _from_sumo_client(exc):
            raise
        # e.g. sumo-gui closed during a --gui run: traci's connection is gone
        print(f"whsumo: SUMO error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `whsumo run | head`: the reader left, nothing is wrong
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from whsumo.api import load_scenario
    from whsumo.layout import build_layout
    from whsumo.layout.criteria import check_all

    scenario = load_scenario(_scenario_path(args.scenario))
    layout = build_layout(scenario)
    checks = check_all(layout, scenario.fleet.robots)
    counts = {kind: len(layout.stations_of_kind(kind)) for kind in ("robot", "task", "working")}
    entryways = sum(len(s.entryways) for s in layout.sectors)
    failed = [c for c in checks if not c.ok]
    if args.json:
        print(json.dumps({
            "scenario": scenario.name,
            "robot_stations": counts["robot"],
            "task_stations": counts["task"],
            "working_stations": counts["working"],
            "robots": scenario.fleet.robots,
            "sectors": len(layout.sectors),
            "entryways": entryways,
            "junctions": len(layout.junctions),
            "links": len(layout.links),
            "cells": layout.n_cells,
            "floor_m": list(layout.floor_m),
            "criteria": {c.name: c.ok for c in checks},
        }))
    else:
        width, height = layout.floor_m
        print(f"{scenario.name}: {width:g} m x {height:g} m floor, {layout.n_cells} cells of "
              f"{layout.cell_m:g} m")
        print(f"  stations: {counts['robot']} robot, {counts['task']} task, "
              f"{counts['working']} working; robots: {scenario.fleet.robots}")
        print(f"  sectors: {len(layout.sectors)}, entryways: {entryways}, "
              f"street links: {len(layout.links)}")
        for check in checks:
            mark = "ok  " if check.ok else "FAIL"
            print(f"  {mark} {check.name}" + (f": {check.reason}" if check.reason else ""))
    if failed:
        print(f"whsumo: error: {scenario.source}: {failed[0].name}: {failed[0].reason}",
              file=sys.stderr)
        return 2
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from whsumo.api import export, load_scenario

    scenario = load_scenario(_scenario_path(args.scenario))
    result = export(scenario, args.out)
    print(f"exported {scenario.name} to {result.directory} in {result.seconds:.1f} s: "
          f"{result.edges} edges, {result.junctions} junctions, {result.stations} stations, "
          f"{result.sectors} sector polygons")
    print(f"  sumo -c {result.sumocfg}")
    return 0


def _from_sumo_client(exc: BaseException) -> bool:
    """Raised by libsumo or traci themselves (not wrapped by the sim layer)."""
    return type(exc).__module__.split(".")[0] in ("libsumo", "traci")


if __name__ == "__main__":
    sys.exit(main())
