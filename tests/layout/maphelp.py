"""Helpers of the map floor tests (imported by name: tests/ is not a package): small maps of each
kind, a scenario for a map file, and the one helper that runs a floor in an engine."""

from __future__ import annotations

from pathlib import Path

import networkx as nx

from whsumo.api import Summary, run
from whsumo.config import Scenario, parse_scenario
from whsumo.layout import CellKind, Layout
from whsumo.layout.mapgen import kiva_map, sortation_map

# A Kiva-style fulfilment floor: pods with pick faces on both sides, one-cell aisles, robot
# homes at the sides, working stations in the side walls (13 x 19).
KIVA = kiva_map(pod_rows=3, left=4, right=4, home_blocks=1)

# An open sortation-style floor: emitters in the side walls, chutes with service points.
SORTATION = sortation_map(height=14, width=26, emitter_every=4, chute_every=8)

# Lane directions drawn on the map: two loops sharing a northbound middle aisle.
DIRECTED = """\
@@@@@@@@@@@@@@
@.>>>>.>>>>>.@
@^tttt^tttttv@
@^@@@@^@@@@@v@
@^wwww^rrrrrv@
@.<<<<.<<<<<.@
@@@@@@@@@@@@@@
"""

# Pick faces as the only way through: a one-cell aisle of service points between pods.
THROUGH = """\
@@@@@@@@@@@@
@..........@
@.@@@@@@@@.@
@.SSSSSSSS.@
@.@@@@@@@@.@
@..rrrrEE..@
@@@@@@@@@@@@
"""


def write_map(tmp_path: Path, text: str, name: str = "floor.map") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def map_scenario(
    path: Path | str, robots: int = 4, lanes_per_cell: int = 1, tasks: int = 12, **layout
) -> Scenario:
    """A scenario on map `path` with robots sized to the floor's cells."""
    cell = 1.0 / lanes_per_cell
    raw = {
        "name": Path(path).stem,
        "seed": 3,
        "layout": {
            "generator": "map",
            "map": str(path),
            "lanes_per_cell": lanes_per_cell,
            **layout,
        },
        "fleet": {"robots": robots},
        "tasks": {"count": tasks, "frequency": 0.5},
        "robot": {
            "length_m": 0.8 * cell,
            "width_m": 0.6 * cell,
            "max_speed": cell,
            "accel": cell,
            "decel": 1.5 * cell,
        },
        "uncertainty": {"level": 1},
        "sim": {"max_steps": 3000},
        "planner": {"deadlock_steps": 200},
    }
    return parse_scenario(raw, source="<test>")


def assert_floor_model(layout: Layout) -> None:
    """What the planner and the SUMO export assume of any floor: stations are dead-end bays off
    one lane cell, lane cells are chains (one way in, one way on), links cover every lane cell,
    and every road cell reaches every other."""
    bays = layout.kind == CellKind.BAY
    for s in layout.stations:
        assert layout.kind[s.cell] == CellKind.BAY
        assert layout.kind[s.access] == CellKind.LANE, s
        assert list(layout.graph.in_edges(s.cell)) == [(s.access, s.cell)]
        assert list(layout.graph.out_edges(s.cell)) == [(s.cell, s.access)]
    covered = [c for link in layout.links for c in link.cells]
    assert len(covered) == len(set(covered))
    for cell in range(layout.n_cells):
        if layout.kind[cell] != CellKind.LANE:
            continue
        assert len([v for v in layout.graph.successors(cell) if not bays[v]]) == 1
        assert len([u for u in layout.graph.predecessors(cell) if not bays[u]]) == 1
    assert set(covered) == {c for c in range(layout.n_cells) if layout.kind[c] == CellKind.LANE}
    for link in layout.links:
        assert link.from_junction != link.to_junction or len(layout.junctions) == 1
    assert nx.is_strongly_connected(layout.road_graph())


def run_floor(scenario: Scenario, engine: str) -> Summary:
    """Run `scenario` on `engine` and return its summary."""
    return run(scenario, engine=engine).summary
