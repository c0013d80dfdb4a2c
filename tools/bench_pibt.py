"""Benchmark: the PIBT joint planner's cost per step and throughput on a large two-way floor.

By default the floor is built here: a warehouse of 140 x 500 cells, shelf blocks of 2 x 10
cells framed by 1-wide aisles, a free border (29,500 free cells). With `--map` it is a grid map
file of the caller's (`.`, `E`, `S` and the other non-wall symbols free; `@`, `T`, `O` walls).
`--robots` robots start on distinct random free cells, each with a random goal, and get a new
random goal on arrival (seeded numpy Generators, one per stream); `--steps` lifelong PIBT
steps, positions updated from the planner's answer (the guarantees are checked every step).
Printed: robots, steps, goals reached, goals per step (overall and over the second half: the
robots start far from their first goals), CPU and wall ms per step (the first step apart: it
computes a distance table for every goal and may compile), the distance-table cache's size,
hits and misses, and the peak memory. `--against` is a crisscross guidance: rows and columns
get alternating preferred directions, and a move against them costs that many moves in the
distance tables (`--aisles`: by `alternate_aisles`, neighbouring one-cell aisles opposite
ways, as `pibt-guided` has them). `--goals endpoints` draws the goals from a map's endpoint
cells only (the symbols whsumo reads as task or working cells: a League map's `S` and `E`,
where whsumo's random errands go) instead of every free cell.

    python tools/bench_pibt.py [--robots 10000] [--steps 200] [--seed 1] [--swap] [--against 3]
                               [--aisles] [--map warehouse_large.map] [--goals all|endpoints]
                               [--max-tables N] [--json]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

from whsumo.config import DEFAULT_SYMBOLS
from whsumo.errors import InputError
from whsumo.layout.gridmap import read_map
from whsumo.plan.pibt import PibtPlanner, alternate_aisles, crisscross_costs

WALLS = frozenset("@TO")  # the MovingAI obstacle symbols
ENDPOINTS = frozenset(s for s, meaning in DEFAULT_SYMBOLS.items() if meaning in ("task", "working"))


def synthetic_floor(height: int = 140, width: int = 500) -> np.ndarray:
    """Free cells of a warehouse: 2 x 10 shelf blocks, 1-wide aisles, a 2-cell border."""
    free = np.ones((height, width), dtype=bool)
    for top in range(3, height - 3, 3):
        for left in range(3, width - 11, 11):
            free[top : top + 2, left : left + 10] = False
    return free


def map_floor(path: str) -> np.ndarray:
    """Free cells of a grid map file."""
    grid = read_map(path)
    return np.array([[ch not in WALLS for ch in row] for row in grid.rows], dtype=bool)


def map_endpoints(path: str, free: np.ndarray) -> np.ndarray:
    """The endpoint cells of a grid map file (`ENDPOINTS`), numbered as `grid_csr` numbers
    the free cells."""
    grid = read_map(path)
    symbols = np.array([list(row) for row in grid.rows])[free]
    return np.flatnonzero(np.isin(symbols, sorted(ENDPOINTS)))


def grid_csr(free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Compressed rows of the 4-neighbour moves between free cells (cells numbered row by
    row), both ways."""
    height, width = free.shape
    cell = np.full(free.shape, -1, dtype=np.int64)
    cell[free] = np.arange(int(free.sum()))
    padded = np.full((height + 2, width + 2), -1, dtype=np.int64)
    padded[1:-1, 1:-1] = cell
    rows, cols = np.nonzero(free)
    neighbours = np.stack(
        [padded[rows + 1 + dr, cols + 1 + dc] for dr, dc in ((-1, 0), (0, -1), (0, 1), (1, 0))],
        axis=1,
    )
    counts = (neighbours >= 0).sum(axis=1)
    indptr = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    return indptr, neighbours[neighbours >= 0]


