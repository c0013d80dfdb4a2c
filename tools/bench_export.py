"""Benchmark of the SUMO export: time to export a scenario (default: paper), its SUMO edge and
junction counts, and the time sumo needs to load it and run one second.

    python tools/bench_export.py [SCENARIO] [--repeat N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from whsumo.config import load_scenario, shipped_scenario
from whsumo.net import export_scenario, sumo_binary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenario",
        nargs="?",
        default="paper",
        help="scenario file or shipped name (default: paper)",
    )
    parser.add_argument("--repeat", type=int, default=3, help="exports to time (best is shown)")
    args = parser.parse_args(argv)
    path = Path(args.scenario)
    scenario = load_scenario(path if path.suffix == ".toml" else shipped_scenario(args.scenario))
    with tempfile.TemporaryDirectory() as tmp:
        times = []
        for i in range(args.repeat):
            started = time.perf_counter()
            result = export_scenario(scenario, Path(tmp) / f"export{i}")
            times.append(time.perf_counter() - started)
        started = time.perf_counter()
        subprocess.run(
            [str(sumo_binary("sumo")), "-c", str(result.sumocfg), "--end", "1"],
            check=True,
            capture_output=True,
        )
        load = time.perf_counter() - started
    print(
        f"scenario {scenario.name}: export best {min(times):.2f} s, worst {max(times):.2f} s "
        f"({args.repeat} runs)"
    )
    print(
        f"  sumo net: {result.edges} edges, {result.junctions} junctions; "
        f"{result.stations} stations, {result.sectors} sector polygons"
    )
    print(f"  sumo load + 1 s of simulation: {load:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
