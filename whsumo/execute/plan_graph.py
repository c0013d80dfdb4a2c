"""The temporal plan graph: each robot's plan as nodes, ordered visits of every cell.

A plan is a robot's cells over the next control steps (`plan[0]` where it is now, `plan[t]`
where it is to be after `t` steps). Its nodes are its successive distinct cells (waits
compressed), each with the step it is planned to arrive (its key). Two kinds of edges order
the nodes (Hönig et al., RA-L 2019, call the graph an action dependency graph):

- type 1, along a robot's own plan: node `i + 1` comes after node `i`;
- type 2, between robots: a visit of a cell comes after the previous visit of that cell has
  ended, i.e. after the previous visitor reached its next node.

The visits of a cell are ordered by rank first (the robot in the cell now, then a robot already
released into it, then everyone else), then by planned arrival, then by robot id. Rows are
numpy arrays `(robots, columns)`, column 0 the node a robot is at, `-1` past a row's end, so
building the graph and finding its cycles cost O(robots x horizon) with small constants
(a sort, and scipy's strongly connected components).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

NONE = -1
RANK_OCCUPANT = 0  # the robot in the cell now: always first
RANK_RELEASED = 1  # a visit already released to its robot (inside its movement authority)
RANK_PLANNED = 2


@dataclass
class Rows:
    """Per robot its remaining nodes: `cells[r, i]` and planned arrival `keys[r, i]` for
    `i < length[r]` (column 0 is the node the robot is at)."""

    cells: np.ndarray
    keys: np.ndarray
    length: np.ndarray


def routes_from_plans(step: int, plans: Mapping[int, Sequence[int]]) -> tuple[np.ndarray, Rows]:
    """The robots of `plans` (sorted) and their plans as node rows, waits compressed.

    A plan submitted at `step` reaches `plan[t]` at `step + t`; a node's key is the step its
    robot first arrives there. Every plan must hold at least one cell.
    """
    robots = np.fromiter(plans.keys(), dtype=np.int64, count=len(plans))
    if robots.size == 0:
        empty = np.zeros((0, 1), dtype=np.int64)
        return robots, Rows(empty, empty.copy(), np.zeros(0, dtype=np.int64))
    values = list(plans.values())
    lengths = np.fromiter(map(len, values), dtype=np.int64, count=len(values))
    width = int(lengths.max())
    if int(lengths.min()) == width:
        timed = np.array(values, dtype=np.int64)
    else:  # pad each plan with its last cell: a wait, compressed below
        timed = np.empty((robots.size, width), dtype=np.int64)
        for row, plan in enumerate(values):
            timed[row, : len(plan)] = plan
            timed[row, len(plan) :] = plan[-1]
    order = np.argsort(robots, kind="stable")
    robots, timed = robots[order], timed[order]
    new_node = np.ones(timed.shape, dtype=bool)
    new_node[:, 1:] = timed[:, 1:] != timed[:, :-1]
    column = np.cumsum(new_node, axis=1) - 1
    length = column[:, -1] + 1
    cells = np.full((robots.size, int(length.max())), NONE, dtype=np.int64)
    keys = np.full(cells.shape, NONE, dtype=np.int64)
    row_of, t_of = np.nonzero(new_node)
    cells[row_of, column[row_of, t_of]] = timed[row_of, t_of]
    keys[row_of, column[row_of, t_of]] = step + t_of
    return robots, Rows(cells, keys, length)


def select(rows: Rows, keep: np.ndarray) -> Rows:
    """The rows where `keep` is true."""
    return Rows(rows.cells[keep], rows.keys[keep], rows.length[keep])


def _bits(span: int) -> int:
    return max(int(span).bit_length(), 1)


def order_visits(
    rows: Rows, rank: np.ndarray, unordered: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Each node's previous visitor of its cell as (robot, column) arrays, `-1` for none.

    Visits of a cell are ordered by (rank, planned arrival, robot): a robot's own visits of
    one cell have distinct arrivals, so the order is total. Nodes marked in `unordered` get
    no previous visitor and are nobody's (cells another rule guards).
    """
    n, width = rows.cells.shape
    valid = np.arange(width)[None, :] < rows.length[:, None]
    if unordered is not None:
        valid &= ~unordered
    if not valid.any():
        none = np.full((n, width), NONE, dtype=np.int64)
        return none, none.copy()
    robot, col = np.nonzero(valid)
    cell = rows.cells[robot, col]
    key = rows.keys[robot, col]
    key = key - key.min()
    level = rank[robot, col].astype(np.int64)
    key_bits, robot_bits = _bits(int(key.max())), _bits(n)
    if _bits(int(cell.max())) + 2 + key_bits + robot_bits <= 63:  # one int64 sort key
        packed = (((cell << 2 | level) << key_bits | key) << robot_bits) | robot
        order = np.argsort(packed)
    else:
        order = np.lexsort((robot, key, level, cell))
    robot, col, cell = robot[order], col[order], cell[order]
    pred_robot = np.full((n, width), NONE, dtype=np.int64)
    pred_col = np.full((n, width), NONE, dtype=np.int64)
    follows = np.nonzero(cell[1:] == cell[:-1])[0] + 1
    pred_robot[robot[follows], col[follows]] = robot[follows - 1]
    pred_col[robot[follows], col[follows]] = col[follows - 1]
    return pred_robot, pred_col


