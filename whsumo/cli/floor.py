"""`whsumo validate` and `whsumo export`: the floor of a scenario, checked and written for SUMO."""

from __future__ import annotations

import argparse
import json
import sys

from whsumo.api import export
from whsumo.cli.common import add_scenario
from whsumo.config import load_scenario, resolve_scenario
from whsumo.layout import build_layout
from whsumo.layout.criteria import check_all


def add_parsers(sub) -> None:
    """Register `whsumo validate` and `whsumo export`."""
    validate = sub.add_parser("validate", help="check a scenario and its floor against the "
                              "criteria C1, C2 and the three sector criteria")
    add_scenario(validate)
    validate.add_argument("--json", action="store_true", help="print one JSON object")
    validate.set_defaults(handler=_cmd_validate)

    exporter = sub.add_parser("export", help="write a self-contained SUMO scenario "
                              "(.net.xml, stations, sectors, vTypes, routes, .sumocfg)")
    add_scenario(exporter)
    exporter.add_argument("-o", "--out", required=True, help="output folder")
    exporter.set_defaults(handler=_cmd_export)


def _cmd_validate(args: argparse.Namespace) -> int:
    scenario = load_scenario(resolve_scenario(args.scenario))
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
    scenario = load_scenario(resolve_scenario(args.scenario))
    result = export(scenario, args.out)
    print(f"exported {scenario.name} to {result.directory} in {result.seconds:.1f} s: "
          f"{result.edges} edges, {result.junctions} junctions, {result.stations} stations, "
          f"{result.sectors} sector polygons")
    print(f"  sumo -c {result.sumocfg}")
    return 0
