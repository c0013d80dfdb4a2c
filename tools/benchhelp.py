"""What the benchmarks share: the paper's warehouse scaled to a fleet size, one fresh process per
size (so each size's peak memory is its own), and the cost exponent fitted over the sizes."""

from __future__ import annotations

import json
import math
import re
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER_ROBOTS = 1008


def scaled(robots: int):
    """The paper scenario scaled to `robots` (floor area, station blocks, fleet and task
    frequency proportional: the load per robot stays the paper's)."""
    from whsumo.config import load_scenario

    base = load_scenario(ROOT / "scenarios" / "paper.toml")
    factor = robots / PAPER_ROBOTS
    side = math.sqrt(factor)
    layout = base.layout
    blocks = {
        kind: {"blocks": max(1, math.ceil(getattr(layout, kind).blocks * factor))}
        for kind in ("robot", "task", "working")
    }
    return base.with_overrides(
        layout={"floor_m": [layout.floor_m[0] * side, layout.floor_m[1] * side], **blocks},
        fleet={"robots": robots, "start": "spread"},
        tasks={"count": 10**6, "frequency": base.tasks.frequency * factor},
        uncertainty={"level": 1},
    )


def peak_memory_mib() -> float:
    """This process's peak resident memory (MiB; Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def in_fresh_process(tool: Path, size: int, args: list[str]) -> dict:
    """Run `tool --one SIZE args` in a new interpreter and return the JSON line it prints."""
    done = subprocess.run(
        [sys.executable, str(tool), "--one", str(size), *args], capture_output=True, text=True
    )
    if done.returncode != 0:
        raise SystemExit(f"{tool.name} at {size} robots failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def exponent(sizes: list[int], values: list[float]) -> float:
    """b of values ~ a * sizes**b, least squares in log-log."""
    return float(np.polyfit(np.log(sizes), np.log(values), 1)[0])


# The safety columns of the benchmarks' tables (bench_field, bench_stress), and their values.
SAFETY_COLUMNS = (
    ("collisions", "{:>10}"),
    ("sumo_coll", "{:>9}"),
    ("planner_err", "{:>11}"),
    ("safety_stops", "{:>12}"),
    ("deadlocked", "{:>10}"),
    ("outcome", "{:<10}"),
)


def safety_values(summary) -> dict:
    """One run's `SAFETY_COLUMNS` from its summary: the monitor's collisions, SUMO's own
    (None in the lock-step world), planner errors, onboard stops, deadlocked robots, outcome."""
    return {
        "collisions": summary.collisions,
        "sumo_coll": summary.sumo_collisions,
        "planner_err": summary.planner_errors,
        "safety_stops": summary.safety_stops,
        "deadlocked": len(summary.deadlocked_robots or []),
        "outcome": summary.outcome,
    }


def table_row(columns: tuple[tuple[str, str], ...], values: dict) -> str:
    """One row of a benchmark's table: each (name, format) column of `values`, "n/a" where a
    value is None (in the column's width)."""
    cells = []
    for name, fmt in columns:
        value = values.get(name)
        plain = re.sub(r"\.\d+f", "", fmt)
        cells.append(plain.format("n/a") if value is None else fmt.format(value))
    return " ".join(cells)


def table_header(columns: tuple[tuple[str, str], ...]) -> str:
    """The header line of a benchmark's table: the column names in the columns' widths."""
    return " ".join(re.sub(r"\.\d+f", "", fmt).format(name) for name, fmt in columns)
