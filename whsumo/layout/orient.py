"""One-way orientation of a street network so that every cell reaches every other.

The network is undirected: nodes are map cells, edges join neighbouring cells a robot may move
between. A *chain* is a path through cells with two street neighbours (straight or bent) from
one branch cell (a crossing, any other number of neighbours) to the next; a one-way lane runs a
whole chain one way. Orientation, in three steps:
1. preferred directions: parallel lines alternate (the paper's highway idea), and two lines side
   by side form a two-way street with right-hand traffic (`line_directions`); each chain takes
   the direction most of its cells prefer, or the one fixed on the map (arrows);
2. if that leaves cells that cannot reach each other, the largest strongly connected part is
   kept and the chains outside it are oriented by a depth-first search from it (Robbins'
   theorem: a graph has a strongly connected orientation exactly when it is 2-edge-connected;
   DFS tree edges point away from the root and the other edges back to an ancestor);
3. what still cannot be made strongly connected (fixed arrows that trap traffic) is an
   `OrientationError` naming cells.
networkx has no strong-orientation routine (it has `bridges` and `k_edge_components`, used by
the callers to find what no one-way lane can serve), so step 2 is written out here. Pure code
over hashable cells; no floor model.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import networkx as nx

Cell = TypeVar("Cell", bound=Hashable)  # one kind of cell per call: map positions, ids, ...
Edge = tuple[Cell, Cell]

MAX_REPAIRS = 8  # rounds of step 2; each round only grows the strongly connected part


class OrientationError(ValueError):
    """No orientation keeps every cell reachable; `cells` says where."""

    def __init__(self, reason: str, cells: Sequence[Hashable]) -> None:
        super().__init__(reason)
        self.reason = reason
        self.cells = tuple(cells)


@dataclass(frozen=True)
class Chain(Generic[Cell]):
    """Cells from one branch cell to the next (both included), in travel order once oriented."""

    cells: tuple[Cell, ...]

    @property
    def ends(self) -> tuple[Cell, Cell]:
        return self.cells[0], self.cells[-1]

    def reversed(self) -> Chain[Cell]:
        return Chain(self.cells[::-1])


def line_directions(lines: Sequence[int], first: int = -1) -> dict[int, int]:
    """+1 or -1 for each line index (rows top to bottom, or columns left to right): the sign
    of the preferred step along the line (+1 east or down).

    Lines alternate; two lines next to each other are a two-way street whose first (upper or
    left) line gets `first`: -1 for rows (west on the upper line, east on the lower) and +1 for
    columns (south on the left, north on the right) is right-hand traffic in map coordinates,
    where rows grow downwards. The line after such a pair continues the alternation.
    """
    out: dict[int, int] = {}
    previous = first
    ordered = sorted(set(lines))
    i = 0
    while i < len(ordered):
        if i + 1 < len(ordered) and ordered[i + 1] == ordered[i] + 1:
            run = [ordered[i]]
            while i + 1 < len(ordered) and ordered[i + 1] == ordered[i] + 1:
                i += 1
                run.append(ordered[i])
            sign = first
            for line in run:
                out[line] = sign
                sign = -sign
            previous = out[run[-1]]
        else:
            previous = -previous
            out[ordered[i]] = previous
        i += 1
    return out


def chains(edges: Sequence[Edge[Cell]]) -> list[Chain[Cell]]:
    """The chains of an undirected edge list (each edge in exactly one chain)."""
    adj: dict[Cell, list[Cell]] = {}
    for a, b in edges:
        adj.setdefault(a, []).append(b)
        adj.setdefault(b, []).append(a)
    used: set[frozenset] = set()
    out: list[Chain[Cell]] = []

    def walk(start: Cell, nxt: Cell) -> Chain[Cell]:
        path = [start, nxt]
        used.add(frozenset((start, nxt)))
        while len(adj[path[-1]]) == 2 and path[-1] != start:
            here = path[-1]
            step = next((n for n in adj[here] if frozenset((here, n)) not in used), None)
            if step is None:
                break
            used.add(frozenset((here, step)))
            path.append(step)
        return Chain(tuple(path))

    branches = sorted((c for c in adj if len(adj[c]) != 2), key=_key)
    for cell in branches:
        for other in sorted(adj[cell], key=_key):
            if frozenset((cell, other)) not in used:
                out.append(walk(cell, other))
    # Cycles with no branch cell at all: start at their smallest cell.
    for cell in sorted(adj, key=_key):
        for other in sorted(adj[cell], key=_key):
            if frozenset((cell, other)) not in used:
                out.append(walk(cell, other))
    return out


def orient(
    edges: Sequence[Edge[Cell]],
    prefer: Callable[[Cell, Cell], int],
    fixed: Mapping[frozenset, Edge[Cell]] | None = None,
) -> list[Chain[Cell]]:
    """The chains of `edges`, each in its travel direction, strongly connected together.

    `prefer(a, b)` is +1 when a robot should go a -> b, -1 for b -> a, 0 for no preference;
    `fixed` maps an edge (as a frozenset) to the direction the map fixes for it. Raises
    `OrientationError` when fixed directions conflict or trap cells.
    """
    fixed = fixed or {}
    found = chains(edges)
    oriented: list[Chain[Cell]] = []
    is_fixed: list[bool] = []
    for chain in found:
        direction = _fixed_direction(chain, fixed)
        if direction is None:
            score = sum(prefer(a, b) for a, b in zip(chain.cells, chain.cells[1:], strict=False))
            oriented.append(chain if score >= 0 else chain.reversed())
            is_fixed.append(False)
        else:
            oriented.append(chain if direction > 0 else chain.reversed())
            is_fixed.append(True)
    for _ in range(MAX_REPAIRS):
        parts = _components(oriented)
        if len(parts) <= 1:
            return oriented
        oriented = _repair(oriented, is_fixed, max(parts, key=len))
    parts = _components(oriented)
    if len(parts) > 1:
        small = min(parts, key=len)
        raise OrientationError(
            "the lane directions fixed on the map leave cells that cannot "
            "reach the rest of the floor (or cannot be reached from it)",
            sorted(small, key=_key),
        )
    return oriented


def _fixed_direction(chain: Chain[Cell], fixed: Mapping[frozenset, Edge[Cell]]) -> int | None:
    direction = None
    for a, b in zip(chain.cells, chain.cells[1:], strict=False):
        want = fixed.get(frozenset((a, b)))
        if want is None:
            continue
        sign = 1 if want == (a, b) else -1
        if direction is not None and sign != direction:
            raise OrientationError("the lane through these cells has arrows both ways", [a, b])
        direction = sign
    return direction


def _components(oriented: Sequence[Chain[Cell]]) -> list[set[Cell]]:
    graph = nx.DiGraph()
    for chain in oriented:
        nx.add_path(graph, chain.cells)
    return [set(c) for c in nx.strongly_connected_components(graph)]


def _repair(
    oriented: list[Chain[Cell]], is_fixed: list[bool], core: set[Cell]
) -> list[Chain[Cell]]:
    """Keep the chains inside `core` and the fixed ones; orient the others by a DFS from the
    core contracted to one node (tree edges away from it, other edges back to an ancestor)."""
    root = object()

    def node(cell: Cell) -> object:
        return root if cell in core else cell

    adj: dict[object, list[tuple[int, object]]] = {root: []}
    for i, chain in enumerate(oriented):
        a, b = (node(c) for c in chain.ends)
        inside = all(c in core for c in chain.cells)
        if is_fixed[i] or inside or a is b:
            continue
        adj.setdefault(a, []).append((i, b))
        adj.setdefault(b, []).append((i, a))
    for items in adj.values():
        items.sort(key=lambda item: item[0])
    direction: dict[int, object] = {}  # chain index -> the node it leaves
    seen = {root}
    stack = [(root, iter(adj[root]), -1)]
    while stack:
        here, options, parent = stack[-1]
        for index, other in options:
            if index in direction or index == parent:
                continue
            direction[index] = here
            if other not in seen:
                seen.add(other)
                stack.append((other, iter(adj.get(other, ())), index))
                break
        else:
            stack.pop()
    out = list(oriented)
    for index, start in direction.items():
        chain = oriented[index]
        if node(chain.cells[0]) is not start:
            out[index] = chain.reversed()
    return out


def _key(cell: Hashable):
    return cell if isinstance(cell, tuple) else (cell,)
