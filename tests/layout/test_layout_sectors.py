"""The sector partition and the sector graph of generated floors."""

from __future__ import annotations

from collections import Counter

import networkx as nx
import numpy as np
import pytest

from whsumo.layout import CellKind, Layout


def crossings(layout: Layout) -> Counter:
    counts: Counter = Counter()
    for u, v in layout.graph.edges:
        a, b = int(layout.sector_of[u]), int(layout.sector_of[v])
        if a != b:
            counts[(a, b)] += 1
    return counts


@pytest.fixture(params=["paper", "lab", "paper_x4"])
def floor(request) -> Layout:
    return request.getfixturevalue(request.param)[1]


def test_every_cell_has_a_sector_and_each_sector_one_junction(floor: Layout) -> None:
    assert (floor.sector_of >= 0).all()
    assert len(floor.sectors) == len(floor.junctions)
    for sector in floor.sectors:
        junction = floor.junctions[sector.junction]
        assert set(junction.cells) <= set(sector.cells)
        assert sector.centre == junction.centre
        assert sector.capacity == len(sector.cells) > len(junction.cells)
        assert {int(floor.sector_of[c]) for c in sector.cells} == {sector.id}
    assert sum(len(s.cells) for s in floor.sectors) == floor.n_cells


def test_bays_belong_to_the_sector_of_their_lane(floor: Layout) -> None:
    for station in floor.stations:
        assert floor.sector_of[station.cell] == floor.sector_of[station.access]


def test_sector_graph(floor: Layout) -> None:
    graph = floor.sector_graph()
    assert isinstance(graph, nx.DiGraph)
    assert sorted(graph.nodes) == [s.id for s in floor.sectors]
    assert nx.is_strongly_connected(graph)
    counts = crossings(floor)
    # One move crosses each way between neighbours, and each crossing is one graph edge.
    assert set(counts.values()) == {1}
    assert set(counts) == set(graph.edges)
    for a, b, data in graph.edges(data=True):
        assert graph.has_edge(b, a)
        ca, cb = floor.sectors[a].centre, floor.sectors[b].centre
        assert data["distance"] > 0
        assert data["distance"] == pytest.approx(float(np.hypot(ca[0] - cb[0], ca[1] - cb[1])))
        assert graph[b][a]["distance"] == data["distance"]
        assert floor.graph.has_edge(data["exitway"], data["entryway"])
        assert floor.sector_of[data["exitway"]] == a
        assert floor.sector_of[data["entryway"]] == b
        assert data["exitway"] in floor.sectors[a].exitways
        assert data["entryway"] in floor.sectors[b].entryways
        assert floor.kind[data["entryway"]] != CellKind.BAY


def test_paper_sector_grid(paper) -> None:
    # 12 x 25 junctions, streets 14 m apart east-west (12 bays + 2 lanes) and 4 m north-south.
    layout = paper[1]
    graph = layout.sector_graph()
    assert graph.number_of_nodes() == 300
    assert graph.number_of_edges() == 2 * (11 * 25 + 12 * 24) == len(layout.links)
    assert {round(d, 9) for _, _, d in graph.edges(data="distance")} == {14.0, 4.0}
    degrees = Counter(graph.out_degree(n) for n in graph.nodes)
    assert degrees == {2: 4, 3: 2 * (10 + 23), 4: 10 * 23}


def test_lab_sector_graph_distances_in_metres(lab) -> None:
    layout = lab[1]
    graph = layout.sector_graph()
    # face of 6 cells + 2 lanes = 8 cells = 2.4 m; pod pitch 4 cells = 1.2 m.
    assert {round(d, 9) for _, _, d in graph.edges(data="distance")} == {2.4, 1.2}
