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
    robot first arrives there.
    """
    robots = np.array(sorted(plans), dtype=np.int64)
    if robots.size == 0:
        empty = np.zeros((0, 1), dtype=np.int64)
        return robots, Rows(empty, empty.copy(), np.zeros(0, dtype=np.int64))
    lengths = np.fromiter((len(plans[r]) for r in robots.tolist()), np.int64, robots.size)
    width = int(lengths.max())
    if int(lengths.min()) == width:
        timed = np.array([plans[r] for r in robots.tolist()], dtype=np.int64)
    else:  # pad each plan with its last cell: a wait, compressed below
        timed = np.empty((robots.size, width), dtype=np.int64)
        for row, r in enumerate(robots.tolist()):
            plan = plans[r]
            timed[row, : len(plan)] = plan
            timed[row, len(plan) :] = plan[-1]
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


def order_visits(rows: Rows, rank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each node's previous visitor of its cell as (robot, column) arrays, `-1` for none.

    Visits of a cell are ordered by (rank, planned arrival, robot, column).
    """
    n, width = rows.cells.shape
    valid = np.arange(width)[None, :] < rows.length[:, None]
    robot, col = np.nonzero(valid)
    cell = rows.cells[robot, col]
    order = np.lexsort((col, robot, rows.keys[robot, col], rank[robot, col], cell))
    robot, col, cell = robot[order], col[order], cell[order]
    pred_robot = np.full((n, width), NONE, dtype=np.int64)
    pred_col = np.full((n, width), NONE, dtype=np.int64)
    follows = np.nonzero(cell[1:] == cell[:-1])[0]
    pred_robot[robot[follows + 1], col[follows + 1]] = robot[follows]
    pred_col[robot[follows + 1], col[follows + 1]] = col[follows]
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
    src = np.concatenate([src1, src2])
    dst = np.concatenate([dst1, dst2])
    graph = csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n * width,) * 2)
    count, label = connected_components(graph, directed=True, connection="strong")
    size = np.bincount(label, minlength=count)
    bad = size >= 2
    if rotations_allowed:
        internal_type1 = label[src1] == label[dst1]
        bad &= (size == 2) | np.isin(np.arange(count), label[src1][internal_type1])
    cyclic = bad[label].reshape(n, width) & valid
    return np.nonzero(cyclic.any(axis=1))[0]
