"""`whsumo validate`, `whsumo export` and `whsumo import`: the floor of a scenario, checked,
drawn, written for SUMO, and made from a grid map."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from whsumo.atomic import check_writable, write_atomic
from whsumo.cli.common import add_scenario, print_error
from whsumo.errors import InputError
from whsumo.inputs import shown_path


def add_parsers(sub) -> None:
    """Register `whsumo validate` and `whsumo export`."""
    validate = sub.add_parser(
        "validate",
        help="check a scenario and its floor against the "
        "criteria C1, C2 and the three sector criteria",
        description="Load a scenario, build its floor and check it against the paper's "
        "criteria (C1 robot stations >= robots, C2 station paths) and the three sector "
        "criteria; print what the floor holds. Exit 0 when every criterion holds, 2 otherwise "
        "(one line naming the first that fails).",
    )
    add_scenario(validate)
    validate.add_argument("--json", action="store_true", help="print one JSON object")
    validate.add_argument(
        "--picture",
        metavar="FILE.png",
        help="draw the floor: lanes with direction arrows, stations by kind, "
        "sector outlines, dropped map cells",
    )
    validate.add_argument("--force", action="store_true", help="replace an existing picture")
    validate.set_defaults(handler=_cmd_validate)

    exporter = sub.add_parser(
        "export",
        help="write a self-contained SUMO scenario "
        "(.net.xml, stations, sectors, vTypes, routes, .sumocfg)",
        description="Write the scenario's floor as a SUMO scenario that opens in sumo-gui and "
        "netedit: the .net.xml (built by netconvert), stations, sector polygons, vTypes, "
        "routes and a .sumocfg (`sumo-gui -c OUT/<name>.sumocfg`). The folder is replaced "
        "only when everything is written.",
    )
    add_scenario(exporter)
    exporter.add_argument("-o", "--out", required=True, help="output folder")
    exporter.set_defaults(handler=_cmd_export)

    importer = sub.add_parser(
        "import",
        help="make a scenario for a grid map (MovingAI, Kiva-style or whsumo's own)",
        description="Read a grid map and write a commented scenario for it with every default "
        "filled in; print what the floor holds (cells, stations by kind, lanes, junctions, "
        "sectors, the criteria it meets, dropped cells).",
    )
    importer.add_argument(
        "map",
        help="the map file (MovingAI .map, a Kiva-style grid, RHCR .grid), or a League of "
        "Robot Runners problem file (.json: map, starts, tasks and delays)",
    )
    importer.add_argument(
        "-o",
        "--out",
        required=True,
        metavar="SCENARIO.toml",
        help="the scenario file to write (not replaced without --force; never the map)",
    )
    importer.add_argument(
        "--robots",
        type=int,
        help="fleet size (default: what the map's robot homes allow, at most 100)",
    )
    importer.add_argument(
        "--symbols",
        metavar="LIST",
        default="",
        help="extra symbol meanings, e.g. r=working,x=blocked (travel, blocked, "
        "robot, task, working, east, west, north, south)",
    )
    importer.add_argument(
        "--lanes-per-cell",
        type=int,
        choices=(1, 2),
        default=1,
        help="1: a one-way lane per map cell (default); 2: each map cell "
        "becomes 2 x 2 cells, a lane each way",
    )
    importer.add_argument(
        "--robot-stations",
        choices=("symbols", "free"),
        help="robot homes from the map's symbols, or also the free cells "
        "beside lanes (default: symbols when the map has any)",
    )
    importer.add_argument(
        "--floor",
        choices=("one-way", "two-way"),
        help="one-way: the paper's floor (one-way lanes, station bays; the default for the "
        "paper's tasks); two-way: every free cell a cell, moves both ways, as the field's "
        "benchmarks (the default for --task-model errands or kiva)",
    )
    importer.add_argument(
        "--task-model",
        choices=("paper", "errands", "kiva"),
        default="paper",
        help="paper: pickup and working stations (default); errands: tasks of ordered goal "
        "cells (the League of Robot Runners); kiva: a random next goal per robot (RHCR)",
    )
    importer.add_argument("--cell-m", type=float, default=1.0, help="a map cell's size (m)")
    importer.add_argument("--picture", metavar="FILE.png", help="also draw the floor")
    importer.add_argument(
        "--force", action="store_true", help="replace an existing scenario or picture"
    )
    importer.set_defaults(handler=_cmd_import)


def _cmd_validate(args: argparse.Namespace) -> int:
    from whsumo.layout import build_layout
    from whsumo.layout.criteria import check_all
    from whsumo.layout.endpoints import start_cells
    from whsumo.layout.mapimport import read_scenario
    from whsumo.layout.picture import draw_floor
    from whsumo.plan.errands import check_task_inputs

    scenario = read_scenario(args.scenario)
    layout = build_layout(scenario)
    if scenario.fleet.start_file:  # robot stations are the criteria's to check (C1)
        start_cells(layout, scenario)  # the agent file, against this floor, as a run reads it
    check_task_inputs(layout, scenario)  # the task files, against this floor
    if args.picture:
        _check_picture(args.picture, args.force, inputs=[scenario.source, *_map_of(scenario)])
    checks = check_all(layout, scenario.fleet.robots, scenario.fleet.start_file)
    counts = {kind: len(layout.stations_of_kind(kind)) for kind in ("robot", "task", "working")}
    entryways = sum(len(s.entryways) for s in layout.sectors)
    failed = [c for c in checks if not c.ok]
    if args.picture:  # before the report: a reader that leaves early must not cost the file
        draw_floor(layout, args.picture)
    if args.json:
        print(
            json.dumps(
                {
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
                }
            )
        )
    else:
        width, height = layout.floor_m
        print(
            f"{scenario.name}: {width:g} m x {height:g} m floor, {layout.n_cells} cells of "
            f"{layout.cell_m:g} m"
        )
        print(
            f"  stations: {counts['robot']} robot, {counts['task']} task, "
            f"{counts['working']} working; robots: {scenario.fleet.robots}"
        )
        print(
            f"  sectors: {len(layout.sectors)}, entryways: {entryways}, "
            f"street links: {len(layout.links)}"
        )
        for check in checks:
            mark = check.mark
            print(f"  {mark} {check.name}" + (f": {check.reason}" if check.reason else ""))
    if args.picture and not args.json:
        print(f"  picture: {args.picture}")
    if failed:
        print_error(f"{scenario.source}: {failed[0].name}: {failed[0].reason}")
        return 2
    return 0


def _cmd_import(args: argparse.Namespace) -> int:
    from whsumo.layout.mapimport import import_map, import_problem, symbols_option

    out = Path(args.out)
    if out.suffix != ".toml":
        raise InputError(shown_path(out), "", "a scenario file ends in .toml")
    _check_output(out, "-o", args.force, inputs=[args.map])
    if args.picture:
        _check_picture(args.picture, args.force, inputs=[args.map, out])
    problem_lines: list[str] = []
    if args.map.lower().endswith(".json"):
        _check_problem_options(args)
        report, problem_lines = import_problem(args.map, scenario_path=out, robots=args.robots)
    else:
        report = import_map(
            args.map,
            robots=args.robots,
            symbols=symbols_option(args.symbols),
            scenario_path=out,
            lanes_per_cell=args.lanes_per_cell,
            robot_stations=args.robot_stations,
            cell_m=args.cell_m,
            floor=args.floor,
            task_model=args.task_model,
        )
    failed = [c for c in report.criteria if not c.ok]
    if failed:  # a scenario that cannot run is not written
        print(report.summary())
        raise InputError(
            shown_path(args.map),
            failed[0].name,
            f"{failed[0].reason}; {shown_path(out)} not written",
        )
    # The files first, the report after: `whsumo import ... | head -3` closes the pipe early.
    # The picture is drawn aside first and put in place after the scenario: a failure of
    # either leaves neither behind.
    drawn = _draw_aside(report.layout, args.picture) if args.picture else None
    try:
        try:
            write_atomic(out, report.scenario_toml)
        except OSError as exc:
            raise InputError(shown_path(out), "", f"cannot write: {exc.strerror or exc}") from None
        if drawn:
            os.replace(drawn, args.picture)
    finally:
        if drawn:
            drawn.unlink(missing_ok=True)
    print(report.summary())
    for line in problem_lines:
        print(f"  {line}")
    shown = shown_path(out)
    print(f"  scenario: {shown} (whsumo validate {shown}; whsumo run {shown})")
    if args.picture:
        print(f"  picture: {shown_path(args.picture)}")
    return 0


def _check_problem_options(args: argparse.Namespace) -> None:
    """A problem file says its floor, symbols and tasks itself: the map options do not apply."""
    given = {
        "--symbols": bool(args.symbols),
        "--lanes-per-cell": args.lanes_per_cell != 1,
        "--robot-stations": args.robot_stations is not None,
        "--cell-m": args.cell_m != 1.0,
        "--floor": args.floor not in (None, "two-way"),
        "--task-model": args.task_model not in ("paper", "errands"),
    }
    for option, set_ in given.items():
        if set_:
            raise InputError(
                option,
                "",
                f"does not apply to a problem file ({shown_path(args.map)}): its map is a "
                "two-way floor, its tasks are errands",
            )


def _check_output(path: Path, option: str, force: bool, inputs: list) -> None:
    """Refuse to write `path` over one of the command's `inputs`, ever, or over any existing
    file without --force."""
    for source in inputs:
        if _same_file(path, Path(source)):
            raise InputError(
                shown_path(path), option, f"is {shown_path(source)}, an input of this command"
            )
    if path.exists() and not force:
        raise InputError(shown_path(path), option, "exists: choose another file or pass --force")
    if path.is_dir():
        raise InputError(shown_path(path), option, "is a folder")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): compare where they would be
        return a.absolute() == b.absolute()


def _check_picture(path: str, force: bool, inputs: list) -> None:
    if not path.endswith(".png"):
        raise InputError(shown_path(path), "--picture", "the picture is a PNG file (FILE.png)")
    folder = Path(path).absolute().parent
    if not folder.is_dir():
        raise InputError(shown_path(path), "--picture", "its folder does not exist")
    check_writable(folder, "--picture")
    _check_output(Path(path), "--picture", force, inputs)


def _draw_aside(layout, path: str) -> Path:
    """Draw the floor into a hidden file beside `path` (moved into place by the caller)."""
    from whsumo.layout.picture import draw_floor

    target = Path(path)
    aside = target.with_name(f".{target.name}.{os.getpid()}.png")
    try:
        draw_floor(layout, aside)
    except OSError as exc:
        aside.unlink(missing_ok=True)
        raise InputError(
            shown_path(path), "--picture", f"cannot write: {exc.strerror or exc}"
        ) from None
    return aside


def _map_of(scenario) -> list[str]:
    """The map file a scenario reads, if any."""
    path = getattr(scenario.layout, "map", None)
    return [path] if path else []


def _cmd_export(args: argparse.Namespace) -> int:
    from whsumo.api import export
    from whsumo.layout.mapimport import read_scenario

    scenario = read_scenario(args.scenario)
    result = export(scenario, args.out)
    print(
        f"exported {scenario.name} to {result.directory} in {result.seconds:.1f} s: "
        f"{result.edges} edges, {result.junctions} junctions, {result.stations} stations, "
        f"{result.sectors} sector polygons"
    )
    print(f"  sumo -c {result.sumocfg}")
    return 0
