"""The sector route search's inner loop, compiled: A* over the sector graph as flat arrays.

On a floor of 10,080 robots (2844 sectors) a route search pops about 500 sectors: the heat
term (k_h = 10) makes a busy corridor up to eleven times dearer than its length, so the
straight-line heuristic lets the search spread over a sixth of the floor. Written in Python
that loop cost 0.75 ms per search and grew with the floor (0.08 ms at 1008 robots), the one
part of the controller growing faster than the fleet. Here it is the same A*, step for step
(the same keys in the same heap order, so the same route among equally cheap ones), compiled
by numba on first use and cached on disk. The heuristic comes in as a table computed with
Python's own `math.hypot` (`SectorRouter`): the C library's hypot, which is what compiled code
has, rounds about 0.6 % of arguments the other way in the last bit, and a co-simulation of
10,080 robots took other routes with it.

The graph is given in compressed rows: the edges leaving sector u are `out_edge[out_start[u]:
out_start[u + 1]]`, heading to `out_head[...]`, in ascending head order. Two virtual nodes
follow the n sectors: `n` (the target entered through an allowed last hop) and `n + 1` (the
source entered a second time: a route may leave its sector and come back).
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit


@njit(cache=True)
def astar(  # noqa: C901 - one search, kept flat: the controller's hottest loop
    source: int,
    target: int,
    first_head: np.ndarray,
    first_edge: np.ndarray,
    entry_ok: np.ndarray,
    out_start: np.ndarray,
    out_head: np.ndarray,
    out_edge: np.ndarray,
    weights: np.ndarray,
    to_target: np.ndarray,
) -> np.ndarray:
    """Cheapest sector path from `source` to `target` (both included; empty: none).

    The first move goes to one of `first_head` (over `first_edge`); `target` counts as reached
    only when entered from a sector with `entry_ok` set. Keys are (g + `to_target`, the
    straight-line distance from each sector's centre to the target's, push counter): equal keys
    go by push order.
    """
    n = to_target.shape[0]
    arrived, again = n, n + 1
    best = np.full(n + 2, np.inf)
    parent = np.full(n + 2, -2, dtype=np.int64)
    closed = np.zeros(n + 2, dtype=np.bool_)
    heap = [(0.0, 0, 0.0, 0)]
    heap.pop()
    counter = 0
    node, here, g = -1, source, 0.0
    heads, edges = first_head, first_edge
    while True:
        allowed = entry_ok[here]
        for k in range(heads.shape[0]):
            nxt = heads[k]
            g2 = g + weights[edges[k]]
            cand = again if nxt == source else nxt
            if g2 < best[cand]:
                best[cand] = g2
                parent[cand] = node
                counter += 1
                heapq.heappush(heap, (g2 + to_target[nxt], counter, g2, cand))
            if nxt == target and allowed and g2 < best[arrived]:
                best[arrived] = g2
                parent[arrived] = node
                counter += 1
                heapq.heappush(heap, (g2 + 0.0, counter, g2, arrived))
        found = False
        while heap:  # the next node to expand
            _, _, g, node = heapq.heappop(heap)
            if node == arrived or not closed[node]:
                found = True
                break
        if not found:
            return np.empty(0, dtype=np.int64)
        if node == arrived:
            break
        closed[node] = True
        here = source if node == again else node
        heads = out_head[out_start[here] : out_start[here + 1]]
        edges = out_edge[out_start[here] : out_start[here + 1]]
    hops = [target]
    node = int(parent[arrived])
    while node != -1:
        hops.append(source if node == again else node)
        node = int(parent[node])
    hops.append(source)
    path = np.empty(len(hops), dtype=np.int64)
    for i in range(len(hops)):
        path[i] = hops[len(hops) - 1 - i]
    return path