def cyclic_robots(
    rows: Rows, pred_robot: np.ndarray, pred_col: np.ndarray, rotations_allowed: bool
) -> np.ndarray:
    """The robots with a node on a dependency cycle no execution can get through (sorted).

    Node (r, i) waits for (r, i - 1) and, when (l, k) visits its cell before it, for (l, k + 1).
    With `rotations_allowed` (the lock-step floor, where a ring of three or more robots may
    move at once), a cycle of type-2 edges only is a rotation and not counted; a two-robot one
    is a swap and is.
    """
    n, width = rows.cells.shape
    column = np.arange(width)[None, :]
    valid = column < rows.length[:, None]
    node = np.arange(n * width).reshape(n, width)
    along = valid & (column >= 1)
    src1, dst1 = node[:, :-1][along[:, 1:]], node[along]
    has_pred = valid & (pred_robot >= 0)
    fr, fc = np.nonzero(has_pred)
    lr, lc = pred_robot[fr, fc], pred_col[fr, fc] + 1
    ends = lc < rows.length[lr]  # a visit after a plan's last node waits for ever: no edge
    src2, dst2 = lr[ends] * width + lc[ends], node[fr[ends], fc[ends]]
    # Keys grow along a row, so a cycle needs a type-2 edge that goes back in planned time,
    # or consists of type-2 edges between nodes of one planned step (a ring moving at once).
    # Without the former, only the latter are searched: a far smaller graph.
    keys = rows.keys.ravel()
    back_in_time = keys[dst2] - keys[src2]
    if (back_in_time < 0).any():
        src, dst, type1 = np.concatenate([src1, src2]), np.concatenate([dst1, dst2]), src1.size
    else:
        same_step = back_in_time == 0
        src, dst, type1 = src2[same_step], dst2[same_step], 0
    if src.size == 0:
        return np.zeros(0, dtype=np.int64)
    if type1:
        nodes = np.arange(n * width)
    else:  # the few nodes of the same-step edges, renumbered
        nodes, inverse = np.unique(np.concatenate([src, dst]), return_inverse=True)
        src, dst = inverse[: src.size], inverse[src.size :]
    graph = csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(nodes.size,) * 2)
    count, label = connected_components(graph, directed=True, connection="strong")
    size = np.bincount(label, minlength=count)
    bad = size >= 2
    if rotations_allowed:
        internal_type1 = label[src[:type1]] == label[dst[:type1]]
        bad &= (size == 2) | np.isin(np.arange(count), label[src[:type1]][internal_type1])
    return np.unique(nodes[bad[label]] // width)
