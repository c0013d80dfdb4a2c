"""Sector-level path planning: A* on the weighted sector graph G (paper, IV.A).

`SectorRouter` holds G as flat arrays (edge tails, heads, centre distances) so the weights of all
edges are refreshed with one numpy expression per step; `route` is A* with the straight-line
distance between sector centres as heuristic, which never overestimates because every weight is
at least the edge's centre distance. Heap entries carry a counter so nodes are never compared.
"""

from __future__ import annotations

import heapq
import math

import networkx as nx
import numpy as np

from whsumo.plan.heat import edge_weights


class SectorRouter:
    """A* over the sector graph with weights w_ij = d_ij (1 + k_h h_j + k_l l_j)."""

    def __init__(self, graph: nx.DiGraph, kh: float, kl: float) -> None:
        self.kh, self.kl = kh, kl
        nodes = sorted(graph.nodes)
        self.n = len(nodes)
        self.centre = np.array([graph.nodes[n]["centre"] for n in nodes], dtype=float)
        edges = sorted(graph.edges)
        self.tail = np.array([u for u, _ in edges], dtype=np.int64)
        self.head = np.array([v for _, v in edges], dtype=np.int64)
        self.distance = np.array([graph.edges[e]["distance"] for e in edges], dtype=float)
        self.edge_index = {e: i for i, e in enumerate(edges)}
        self.out: list[list[tuple[int, int]]] = [[] for _ in range(self.n)]
        for i, (u, v) in enumerate(edges):
            self.out[u].append((v, i))
        self.weights = self.distance.copy()
        self._weights_list = self.weights.tolist()

    def update(self, heat: np.ndarray, lost: np.ndarray) -> None:
        """Refresh every edge weight from the current heat and abnormal maps."""
        self.weights = edge_weights(self.distance, self.head, heat, lost, self.kh, self.kl)
        self._weights_list = self.weights.tolist()

    def cost(self, path: list[int]) -> float:
        """Current weight of a sector path."""
        w = self._weights_list
        return sum(w[self.edge_index[(a, b)]] for a, b in zip(path, path[1:], strict=False))

    def route(self, source: int, target: int, first_hops: list[int] | None = None,
              last_hops: list[int] | None = None) -> list[int]:
        """Cheapest sector path from `source` to `target` under the current weights.

        `first_hops` restricts the first step to those neighbours (a robot on a lane that
        leaves its sector can only go where that lane goes); `last_hops` restricts the sector
        the target is entered from (a station is reached only from its own lane). The path may
        pass through `source` or `target` on the way, and may end where it started.
        """
        if first_hops is None:
            if source == target:
                return [source]
            first_hops = [v for v, _ in self.out[source]]
        cx, cy = self.centre[:, 0].tolist(), self.centre[:, 1].tolist()
        tx, ty = cx[target], cy[target]
        w = self._weights_list
        arrived = self.n  # virtual node: `target` entered through an allowed last hop
        again = self.n + 1  # virtual node: `source` entered a second time

        def real(node: int) -> int:
            return source if node == again else node

        entry_ok = None if last_hops is None else set(last_hops)
        best: dict[int, float] = {}
        parent: dict[int, int] = {}
        heap: list[tuple[float, int, float, int]] = []
        counter = 0

        def relax(node: int, nxt: int, g: float) -> None:
            nonlocal counter
            candidates = [again if nxt == source else nxt]
            if nxt == target and (entry_ok is None or (source if node == -1 else real(node))
                                  in entry_ok):
                candidates.append(arrived)
            for cand in candidates:
                if g < best.get(cand, math.inf):
                    best[cand] = g
                    parent[cand] = node
                    counter += 1
                    at = real(nxt)
                    h = 0.0 if cand == arrived else math.hypot(cx[at] - tx, cy[at] - ty)
                    heapq.heappush(heap, (g + h, counter, g, cand))

        for nxt in first_hops:
            relax(-1, nxt, w[self.edge_index[(source, nxt)]])
        closed = set()
        while heap:
            _, _, g, node = heapq.heappop(heap)
            if node == arrived:
                break
            if node in closed:
                continue
            closed.add(node)
            for nxt, e in self.out[real(node)]:
                relax(node, nxt, g + w[e])
        if arrived not in parent:
            raise ValueError(f"no sector path from {source} to {target}")
        path = [target]
        node = parent[arrived]
        while node != -1:
            path.append(real(node))
            node = parent[node]
        path.append(source)
        path.reverse()
        return path
