"""SUMO exports of floors read from maps: one-way lanes centred on their cells, bent links,
one-cell and grouped junctions. Every export loads in sumo, every cell centre lies on its lane,
and every turn the floor allows inside a junction is a SUMO connection."""

from __future__ import annotations

import sys
from pathlib import Path

import networkx as nx
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "layout"))
from exporthelp import run_sumo  # noqa: E402
from maphelp import DIRECTED, KIVA, SORTATION, THROUGH, map_scenario, write_map  # noqa: E402

from whsumo.layout import build_layout  # noqa: E402
from whsumo.net import export_scenario  # noqa: E402
from whsumo.net.ids import edge_id  # noqa: E402
from whsumo.net.plainxml import link_geometry  # noqa: E402

FLOORS = [
    ("kiva", KIVA, 1, {}),
    ("kiva2", KIVA, 2, {}),
    ("sortation", SORTATION, 1, {"robot_stations": "free"}),
    ("sortation2", SORTATION, 2, {"robot_stations": "free"}),
    ("directed", DIRECTED, 1, {}),
    ("through", THROUGH, 1, {}),
]


def missing_connections(layout, net) -> list[tuple[int, int, int]]:
    """(junction, link in, link out) for each turn the floor allows that SUMO lacks."""
    have = {(e.getID(), c.getID()) for e in net.getEdges() for c in e.getOutgoing()}
    missing = []
    for junction in layout.junctions:
        inside = layout.graph.subgraph(junction.cells)
        ins = [link for link in layout.links if link.to_junction == junction.id]
        outs = [link for link in layout.links if link.from_junction == junction.id]
        for a in ins:
            reach = nx.descendants(inside, a.entry_cell) | {a.entry_cell}
            for b in outs:
                if b.exit_cell in reach and (edge_id(a.id), edge_id(b.id)) not in have:
                    missing.append((junction.id, a.id, b.id))
    return missing


@pytest.mark.sumo
@pytest.mark.parametrize(("name", "text", "lanes", "layout"), FLOORS, ids=[f[0] for f in FLOORS])
def test_map_floor_exports_load_in_sumo(
    tmp_path: Path, name: str, text: str, lanes: int, layout: dict
) -> None:
    import sumolib

    scenario = map_scenario(
        write_map(tmp_path, text, f"{name}.map"), robots=3, lanes_per_cell=lanes, **layout
    )
    floor = build_layout(scenario)
    result = export_scenario(scenario, tmp_path / "out", layout=floor)  # cell map checked
    net = sumolib.net.readNet(str(result.net_file), withInternal=True)
    assert (result.edges, result.junctions) == (len(floor.links), len(floor.junctions))
    assert missing_connections(floor, net) == []
    done = run_sumo(result.sumocfg, "--end", "3")
    assert done.returncode == 0, done.stderr[-2000:]


def test_one_way_lanes_are_centred_and_bends_get_shapes(tmp_path: Path) -> None:
    floor = build_layout(map_scenario(write_map(tmp_path, KIVA), robots=3))
    kinds = {}
    for link in floor.links:
        geometry = link_geometry(floor, link)
        kinds[tuple(sorted(geometry))] = kinds.get(tuple(sorted(geometry)), 0) + 1
        assert geometry.get("spreadType") == "center"  # a one-way aisle: on its cells
    assert set(kinds) == {("spreadType",), ("shape", "spreadType")}  # straight and bent


def test_two_lane_streets_keep_the_generated_geometry(tmp_path: Path) -> None:
    floor = build_layout(map_scenario(write_map(tmp_path, KIVA), robots=3, lanes_per_cell=2))
    straight = [link for link in floor.links if not link_geometry(floor, link)]
    assert len(straight) > len(floor.links) / 2  # right of the node-to-node line
