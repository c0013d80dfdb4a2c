"""Helpers of the task model tests: a two-way floor built by hand from a picture (the shape
`TwoWayLayout` gives: one cell per free map cell, moves both ways between 4-neighbours, no
bays, stations with cell == access, the LoRR location maps), and scenarios to run on it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from whsumo.config import Scenario, parse_scenario
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind, Station
from whsumo.plan.joint import JointFloor

KINDS = {"r": "robot", "e": "task", "w": "working"}


def two_way_floor(rows: list[str], name: str = "two-way") -> Layout:
    """A two-way floor of the picture `rows` (row 0 first): `@` walls, `.` free, `r` robot
    homes, `e` task cells, `w` working cells; one sector."""
    height, width = len(rows), len(rows[0])
    xy: list[tuple[int, int]] = []
    location: list[int] = []
    for row, line in enumerate(rows):
        for col, symbol in enumerate(line):
            if symbol != "@":
                xy.append((col, height - 1 - row))
                location.append(row * width + col)
    cell_at = {p: i for i, p in enumerate(xy)}
    moves = []
    for i, (x, y) in enumerate(xy):
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            j = cell_at.get((x + dx, y + dy))
            if j is not None:
                moves.append((i, j))
    stations = []
    counts = dict.fromkeys(KINDS.values(), 0)
    for i, loc in enumerate(location):
        symbol = rows[loc // width][loc % width]
        kind = KINDS.get(symbol)
        if kind is not None:
            row, col = divmod(loc, width)
            stations.append(Station(f"{row}:{col}", kind, counts[kind], kind, i, i))
            counts[kind] += 1
    layout = Layout(
        cell_m=1.0,
        size_cells=(width, height),
        xy=xy,
        kinds=[CellKind.LANE] * len(xy),
        moves=moves,
        stations=stations,
        junctions=[],
        links=[],
        sector_of=[0] * len(xy),
        name=name,
    )
    layout.map_height, layout.map_width = height, width
    layout.cell_of_location = {loc: i for i, loc in enumerate(location)}
    layout.location_of_cell = np.array(location, dtype=np.int64)
    layout.goal_cells = tuple(s.cell for s in stations if s.kind in ("task", "working"))
    layout.home_cells = tuple(s.cell for s in stations if s.kind == "robot")
    return layout


def field_scenario(robots: int, source: str = "<memory>", **tasks: Any):
    """A scenario of `robots` robots with the given `[tasks]` keys, no faults."""
    max_steps = tasks.pop("max_steps", 400)
    raw = {
        "name": "field",
        "fleet": {"robots": robots},
        "tasks": tasks,
        "uncertainty": {"level": 0},
        "sim": {"max_steps": max_steps},
    }
    return parse_scenario(raw, source=source)


def grid_of_aisles(blocks_across: int, blocks_down: int) -> list[str]:
    """The League's warehouse_small in little: 3 x 2 shelf blocks between one-cell-wide aisles,
    task cells (e) in the aisles beside them."""
    width, height = 1 + 4 * blocks_across, 1 + 3 * blocks_down
    return [
        "".join(
            ("e" if y % 3 == 0 and x % 4 == 2 else ".") if y % 3 == 0 or x % 4 == 0 else "@"
            for x in range(width)
        )
        for y in range(height)
    ]


def aisles_scenario(
    tmp_path: Path,
    rows: list[str],
    robots: int,
    *,
    seed: int = 1,
    level: int = 0,
    tasks: int = 40,
    planner: dict[str, Any] | None = None,
    **extra: Any,
) -> Scenario:
    """Errands on the two-way floor of the picture `rows` (`e` task cells): `robots` robots,
    `tasks` one-errand tasks revealed one per robot, 1500 steps at most."""
    path = tmp_path / "aisles.map"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    raw = {
        "name": "aisles",
        "seed": seed,
        "layout": {
            "generator": "map",
            "map": str(path),
            "floor": "two-way",
            "symbols": {"e": "task", ".": "travel"},
        },
        "fleet": {"robots": robots},
        "tasks": {"model": "errands", "count": tasks, "errands": 1, "reveal": 1.0},
        "uncertainty": {"level": level},
        "sim": {"max_steps": 1500},
        "planner": {"deadlock_steps": 200, **(planner or {})},
        **extra,
    }
    return parse_scenario(raw, source=str(tmp_path / "aisles.toml"))


def step_checked(floor: JointFloor, before: np.ndarray, after: np.ndarray) -> None:
    """One joint step: no two robots in one cell, every move along an edge or a wait, no swap."""
    assert np.unique(after).size == after.size
    where = {c: r for r, c in enumerate(before.tolist())}
    for robot, (a, b) in enumerate(zip(before.tolist(), after.tolist(), strict=True)):
        if a != b:
            assert b in floor.indices[floor.indptr[a] : floor.indptr[a + 1]], (robot, a, b)
            other = where.get(b)
            assert other is None or after[other] != a, f"robots {robot} and {other} swap"