def run(
    free: np.ndarray,
    robots: int,
    steps: int,
    seed: int,
    swap: bool,
    max_tables: int,
    against: float = 1.0,
    goal_cells: np.ndarray | None = None,
    aisles: bool = False,
):
    indptr, indices = grid_csr(free)
    rows, cols = np.nonzero(free)
    if aisles:
        rows, cols = alternate_aisles(rows, cols)
    costs = crisscross_costs(rows, cols, indptr, indices, against) if against != 1.0 else None
    n_cells = indptr.size - 1
    start_rng, tie_rng, task_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    pos = start_rng.choice(n_cells, robots, replace=False)
    pool = np.arange(n_cells) if goal_cells is None else goal_cells
    goals = pool[task_rng.integers(0, pool.size, robots)]
    planner = PibtPlanner(
        indptr, indices, max_tables=max_tables, rng=tie_rng, swap=swap, costs=costs
    )
    reached = 0
    reached_late = 0  # in the second half: nearer the steady state than from the start
    cpu, wall = [], []
    for step in range(steps):
        c0, w0 = time.process_time(), time.perf_counter()
        nxt = planner.plan(pos, goals)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        check(indptr, indices, pos, nxt)
        pos = nxt
        arrived = np.flatnonzero(pos == goals)
        reached += arrived.size
        reached_late += arrived.size if step >= steps // 2 else 0
        goals[arrived] = pool[task_rng.integers(0, pool.size, arrived.size)]
    later = slice(1, None) if steps > 1 else slice(None)
    tables = planner.tables
    assert tables is not None  # made by the first plan
    return {
        "cells": n_cells,
        "robots": robots,
        "steps": steps,
        "swap": swap,
        "against": against,
        "aisles": aisles,
        "goal_cells": int(pool.size),
        "goals": reached,
        "goals_per_step": reached / steps,
        "goals_per_step_late": reached_late / (steps - steps // 2),
        "first_step_cpu_ms": 1000 * cpu[0],
        "cpu_ms_per_step": 1000 * float(np.mean(cpu[later])),
        "wall_ms_per_step": 1000 * float(np.mean(wall[later])),
        "max_wall_ms": 1000 * float(np.max(wall[later])),
        "tables": tables.size,
        "table_hits": tables.hits,
        "table_misses": tables.misses,
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def check(indptr: np.ndarray, indices: np.ndarray, pos: np.ndarray, nxt: np.ndarray) -> None:
    """The step's guarantees, vectorised: one robot per cell, moves along edges, no swaps."""
    if np.unique(nxt).size != nxt.size:
        raise SystemExit("PIBT put two robots in one cell")
    moved = nxt != pos
    for a in np.flatnonzero(moved):
        if nxt[a] not in indices[indptr[pos[a]] : indptr[pos[a] + 1]]:
            raise SystemExit(f"PIBT moved robot {a} along no edge")
    robot_at = dict(zip(pos[moved].tolist(), np.flatnonzero(moved).tolist(), strict=True))
    for a in np.flatnonzero(moved):
        b = robot_at.get(int(nxt[a]))
        if b is not None and nxt[b] == pos[a]:
            raise SystemExit(f"PIBT swapped robots {a} and {b}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--swap", action="store_true", help="PIBT's corridor swap operation")
    parser.add_argument(
        "--against",
        type=float,
        default=1.0,
        help="guidance: a move against its row's or column's direction costs this many moves",
    )
    parser.add_argument(
        "--aisles",
        action="store_true",
        help="with --against: neighbouring one-cell aisles opposite ways (as pibt-guided)",
    )
    parser.add_argument("--map", help="a grid map file instead of the built-in warehouse")
    parser.add_argument(
        "--goals",
        choices=("all", "endpoints"),
        default="all",
        help="goals from every free cell, or a map's endpoint cells only (task, working)",
    )
    parser.add_argument("--max-tables", type=int, help="distance tables kept (robots + 2048)")
    parser.add_argument("--json", action="store_true", help="one JSON line instead of text")
    args = parser.parse_args(argv)
    if args.goals == "endpoints" and not args.map:
        print(
            "--goals endpoints needs --map (the built-in floor has no endpoints)", file=sys.stderr
        )
        return 2
    try:
        free = map_floor(args.map) if args.map else synthetic_floor()
        goal_cells = map_endpoints(args.map, free) if args.goals == "endpoints" else None
    except InputError as err:
        print(err, file=sys.stderr)
        return 2
    if goal_cells is not None and goal_cells.size == 0:
        print(f"{args.map}: no endpoint cells ({', '.join(sorted(ENDPOINTS))})", file=sys.stderr)
        return 2
    if not 0 < args.robots < free.sum() or args.steps < 1:
        print(
            f"--robots must lie in 1..{free.sum() - 1} (free cells - 1), --steps >= 1",
            file=sys.stderr,
        )
        return 2
    max_tables = args.max_tables or args.robots + 2048
    if max_tables < args.robots:
        print(f"--max-tables must be at least --robots ({args.robots})", file=sys.stderr)
        return 2
    result = run(
        free,
        args.robots,
        args.steps,
        args.seed,
        args.swap,
        max_tables,
        args.against,
        goal_cells,
        args.aisles,
    )
    result["floor"] = Path(args.map).name if args.map else "synthetic 140 x 500"
    if args.json:
        print(json.dumps(result))
        return 0
    for key, value in result.items():
        print(f"{key:>18}: {value:.2f}" if isinstance(value, float) else f"{key:>18}: {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
