"""Benchmark of floors read from grid maps: import, validate and run the maps this tool draws,
in both engines, with one one-way lane per map cell and, for comparison, two (a lane each way).

    python tools/bench_floors.py [--floors kiva100,kiva200,open1000] [--engines discrete,sumo]
                                 [--lanes 1,2] [--tasks-per-robot 5] [--out DIR]
                                 [--aisles 64,124,248]

Floors: a 33 x 46 Kiva-style fulfilment floor (pods with pick faces on both sides, one-cell
aisles, robot homes at the sides, working stations in the side walls) with 100 and 200 robots,
and a 140 x 500 open sortation-style warehouse (chutes with a service point above and an emitter
below, emitters in the side walls, robots parked in the free floor) with 1000 robots. Tasks are
published faster than the floor can serve them (`--rate`, tasks per step per robot), so the
throughput is the floor's. For each floor it prints what `whsumo import` reports (with the
import time), writes the floor picture and the imported scenario into `--out`, and then a table
per run: outcome, makespan, throughput (tasks per step, and goals reached per step: pickup and
delivery each count), conflicts, collisions, teleports, emergency brakes, deadlocks, wall time.

First, the cost of importing a map as it grows: `whsumo import` of square aisle maps (pods
between aisles two cells wide, so aisles cross in junctions of four cells) of each `--aisles`
size, wall and CPU seconds; four times the cells should cost about four times the time.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

from whsumo.api import run
from whsumo.layout import build_layout, validate_layout
from whsumo.layout.mapgen import aisle_map, kiva_map, sortation_map
from whsumo.layout.mapimport import import_map
from whsumo.layout.picture import draw_floor

FLOORS = {
    "kiva100": ("kiva-33x46", lambda: kiva_map(), 100),
    "kiva200": ("kiva-33x46", lambda: kiva_map(), 200),
    "open1000": (
        "open-140x500",
        lambda: sortation_map(140, 500, emitter_every=4, chute_every=8, chute_emitters=True),
        1000,
    ),
}
COLUMNS = (
    "floor",
    "lanes",
    "engine",
    "robots",
    "tasks",
    "outcome",
    "makespan",
    "tasks/step",
    "goals/step",
    "conflicts",
    "collisions",
    "teleports",
    "brakes",
    "deadlocks",
    "wall s",
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--floors", default="kiva100,kiva200,open1000", help="floors to run ('' for none)"
    )
    parser.add_argument("--engines", default="discrete,sumo")
    parser.add_argument("--lanes", default="1,2", help="lanes per map cell to run (1 and/or 2)")
    parser.add_argument("--tasks-per-robot", type=float, default=5.0)
    parser.add_argument(
        "--rate",
        type=float,
        default=0.05,
        help="tasks published per step per robot (default 0.05: saturating)",
    )
    parser.add_argument("--level", type=int, default=1, help="uncertainty level (default 1)")
    parser.add_argument(
        "--out",
        default="bench-floors",
        help="folder for maps, scenarios, pictures (default ./bench-floors)",
    )
    parser.add_argument(
        "--aisles",
        default="64,124,248",
        help="sizes of the square aisle maps whose import is timed ('' for none)",
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.aisles:
        _import_costs([int(n) for n in args.aisles.split(",")], out)
    rows = []
    for key in filter(None, args.floors.split(",")):
        map_name, draw, robots = FLOORS[key]
        map_path = out / f"{map_name}.map"
        map_path.write_text(draw(), encoding="utf-8")
        for lanes in (int(x) for x in args.lanes.split(",")):
            scenario_path = out / f"{map_name}-lanes{lanes}-r{robots}.toml"
            report = import_map(
                map_path, robots=robots, lanes_per_cell=lanes, scenario_path=scenario_path
            )
            scenario_path.write_text(report.scenario_toml, encoding="utf-8")
            print(f"$ whsumo import {map_path} --robots {robots} --lanes-per-cell {lanes}")
            print(report.summary(), flush=True)
            picture = out / f"{map_name}-lanes{lanes}.png"
            if not picture.exists():
                started = time.perf_counter()
                draw_floor(report.layout, picture)
                print(f"  picture: {picture} ({time.perf_counter() - started:.1f} s)")
            tasks = int(args.tasks_per_robot * robots)
            scenario = report.scenario.with_overrides(
                tasks={"count": tasks, "frequency": args.rate * robots},
                uncertainty={"level": args.level},
                sim={"max_steps": 40 * tasks},
                seed=1,
            )
            started = time.perf_counter()
            validate_layout(build_layout(scenario), scenario)
            print(f"  validated in {time.perf_counter() - started:.2f} s", flush=True)
            for engine in args.engines.split(","):
                rows.append(_run(key, lanes, engine, scenario))
                _table(rows[-1:])
    print()
    _table(rows)
    return 0 if all(r["outcome"] == "finished" and r["deadlocks"] == 0 for r in rows) else 1


def _import_costs(sizes: list[int], out: Path) -> None:
    """Import aisle maps of growing size; print wall and CPU seconds per size."""
    print("| aisle map | cells | junctions | import wall s | import CPU s | CPU s per 1000 cells |")
    print("|---|---|---|---|---|---|")
    for n in sizes:
        map_path = out / f"aisles-{n}x{n}.map"
        map_path.write_text(aisle_map(n, n), encoding="utf-8")
        started, cpu = time.perf_counter(), _cpu_seconds()
        report = import_map(map_path, robots=4)
        wall, cpu = time.perf_counter() - started, _cpu_seconds() - cpu
        print(
            f"| {n} x {n} | {report.cells} | {report.junctions} | {wall:.2f} | {cpu:.2f} | "
            f"{1000 * cpu / report.cells:.3f} |",
            flush=True,
        )
    print()


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _run(key: str, lanes: int, engine: str, scenario) -> dict:
    started = time.perf_counter()
    result = run(scenario, engine=engine)
    s = result.summary
    steps = max(1, s.makespan or len(result.steps))
    goals = sum(1 for t in result.tasks if t.get("picked") not in (None, "")) + sum(
        1 for t in result.tasks if t.get("finished") not in (None, "")
    )
    return {
        "floor": key,
        "lanes": lanes,
        "engine": engine,
        "robots": scenario.fleet.robots,
        "tasks": scenario.tasks.count,
        "outcome": s.outcome,
        "makespan": s.makespan,
        "tasks/step": s.tasks_finished / steps,
        "goals/step": goals / steps,
        "conflicts": s.conflicts,
        "collisions": "-" if s.collisions is None else s.collisions,
        "teleports": "-" if s.teleports is None else s.teleports,
        "brakes": "-" if s.emergency_brakes is None else s.emergency_brakes,
        "deadlocks": s.deadlocks,
        "wall s": time.perf_counter() - started,
    }


def _table(rows: list[dict]) -> None:
    def cell(value) -> str:
        return (
            f"{value:.3f}"
            if isinstance(value, float) and value < 100
            else (f"{value:.0f}" if isinstance(value, float) else str(value))
        )

    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for row in rows:
        print("| " + " | ".join(cell(row[c]) for c in COLUMNS) + " |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
