"""Sector-level A*: known detours around heat, first/last-hop restrictions, and costs that
match networkx's Dijkstra on the same weights."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.plan.routing import SectorRouter


def grid3() -> nx.DiGraph:
    """3x3 sectors, ids row by row from the bottom (4 is the centre), 10 m apart, two-way."""
    graph = nx.DiGraph()
    for s in range(9):
        graph.add_node(s, centre=(10.0 * (s % 3), 10.0 * (s // 3)))
    for s in range(9):
        x, y = s % 3, s // 3
        for nx_, ny in ((x + 1, y), (x, y + 1)):
            if nx_ < 3 and ny < 3:
                t = ny * 3 + nx_
                graph.add_edge(s, t, distance=10.0)
                graph.add_edge(t, s, distance=10.0)
    return graph


def heat_on(*sectors: int, value: float = 0.5, n: int = 9) -> np.ndarray:
    heat = np.zeros(n)
    heat[list(sectors)] = value
    return heat


def weight(router: SectorRouter, u: int, v: int) -> float:
    return router.weights[router.edge_index[(u, v)]]


def test_route_goes_around_a_hot_centre():
    router = SectorRouter(grid3(), kh=10.0, kl=50.0)
    router.update(heat_on(4), np.zeros(9))
    path = router.route(3, 5)
    assert path in ([3, 0, 1, 2, 5], [3, 6, 7, 8, 5])
    assert router.cost(path) == pytest.approx(40.0)
    assert weight(router, 3, 4) == pytest.approx(10.0 * (1 + 10 * 0.5))


def test_route_goes_through_the_centre_without_heat_weight():
    router = SectorRouter(grid3(), kh=0.0, kl=50.0)
    router.update(heat_on(4), np.zeros(9))
    assert router.route(3, 5) == [3, 4, 5]
    assert router.cost([3, 4, 5]) == pytest.approx(20.0)


def test_lost_robots_weigh_like_heat_times_kl():
    router = SectorRouter(grid3(), kh=0.0, kl=50.0)
    lost = np.zeros(9)
    lost[4] = 0.1  # 10 * (1 + 50 * 0.1) = 60 into the centre: around (40) is cheaper
    router.update(np.zeros(9), lost)
    assert router.route(3, 5) in ([3, 0, 1, 2, 5], [3, 6, 7, 8, 5])


def test_cost_is_the_sum_of_the_current_weights():
    router = SectorRouter(grid3(), kh=10.0, kl=50.0)
    heat = np.linspace(0.0, 0.8, 9)
    lost = np.linspace(0.1, 0.0, 9)
    router.update(heat, lost)
    path = [0, 1, 4, 7, 8]
    expected = sum(10.0 * (1 + 10 * heat[b] + 50 * lost[b]) for b in path[1:])
    assert router.cost(path) == pytest.approx(expected)


def test_first_hops_restrict_the_first_step():
    router = SectorRouter(grid3(), kh=10.0, kl=50.0)
    assert router.route(4, 5, first_hops=[1]) == [4, 1, 2, 5]


def test_last_hops_may_pass_through_the_target():
    """5 is to be entered from 8; 7 is hot, so 4 -> 5 -> 8 -> 5 beats 4 -> 7 -> 8 -> 5."""
    router = SectorRouter(grid3(), kh=10.0, kl=50.0)
    router.update(heat_on(7, value=1.0), np.zeros(9))
    path = router.route(4, 5, last_hops=[8])
    assert path == [4, 5, 8, 5]
    assert router.cost(path) == pytest.approx(30.0)


def test_route_that_leaves_and_comes_back_to_its_own_sector():
    router = SectorRouter(grid3(), kh=10.0, kl=50.0)
    assert router.route(4, 4) == [4]
    assert router.route(4, 4, first_hops=[1]) == [4, 1, 4]
    # leave east, come back from the west: through the source again is allowed
    path = router.route(4, 4, first_hops=[5], last_hops=[3])
    assert path == [4, 5, 4, 3, 4]
    # ... unless the source is hot: then around the top or bottom
    router.update(heat_on(4, value=1.0), np.zeros(9))
    path = router.route(4, 4, first_hops=[5], last_hops=[3])
    assert path in ([4, 5, 2, 1, 0, 3, 4], [4, 5, 8, 7, 6, 3, 4])


def test_no_path_is_an_error():
    graph = grid3()
    graph.remove_edges_from([(3, 4), (1, 4), (5, 4), (7, 4)])
    router = SectorRouter(graph, kh=10.0, kl=50.0)
    with pytest.raises(ValueError, match="no sector path"):
        router.route(0, 4)


def test_lab_sector_routes_match_dijkstra(lab):
    graph = lab[1].sector_graph()
    router = SectorRouter(graph, kh=10.0, kl=50.0)
    rng = np.random.default_rng(3)
    router.update(rng.random(graph.number_of_nodes()), rng.random(graph.number_of_nodes()) / 5)
    weighted = weighted_copy(router, graph)
    lengths = dict(nx.all_pairs_dijkstra_path_length(weighted))
    for s in graph.nodes:
        for t in graph.nodes:
            path = router.route(s, t)
            assert path[0] == s and path[-1] == t
            assert router.cost(path) == pytest.approx(lengths[s][t])


def weighted_copy(router: SectorRouter, graph: nx.DiGraph) -> nx.DiGraph:
    out = nx.DiGraph()
    out.add_nodes_from(graph.nodes)
    for (u, v), i in router.edge_index.items():
        out.add_edge(u, v, weight=float(router.weights[i]))
    return out


@st.composite
def sector_graphs(draw):
    """Random strongly connected digraphs on grid points: random one-/two-way edges, then every
    edge between two strongly connected components made two-way; distances >= Euclidean."""
    width, height = draw(st.integers(1, 4)), draw(st.integers(2, 4))
    n = width * height
    graph = nx.DiGraph()
    for s in range(n):
        graph.add_node(s, centre=(10.0 * (s % width), 10.0 * (s // width)))
    for s in range(n):
        x, y = s % width, s // width
        for t in ([s + 1] if x + 1 < width else []) + ([s + width] if y + 1 < height else []):
            kind = draw(st.integers(0, 2))
            if kind in (0, 2):
                graph.add_edge(s, t)
            if kind in (1, 2):
                graph.add_edge(t, s)
    comp = {v: i for i, c in enumerate(nx.strongly_connected_components(graph)) for v in c}
    for u, v in list(graph.edges):
        if comp[u] != comp[v]:
            graph.add_edge(v, u)
    for u, v in graph.edges:
        (ux, uy), (vx, vy) = graph.nodes[u]["centre"], graph.nodes[v]["centre"]
        graph.edges[u, v]["distance"] = math.hypot(ux - vx, uy - vy) * draw(st.floats(1.0, 3.0))
    assert nx.is_strongly_connected(graph)
    return graph


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_route_cost_equals_dijkstra(data):
    graph = data.draw(sector_graphs())
    n = graph.number_of_nodes()
    router = SectorRouter(graph, kh=data.draw(st.floats(0, 20)), kl=data.draw(st.floats(0, 60)))
    unit = st.floats(0.0, 1.0)
    router.update(
        np.array(data.draw(st.lists(unit, min_size=n, max_size=n))),
        np.array(data.draw(st.lists(unit, min_size=n, max_size=n))),
    )
    s = data.draw(st.integers(0, n - 1))
    t = data.draw(st.integers(0, n - 1))
    weighted = weighted_copy(router, graph)
    path = router.route(s, t)
    assert path[0] == s and path[-1] == t
    assert all(graph.has_edge(u, v) for u, v in zip(path, path[1:], strict=False))
    assert router.cost(path) == pytest.approx(nx.dijkstra_path_length(weighted, s, t))


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_restricted_route_cost_equals_brute_force(data):
    """With first and last hops given, the cheapest walk s -> f -> ... -> l -> t."""
    graph = data.draw(sector_graphs())
    n = graph.number_of_nodes()
    router = SectorRouter(graph, kh=10.0, kl=50.0)
    router.update(
        np.array(data.draw(st.lists(st.floats(0, 1), min_size=n, max_size=n))), np.zeros(n)
    )
    s = data.draw(st.integers(0, n - 1))
    t = data.draw(st.integers(0, n - 1))
    first = data.draw(
        st.lists(st.sampled_from(sorted(graph.successors(s))), min_size=1, unique=True)
    )
    last = data.draw(
        st.lists(st.sampled_from(sorted(graph.predecessors(t))), min_size=1, unique=True)
    )
    weighted = weighted_copy(router, graph)
    d = dict(nx.all_pairs_dijkstra_path_length(weighted))
    w = {(u, v): a["weight"] for u, v, a in weighted.edges(data=True)}
    best = min(w[(s, f)] + d[f][lh] + w[(lh, t)] for f in first for lh in last)
    if t in first and s in last:
        best = min(best, w[(s, t)])
    path = router.route(s, t, first_hops=first, last_hops=last)
    assert path[0] == s and path[-1] == t and len(path) >= 2
    assert path[1] in first and path[-2] in last
    assert all(graph.has_edge(u, v) for u, v in zip(path, path[1:], strict=False))
    assert router.cost(path) == pytest.approx(best)


def test_the_heuristic_is_pythons_hypot_to_the_last_bit():
    """The search is compiled, and compiled code has only the C library's hypot, which rounds
    some arguments the other way in the last bit than Python's `math.hypot` (the search's
    heuristic since the start): two keys that tie could then be ordered the other way and
    another of two equally cheap routes taken. The table the search is given is Python's (with
    glibc, 15 of these 2000 distances differ in the last bit)."""
    rng = np.random.default_rng(3)
    xy = rng.normal(0.0, 300.0, size=(2000, 2))
    graph = nx.DiGraph()
    for s, (x, y) in enumerate(xy.tolist()):
        graph.add_node(s, centre=(x, y))
    for s in range(len(xy) - 1):
        graph.add_edge(s, s + 1, distance=1e4)
    router = SectorRouter(graph, kh=0.0, kl=0.0)
    x0, y0 = xy[7].tolist()
    assert router._straight_line(7).tolist() == [math.hypot(x - x0, y - y0) for x, y in xy.tolist()]
