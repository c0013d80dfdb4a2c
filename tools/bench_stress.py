"""Benchmark: safety and throughput under faults, on the paper floor and a map floor, both worlds.

The stress matrix of the execution layer. Every fault set below runs on two floors, in each
world (`--engines`), one run each in a fresh process (seed `--seed`), and prints one row:

- faults: the paper's uncertainty levels 0-5 (f_m of the robots delayed one step each step;
  one link lost a step, each offline robot back with probability f_c); the League of Robot
  Runners' delay model of its example problems (a delay starts on a robot with probability
  0.02 per step and lasts a gaussian 3 +/- 1.4 steps, no link loss) at 1x, 3x and 10x that
  rate; and link loss at twice level 5 (level 5's delays, f_c halved: twice as many robots
  offline on average);
- floors: "paper", the paper's warehouse (1008 robots) with `--tasks` tasks; "map", a
  Kiva-style fulfilment floor drawn by `whsumo.layout.mapgen.kiva_map` (33 x 46 cells, two-way)
  with RHCR's kiva task model and `--map-robots` robots for `--map-steps` steps.

Columns: floor, world, faults, robots, steps, tasks finished (paper) or goals reached (map),
throughput (tasks or goals per step), the independent monitor's collisions, SUMO's own
collisions, planner errors, safety stops (moves the robots' own avoidance refused; n/a in
SUMO), deadlocked robots, the outcome, and the run's wall and CPU seconds.

    python tools/bench_stress.py [--floors paper,map] [--engines discrete,sumo]
                                 [--faults all|L0,L1,...,lorr1x,lorr3x,lorr10x,links2x]
                                 [--tasks 300] [--map-robots 100] [--map-steps 500]
                                 [--seed 1] [--execute] [--json]

`--execute` runs the SUMO world of the paper floor (one-way) through the strict executor
(`sim.execute`); its rows say "sumo+ex".
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchhelp import SAFETY_COLUMNS, safety_values, table_header, table_row  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

LORR_DELAYS = {  # the League's example problems: bernoulli, gaussian over 1-5 steps
    "model": "bernoulli",
    "delay_duration": "gaussian",
    "delay_mean": 3.0,
    "delay_sd": 1.4,
}
LORR_P = 0.02
FAULTS: dict[str, dict] = {
    **{f"L{level}": {"level": level} for level in range(6)},
    **{f"lorr{k}x": {"level": 0, **LORR_DELAYS, "delay_p": LORR_P * k} for k in (1, 3, 10)},
    "links2x": {"level": 5, "fc": 0.05},  # level 5's f_m 0.03, f_c 0.1 halved
}

COLUMNS = (
    ("floor", "{:<6}"),
    ("world", "{:<8}"),
    ("faults", "{:<8}"),
    ("robots", "{:>6}"),
    ("steps", "{:>6}"),
    ("done", "{:>6}"),
    ("per_step", "{:>8.3f}"),
    *SAFETY_COLUMNS,
    ("wall_s", "{:>7.1f}"),
    ("cpu_s", "{:>7.1f}"),
)


def scenario_of(floor: str, faults: str, args: argparse.Namespace, tmp: Path):
    """The scenario of one row: `floor` ("paper" or "map") under the fault set `faults`."""
    from whsumo.config import load_scenario
    from whsumo.layout.mapgen import kiva_map
    from whsumo.layout.mapimport import import_map

    if floor == "paper":
        scenario = load_scenario(ROOT / "scenarios" / "paper.toml").with_overrides(
            tasks={"count": args.tasks}
        )
    else:
        path = tmp / "kiva.map"
        path.write_text(kiva_map(), encoding="utf-8")
        report = import_map(
            path,
            robots=args.map_robots,
            scenario_path=tmp / "kiva.toml",
            floor="two-way",
            task_model="kiva",
        )
        scenario = report.scenario.with_overrides(sim={"max_steps": args.map_steps})
    scenario = scenario.with_overrides(seed=args.seed, uncertainty=FAULTS[faults])
    return scenario.with_overrides(sim={"execute": True}) if args.execute else scenario


def measure(floor: str, engine: str, faults: str, args: argparse.Namespace) -> dict:
    """One run in this process: the row of the table."""
    from whsumo.api import run

    with tempfile.TemporaryDirectory() as tmp:
        scenario = scenario_of(floor, faults, args, Path(tmp))
        started, cpu = time.perf_counter(), time.process_time()
        result = run(scenario, engine, out_dir=Path(tmp) / "run", trajectory=False)
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    s = result.summary
    done = s.tasks_finished if floor == "paper" else (s.goals or 0)
    return {
        "floor": floor,
        "world": f"{engine}+ex"
        if args.execute and engine == "sumo" and floor == "paper"
        else engine,
        "faults": faults,
        "robots": scenario.fleet.robots,
        "steps": s.steps,
        "done": done,
        "per_step": done / max(1, s.steps),
        "makespan": s.makespan,
        **safety_values(s),
        "wall_s": wall,
        "cpu_s": cpu,
    }


def one(args: argparse.Namespace, floor: str, engine: str, faults: str) -> None:
    """One run in a fresh process: its row (and JSON), or what went wrong."""
    command = [
        sys.executable,
        __file__,
        "--one",
        f"{floor},{engine},{faults}",
        *("--tasks", str(args.tasks), "--seed", str(args.seed)),
        *("--map-robots", str(args.map_robots), "--map-steps", str(args.map_steps)),
        *(["--execute"] if args.execute else []),
    ]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        print(f"{floor} {engine} {faults}: failed\n{done.stderr[-2000:]}", flush=True)
        return
    values = json.loads(done.stdout.strip().splitlines()[-1])
    print(table_row(COLUMNS, values), flush=True)
    if args.json:
        print(json.dumps(values), flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--floors", default="paper,map", help="paper, map or both")
    parser.add_argument("--engines", default="discrete,sumo", help="discrete, sumo or both")
    parser.add_argument("--faults", default="all", help=f"all, or some of {','.join(FAULTS)}")
    parser.add_argument("--tasks", type=int, default=300, help="tasks on the paper floor")
    parser.add_argument("--map-robots", type=int, default=100, help="robots on the map floor")
    parser.add_argument("--map-steps", type=int, default=500, help="steps on the map floor")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--execute", action="store_true", help="SUMO world through the strict executor"
    )
    parser.add_argument("--json", action="store_true", help="also print each row as JSON")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # FLOOR,ENGINE,FAULTS here
    args = parser.parse_args()
    if args.one:
        floor, engine, faults = args.one.split(",")
        print(json.dumps(measure(floor, engine, faults, args)))
        return 0
    fault_sets = list(FAULTS) if args.faults == "all" else args.faults.split(",")
    unknown = [f for f in fault_sets if f not in FAULTS]
    if unknown:
        parser.error(f"--faults: unknown {', '.join(unknown)} (known: {', '.join(FAULTS)})")
    print(table_header(COLUMNS))
    for floor in args.floors.split(","):
        for engine in args.engines.split(","):
            for faults in fault_sets:
                one(args, floor, engine, faults)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
