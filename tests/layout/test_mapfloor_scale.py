"""Map floors at scale: the one-pass `_open_junctions` builds the very floor the scan per
junction it replaced built (the reference below is that scan, kept verbatim), on maps with
junctions of one cell and of several."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import networkx as nx
import pytest
from maphelp import DIRECTED, KIVA, SORTATION, map_scenario, write_map

from whsumo.layout import build_layout, mapfloor
from whsumo.layout.mapgen import aisle_map


def scan_per_junction(junctions, moves):
    """`_open_junctions` as it was: every junction scans every move (quadratic)."""
    group = mapfloor._groups(junctions, list(moves))
    members = defaultdict(list)
    for p, g in group.items():
        members[g].append(p)
    extra = set()
    for cells in members.values():
        if len(cells) < 2:
            continue
        inside = set(cells)
        graph = nx.DiGraph()
        graph.add_nodes_from(cells)
        graph.add_edges_from((a, b) for a, b in moves if a in inside and b in inside)
        entries = {b for a, b in moves if b in inside and a not in inside}
        exits = {a for a, b in moves if a in inside and b not in inside}
        if all(x in nx.descendants(graph, e) | {e} for e in entries for x in exits):
            continue
        extra |= {(b, a) for a, b in graph.edges}
    return extra


def floor_facts(layout) -> tuple:
    """Everything a floor is, in the order it was built (move order included)."""
    return (
        layout.x.tolist(),
        layout.y.tolist(),
        layout.kind.tolist(),
        list(layout.graph.edges),
        layout.stations,
        layout.junctions,
        layout.links,
        [(s.cells, s.entryways) for s in layout.sectors],
    )


MAPS = {  # map, layout keys
    "aisles-2": (aisle_map(26, 38), {}),
    "aisles-3": (aisle_map(31, 31, block=3, aisle=3), {}),
    "aisles-2-tall": (aisle_map(50, 30, block=5), {"robot_stations": "free"}),
    "kiva": (KIVA, {}),
    "sortation": (SORTATION, {"robot_stations": "free"}),
    "directed": (DIRECTED, {}),
}


@pytest.mark.parametrize("name", sorted(MAPS))
def test_one_pass_builds_the_floor_the_scan_built(tmp_path: Path, monkeypatch, name) -> None:
    text, layout = MAPS[name]
    scenario = map_scenario(write_map(tmp_path, text), robots=2, **layout)
    fast = build_layout(scenario)
    opened, one_pass = [], mapfloor._open_junctions

    def reference(junctions, moves):
        extra = scan_per_junction(junctions, moves)
        opened.append(extra)
        assert one_pass(junctions, moves) == extra
        return extra

    monkeypatch.setattr(mapfloor, "_open_junctions", reference)
    slow = build_layout(scenario)
    assert opened, "the map floor no longer opens junctions"
    assert floor_facts(fast) == floor_facts(slow)
    if name.startswith("aisles"):  # two-cell aisles cross in junctions of several cells
        assert any(len(j.cells) > 1 for j in fast.junctions)
        assert opened[0], "no junction was opened: the test would not tell the two apart"
