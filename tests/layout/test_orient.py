"""One-way orientation: alternating lines, two-way pairs with right-hand traffic, chains, the
DFS repair that makes any 2-edge-connected street network strongly connected, fixed arrows."""

from __future__ import annotations

import networkx as nx
import pytest

from whsumo.layout.orient import OrientationError, chains, line_directions, orient


def grid_edges(rows: list[int], cols: list[int], height: int, width: int):
    """A street grid: full rows and columns of cells."""
    cells = {(r, c) for r in rows for c in range(width)} | {
        (r, c) for c in cols for r in range(height)
    }
    return sorted(
        {
            tuple(sorted((a, b)))
            for a in cells
            for b in ((a[0] + 1, a[1]), (a[0], a[1] + 1))
            if b in cells
        }
    )


def strongly_connected(oriented) -> bool:
    graph = nx.DiGraph()
    for chain in oriented:
        nx.add_path(graph, chain.cells)
    return nx.is_strongly_connected(graph)


def test_line_directions_alternate_and_pair() -> None:
    assert line_directions([0, 4, 8]) == {0: 1, 4: -1, 8: 1}
    # rows 3 and 4 are a two-way street: west on the upper line, east on the lower
    assert line_directions([0, 3, 4, 9], first=-1) == {0: 1, 3: -1, 4: 1, 9: -1}
    # columns 5 and 6: south on the left, north on the right
    assert line_directions([5, 6], first=1) == {5: 1, 6: -1}


def test_chains_split_at_branch_cells() -> None:
    edges = grid_edges([0, 4], [0, 4], 5, 5)
    found = chains(edges)
    # a ring has no branch cell: one chain around it, corners bending, back to its start
    assert len(found) == 1 and found[0].cells[0] == found[0].cells[-1]
    assert len(found[0].cells) - 1 == len(edges)
    t_edges = grid_edges([0, 4], [0, 2, 4], 5, 5)
    ends = {c.ends for c in chains(t_edges)}
    assert all(
        e in {(0, 2), (4, 2)} or e in {(0, 0), (0, 4), (4, 0), (4, 4)}
        for pair in ends
        for e in pair
    )


@pytest.mark.parametrize(
    ("rows", "cols"),
    [([0, 4, 8], [0, 3, 6, 9]), ([0, 4, 8, 12, 16], [0, 5]), ([0, 2, 4], [0, 2, 4, 6, 8])],
)
def test_any_street_grid_becomes_strongly_connected(rows: list[int], cols: list[int]) -> None:
    edges = grid_edges(rows, cols, max(rows) + 1, max(cols) + 1)
    row_dir, col_dir = line_directions(rows), line_directions(cols, first=1)

    def prefer(a, b):
        if a[0] == b[0]:
            return row_dir[a[0]] * (1 if b[1] > a[1] else -1)
        return col_dir[a[1]] * (1 if b[0] > a[0] else -1)

    oriented = orient(edges, prefer)
    assert strongly_connected(oriented)
    # most chains keep their preferred direction: the repair only touches what it must
    kept = sum(1 for ch in oriented if prefer(ch.cells[0], ch.cells[1]) > 0)
    assert kept >= 0.75 * len(oriented)


def test_a_tree_cannot_be_oriented() -> None:
    # (the callers drop bridges first; orient says so when handed one)
    with pytest.raises(OrientationError):
        orient([((0, 0), (0, 1)), ((0, 1), (0, 2))], lambda a, b: 1)


def test_fixed_directions_are_kept_or_refused() -> None:
    edges = grid_edges([0, 2], [0, 2], 3, 3)
    ring = {frozenset(((0, 0), (0, 1))): ((0, 1), (0, 0))}
    oriented = orient(edges, lambda a, b: 1, ring)
    assert strongly_connected(oriented)
    assert any(
        ch.cells[:2] == ((0, 1), (0, 0))
        or ((0, 1), (0, 0)) in zip(ch.cells, ch.cells[1:], strict=False)
        for ch in oriented
    )
    clash = {
        frozenset(((0, 0), (0, 1))): ((0, 0), (0, 1)),
        frozenset(((0, 1), (0, 2))): ((0, 2), (0, 1)),
    }
    with pytest.raises(OrientationError, match="arrows both ways"):
        orient(edges, lambda a, b: 1, clash)
