"""A joint one-step planner for grid floors, two-way or one-way: PIBT, with its distance tables.

PIBT (Okumura, Machida, Défago and Tamura, "Priority inheritance with backtracking for
iterative multi-agent path finding", Artificial Intelligence 2022) decides one step for every
robot at once. Robots go in priority order; each tries its neighbour cells and its own, nearest
to its goal first. A robot that wants a cell held by a robot not yet planned makes that robot
plan next (it inherits the priority), and if that one finds no cell, the first tries its next
candidate (backtracking). The result has no two robots in one cell and no two robots swapping
cells. The optional swap operation (Okumura, "Improving LaCAM for scalable eventually optimal
multi-agent pathfinding", IJCAI 2023) lets two robots pass each other in a corridor that
plain PIBT would leave stuck.

The floor comes in compressed rows: the successors of cell u are `indices[indptr[u]:indptr[u +
1]]`. Distances to a goal come from `DistanceTables`: one reverse breadth-first search per goal
cell (or, with edge costs such as `crisscross_costs`, a cheapest-cost search), kept in a pool
of at most `max_tables` rows (least recently used goes first). The searches and the step are
compiled by numba; everything else is numpy.

On a floor with one-way moves (`one_way`) a robot moves only along the edges that exist, so a
push runs along out-edges only (a robot behind another in a one-way lane pushes it forward,
never back), no two robots can swap on a one-way lane, and a ring of robots round a one-way
loop rotates when every one of them can move at once. A robot never enters a cell from which
its goal cannot be reached (a one-way dead end): it could never come out. Nor does it enter a
pocket (a cell whose only way out is back to the cell it came from) unless that is its goal,
and a robot whose goal is a pocket with a robot in it first tries to step aside from the
pocket's mouth: the one inside can only come out there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

UNREACHABLE = np.int32(2**30)  # the distance of a cell that cannot reach the goal
NO_ROBOT = -1
EXTRA_TABLES = 1024  # distance tables a planner keeps beyond one per robot


def csr_from_successors(successors: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
    """Compressed rows (indptr, indices), int64, of per-cell successor lists."""
    counts = np.fromiter((len(s) for s in successors), dtype=np.int64, count=len(successors))
    indptr = np.zeros(len(successors) + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.fromiter((v for s in successors for v in s), dtype=np.int64, count=int(indptr[-1]))
    return indptr, indices


def reverse_csr(indptr: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The predecessors of every cell as compressed rows, each row in ascending order."""
    pred_ptr, pred_idx, _ = _reverse(indptr, indices)
    return pred_ptr, pred_idx


def _reverse(indptr: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`reverse_csr` and, per reversed edge, the index of the edge it reverses."""
    n_cells = indptr.shape[0] - 1
    tails = np.repeat(np.arange(n_cells, dtype=np.int64), np.diff(indptr))
    order = np.lexsort((tails, indices))
    counts = np.bincount(indices, minlength=n_cells)
    pred_ptr = np.zeros(n_cells + 1, dtype=np.int64)
    np.cumsum(counts, out=pred_ptr[1:])
    return pred_ptr, tails[order], order


def crisscross_costs(
    rows: np.ndarray, cols: np.ndarray, indptr: np.ndarray, indices: np.ndarray, against: float
) -> np.ndarray:
    """Edge costs of a crisscross guidance for a grid floor whose cell c lies at `rows[c]`,
    `cols[c]`: even rows prefer east, odd rows west, even columns south (row + 1), odd columns
    north. In half moves: 2 along a row's or column's direction, `round(2 * against)` against
    it (`against` >= 1; 1 is no guidance). Dense fleets in 1-wide aisles meet head-on less."""
    if against < 1:
        raise ValueError(f"against must be at least 1, not {against}")
    rows, cols = np.asarray(rows), np.asarray(cols)
    tails = np.repeat(np.arange(rows.size), np.diff(indptr))
    d_row, d_col = rows[indices] - rows[tails], cols[indices] - cols[tails]
    forward = np.where(d_row == 0, rows[tails] % 2 == 0, cols[tails] % 2 == 0)
    along = np.where(forward, d_row + d_col > 0, d_row + d_col < 0)
    return np.where(along, 2, round(2 * against)).astype(np.int64)


def alternate_aisles(rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a grid floor's cells renumbered for `crisscross_costs` so that
    neighbouring one-cell aisles run opposite ways: the lines (rows, columns) that hold a cell
    of a one-cell aisle along them (both side neighbours blocked) alternate in order, the first
    keeping its own parity's direction; the other lines keep theirs. Plain parity gives every
    aisle one way where aisles repeat at an even period (the League's warehouse maps: a column
    aisle every 4 columns). The order of rows and columns stays (2 * line + direction bit)."""
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    if rows.size == 0:
        return rows, cols
    free = np.zeros((int(rows.max()) + 3, int(cols.max()) + 3), dtype=bool)
    free[rows + 1, cols + 1] = True
    in_column_aisle = ~free[rows + 1, cols] & ~free[rows + 1, cols + 2]
    in_row_aisle = ~free[rows, cols + 1] & ~free[rows + 2, cols + 1]
    row_bit = _alternating(rows, in_row_aisle, int(rows.max()) + 1)
    col_bit = _alternating(cols, in_column_aisle, int(cols.max()) + 1)
    return 2 * rows + row_bit[rows], 2 * cols + col_bit[cols]


def _alternating(lines: np.ndarray, in_aisle: np.ndarray, n_lines: int) -> np.ndarray:
    """Each line's direction bit: its parity, the aisle lines alternating from the first's."""
    bit = np.arange(n_lines) % 2
    aisles = np.unique(lines[in_aisle])
    if aisles.size:
        bit[aisles] = (bit[aisles[0]] + np.arange(aisles.size)) % 2
    return bit


@njit(cache=True)
def _bfs_rows(pred_ptr, pred_idx, goals, rows, pool, blocked):  # pragma: no cover - compiled
    """Fill `pool[rows[i]]` with the moves from every cell to `goals[i]` through no `blocked`
    cell (a blocked cell is unreachable itself)."""
    n_cells = pred_ptr.shape[0] - 1
    queue = np.empty(n_cells, dtype=np.int64)
    for i in range(goals.shape[0]):
        dist = pool[rows[i]]
        dist[:] = UNREACHABLE
        goal = goals[i]
        dist[goal] = 0
        queue[0] = goal
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            d = dist[u] + 1
            for e in range(pred_ptr[u], pred_ptr[u + 1]):
                v = pred_idx[e]
                if dist[v] == UNREACHABLE and not blocked[v]:
                    dist[v] = d
                    queue[tail] = v
                    tail += 1


@njit(cache=True)
def _dial_rows(pred_ptr, pred_idx, pred_cost, goals, rows, pool):  # pragma: no cover
    """Fill `pool[rows[i]]` with the cheapest cost from every cell to `goals[i]` (Dijkstra
    with a bucket per cost value, Dial's queue: the costs are small positive integers)."""
    n_cells = pred_ptr.shape[0] - 1
    width = pred_cost.max() + 1 if pred_cost.shape[0] else 1
    entry_cell = np.empty(pred_idx.shape[0] + 1, dtype=np.int64)
    entry_next = np.empty(pred_idx.shape[0] + 1, dtype=np.int64)
    head = np.empty(width, dtype=np.int64)
    settled = np.empty(n_cells, dtype=np.bool_)
    for i in range(goals.shape[0]):
        dist = pool[rows[i]]
        dist[:] = UNREACHABLE
        settled[:] = False
        head[:] = -1
        dist[goals[i]] = 0
        entry_cell[0], entry_next[0], head[0] = goals[i], -1, 0
        used, pending, d = 1, 1, 0
        while pending > 0:
            e = head[d % width]
            head[d % width] = -1  # what this bucket adds goes to others: costs are < width
            while e >= 0:
                pending -= 1
                u = entry_cell[e]
                e = entry_next[e]
                if settled[u] or dist[u] != d:
                    continue
                settled[u] = True
                for k in range(pred_ptr[u], pred_ptr[u + 1]):
                    v = pred_idx[k]
                    nd = d + pred_cost[k]
                    if nd < dist[v]:
                        dist[v] = nd
                        entry_cell[used], entry_next[used] = v, head[nd % width]
                        head[nd % width] = used
                        used += 1
                        pending += 1
            d += 1


class DistanceTables:
    """Moves from every cell to a goal cell, per goal, computed on demand and cached.

    With `costs` (one positive integer per edge, in the order of `indices`) a table holds the
    cheapest cost to the goal instead of the fewest moves: a guidance that makes some moves
    dearer (against an aisle's preferred direction, say) steers PIBT's preferences.

    The tables are rows of one int32 pool of `max_tables` rows (memory is only taken as rows
    are filled: `max_tables * n_cells * 4` bytes at most). `rows(goals)` makes every goal's
    table resident and returns its row; the least recently used tables make room, never one
    asked for in the same call. `hits` and `misses` count distinct goals per call.
    """

    def __init__(
        self,
        indptr: np.ndarray,
        indices: np.ndarray,
        max_tables: int = 4096,
        costs: np.ndarray | None = None,
    ) -> None:
        if max_tables < 1:
            raise ValueError(f"max_tables must be at least 1, not {max_tables}")
        self.n_cells = int(indptr.shape[0] - 1)
        self.max_tables = max_tables
        self._pred_ptr, self._pred_idx, order = _reverse(
            np.asarray(indptr, dtype=np.int64), np.asarray(indices, dtype=np.int64)
        )
        self._pred_cost: np.ndarray | None = None
        if costs is not None:
            costs = np.asarray(costs)
            if costs.shape != np.shape(indices) or not np.issubdtype(costs.dtype, np.integer):
                raise ValueError("costs must hold one integer per edge, in the order of indices")
            if costs.size and costs.min() < 1:
                raise ValueError("edge costs must be at least 1")
            self._pred_cost = costs.astype(np.int64)[order]
        self._pool = np.zeros((max_tables, self.n_cells), dtype=np.int32)
        self._row_of_goal = np.full(self.n_cells, -1, dtype=np.int64)
        self._goal_of_row = np.full(max_tables, -1, dtype=np.int64)
        self._last_use = np.full(max_tables, -1, dtype=np.int64)
        self._open = np.zeros(self.n_cells, dtype=np.bool_)  # no cell blocked
        self._clock = 0
        self.hits = 0
        self.misses = 0

    @property
    def size(self) -> int:
        """How many tables are resident."""
        return int(np.count_nonzero(self._goal_of_row >= 0))

    @property
    def pool(self) -> np.ndarray:
        """All rows, read-only: `pool[rows(goals)[i], c]` is the moves from c to goals[i]."""
        view = self._pool.view()
        view.flags.writeable = False
        return view

    def rows(self, goals: np.ndarray) -> np.ndarray:
        """The pool row of each goal's table (int64, one per entry of `goals`)."""
        goals = np.asarray(goals, dtype=np.int64)
        if goals.size and (goals.min() < 0 or goals.max() >= self.n_cells):
            raise ValueError(f"goal cells must lie in 0..{self.n_cells - 1}")
        self._clock += 1
        wanted = np.unique(goals)
        rows = self._row_of_goal[wanted]
        missing = wanted[rows < 0]
        if len(wanted) > self.max_tables:
            raise ValueError(
                f"{len(wanted)} distinct goals need more than max_tables={self.max_tables}"
            )
        self._last_use[rows[rows >= 0]] = self._clock
        self.hits += len(wanted) - len(missing)
        self.misses += len(missing)
        if missing.size:
            free = np.flatnonzero(self._last_use < self._clock)
            oldest = np.argsort(self._last_use[free], kind="stable")[: missing.size]
            picked = free[oldest]
            evicted = self._goal_of_row[picked]
            self._row_of_goal[evicted[evicted >= 0]] = -1
            self._goal_of_row[picked] = missing
            self._row_of_goal[missing] = picked
            self._last_use[picked] = self._clock
            if self._pred_cost is None:
                _bfs_rows(self._pred_ptr, self._pred_idx, missing, picked, self._pool, self._open)
            else:
                _dial_rows(
                    self._pred_ptr, self._pred_idx, self._pred_cost, missing, picked, self._pool
                )
        return self._row_of_goal[goals]

    def rows_avoiding(self, goals: np.ndarray, blocked: np.ndarray) -> np.ndarray:
        """Rows of tables of `goals` on the floor without the `blocked` cells (a bool mask),
        valid until the next call of `rows` or `rows_avoiding`: scratch rows, never cached,
        taken from the rows not used since the last call of `rows` (call that first)."""
        goals = np.asarray(goals, dtype=np.int64)
        free = np.flatnonzero(self._last_use < self._clock)
        if goals.size > free.size:
            raise ValueError(f"{goals.size} tables round blocked cells do not fit max_tables")
        picked = free[np.argsort(self._last_use[free], kind="stable")[: goals.size]]
        evicted = self._goal_of_row[picked]
        self._row_of_goal[evicted[evicted >= 0]] = -1
        self._goal_of_row[picked] = -1
        self._last_use[picked] = -1
        mask = np.asarray(blocked, dtype=np.bool_).copy()
        mask[goals] = False
        _bfs_rows(self._pred_ptr, self._pred_idx, goals, picked, self._pool, mask)
        return picked

    def table(self, goal: int) -> np.ndarray:
        """Moves from every cell to `goal` (a read-only view; valid until evicted)."""
        return self.pool[int(self.rows(np.array([goal]))[0])]


def is_one_way(indptr: np.ndarray, indices: np.ndarray) -> bool:
    """Whether some move of the floor (compressed rows) has no move back."""
    indptr = np.asarray(indptr, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    tails = np.repeat(np.arange(indptr.shape[0] - 1, dtype=np.int64), np.diff(indptr))
    width = max(int(indptr.shape[0]), 1)
    forward = np.unique(tails * width + indices)
    backward = np.unique(indices * width + tails)
    return forward.size != backward.size or not np.array_equal(forward, backward)


@njit(cache=True)
def _pocket(floor, cell, here):  # pragma: no cover - compiled
    """Whether every move out of `cell` goes to `here` (a robot entering it from `here` can
    only come back, and only once `here` is free)."""
    indptr, indices = floor
    for e in range(indptr[cell], indptr[cell + 1]):
        if indices[e] != here:
            return False
    return True


@njit(cache=True)
def _candidates(here, floor, dist, tie, out, keys, occ_now, flags):  # pragma: no cover
    """Write the candidate cells of a robot at `here` (its neighbours and `here`) into `out`,
    nearest to its goal first (with `free_first`, of equally near cells those no robot
    stands in first); return how many. With `one_way` a neighbour from which the goal
    cannot be reached is no candidate, nor is a pocket (a neighbour whose only way out is
    back to `here`) other than the goal; and when the goal is a pocket a robot stands in,
    the robot at `here` tries every other neighbour before it and before waiting (the one in
    the pocket can only come out into `here`)."""
    free_first, one_way = flags
    indptr, indices = floor
    n = 0
    for e in range(indptr[here], indptr[here + 1]):
        c = indices[e]
        if one_way and (dist[c] >= UNREACHABLE or (dist[c] != 0 and _pocket(floor, c, here))):
            continue
        out[n] = c
        n += 1
    out[n] = here
    n += 1
    blocked_goal = False
    for k in range(n):
        c = out[k]
        if free_first:
            taken = 0.5 if c != here and occ_now[c] != NO_ROBOT else 0.0
            keys[k] = dist[c] + taken + 0.5 * tie[c]
        else:
            keys[k] = dist[c] + tie[c]
        if one_way and c != here and dist[c] == 0 and occ_now[c] != NO_ROBOT:
            blocked_goal = _pocket(floor, c, here)
    if blocked_goal:
        for k in range(n):
            if dist[out[k]] == 0:
                keys[k] += UNREACHABLE
            elif out[k] == here:
                keys[k] += 2 * UNREACHABLE
    for k in range(1, n):  # insertion sort: at most five cells
        c, key = out[k], keys[k]
        j = k - 1
        while j >= 0 and keys[j] > key:
            out[j + 1], keys[j + 1] = out[j], keys[j]
            j -= 1
        out[j + 1], keys[j + 1] = c, key
    return n


@njit(cache=True)
def _has_edge(floor, u, v):  # pragma: no cover - compiled
    indptr, indices = floor
    for e in range(indptr[u], indptr[u + 1]):
        if indices[e] == v:
            return True
    return False


@njit(cache=True)
def _free_branches(floor, at, came_from, occ_now, goals):  # pragma: no cover - compiled
    """Neighbours of `at` other than `came_from` and than dead-end cells holding a robot at
    its goal (those need not move): their count and the last of them."""
    indptr, indices = floor
    n = 0
    last = -1
    for e in range(indptr[at], indptr[at + 1]):
        u = indices[e]
        r = occ_now[u]
        if u == came_from or (indptr[u + 1] - indptr[u] == 1 and r >= 0 and goals[r] == u):
            continue
        n += 1
        last = u
    return n, last


@njit(cache=True)
def _swap_required(pusher, puller, v_pusher, v_puller, floor, world, occ_now):  # pragma: no cover
    """Whether `pusher` heading through `puller` meets it in a corridor with no room to pass
    before the corridor ends (the LaCAM* test)."""
    _, goals, pool, row_of, _ = world
    dp = pool[row_of[pusher]]
    dq = pool[row_of[puller]]
    while dp[v_puller] < dp[v_pusher]:
        n, nxt = _free_branches(floor, v_puller, v_pusher, occ_now, goals)
        if n >= 2:
            return False
        if n <= 0:
            break
        v_pusher, v_puller = v_puller, nxt
    return dq[v_pusher] < dq[v_puller] and (dp[v_pusher] == 0 or dp[v_puller] < dp[v_pusher])


@njit(cache=True)
def _swap_possible(v_pusher, v_puller, floor, occ_now, goals):  # pragma: no cover - compiled
    """Whether pulling back from `v_puller` away from `v_pusher` reaches a branch cell."""
    origin = v_pusher
    while v_puller != origin:
        n, nxt = _free_branches(floor, v_puller, v_pusher, occ_now, goals)
        if n >= 2:
            return True
        if n <= 0:
            return False
        v_pusher, v_puller = v_puller, nxt
    return False


@njit(cache=True)
def _swap_partner(a, cands, floor, world, plan):  # pragma: no cover - compiled
    """The robot `a` should pull behind it (LaCAM*'s swap and clear tests), or NO_ROBOT."""
    indptr, indices = floor
    pos, goals = world[0], world[1]
    nxt, occ_now = plan[0], plan[1]
    best = cands[0]
    here = pos[a]
    j = occ_now[best]
    if (
        j >= 0
        and j != a
        and nxt[j] < 0
        and _swap_required(a, j, here, pos[j], floor, world, occ_now)
        and _swap_possible(pos[j], here, floor, occ_now, goals)
    ):
        return j
    if best != here:
        for e in range(indptr[here], indptr[here + 1]):
            k = occ_now[indices[e]]
            if (
                k >= 0
                and best != pos[k]
                and _swap_required(k, a, here, best, floor, world, occ_now)
                and _swap_possible(best, here, floor, occ_now, goals)
            ):
                return k
    return NO_ROBOT


@njit(cache=True)
def _open(depth, robot, floor, world, plan, frames, swap, flags):  # pragma: no cover
    """Put `robot` on the stack at `depth` with its sorted candidates (reversed when it is to
    pull a partner through a corridor)."""
    pos, _, pool, row_of, tie = world
    stack, cands, n_cands, tried, partner, keys = frames
    stack[depth] = robot
    m = _candidates(pos[robot], floor, pool[row_of[robot]], tie, cands[depth], keys, plan[1], flags)
    n_cands[depth] = m
    tried[depth] = 0
    partner[depth] = NO_ROBOT
    if swap:
        partner[depth] = _swap_partner(robot, cands[depth], floor, world, plan)
        if partner[depth] != NO_ROBOT:
            cands[depth, :m] = cands[depth, :m][::-1].copy()


@njit(cache=True)
def _pull(d, a, floor, world, plan, frames):  # pragma: no cover - compiled
    """The swap operation: robot a got its first choice, so its partner takes a's cell."""
    pos = world[0]
    nxt, _, occ_next = plan
    partner, tried = frames[4], frames[3]
    j = partner[d]
    here = pos[a]
    if (
        j != NO_ROBOT
        and tried[d] == 1
        and nxt[j] < 0
        and occ_next[here] == NO_ROBOT
        and _has_edge(floor, pos[j], here)
    ):
        nxt[j] = here
        occ_next[here] = j


@njit(cache=True)
def _try_next(d, a, world, plan, frames):  # pragma: no cover - compiled
    """Robot a (at stack depth d) takes its next free candidate: returns the robot it pushes
    (to plan next), NO_ROBOT when it got the cell, -2 when no candidate is left."""
    pos = world[0]
    nxt, occ_now, occ_next = plan
    cands, n_cands, tried = frames[1], frames[2], frames[3]
    while tried[d] < n_cands[d]:
        c = cands[d, tried[d]]
        tried[d] += 1
        if occ_next[c] != NO_ROBOT:
            continue
        k = occ_now[c]
        if k != NO_ROBOT and k != a and nxt[k] == pos[a]:
            continue  # the two would swap cells
        nxt[a] = c
        occ_next[c] = a
        if k != NO_ROBOT and k != a and nxt[k] < 0:
            return k
        return NO_ROBOT
    return -2


@njit(cache=True)
def _plan_from(root, floor, world, plan, frames, swap, flags):  # pragma: no cover
    """PIBT from `root`, iteratively (a stack of robots waiting for the robot they pushed):
    True when `root` got a cell it asked for, False when it had to stay."""
    pos = world[0]
    nxt, _, occ_next = plan
    stack = frames[0]
    _open(0, root, floor, world, plan, frames, swap, flags)
    depth = 1
    result = False
    returning = False
    while depth > 0:
        d = depth - 1
        a = stack[d]
        if returning and result:  # the pushed robot found a cell: so has this one
            _pull(d, a, floor, world, plan, frames)
            depth -= 1
            continue
        returning = False
        pushed = _try_next(d, a, world, plan, frames)
        if pushed >= 0:
            _open(depth, pushed, floor, world, plan, frames, swap, flags)
            depth += 1
            continue
        result = pushed == NO_ROBOT
        if result:
            _pull(d, a, floor, world, plan, frames)
        else:
            nxt[a] = pos[a]
            occ_next[pos[a]] = a
        depth -= 1
        returning = True
    return result


@njit(cache=True)
def _pibt(floor, world, order, fixed_next, swap, flags):  # pragma: no cover - compiled
    """One PIBT step; returns (next cells, robot that could not leave a fixed robot's
    target or NO_ROBOT)."""
    indptr = floor[0]
    pos = world[0]
    n = pos.shape[0]
    n_cells = indptr.shape[0] - 1
    max_degree = 0
    for u in range(n_cells):
        max_degree = max(max_degree, indptr[u + 1] - indptr[u])
    nxt = np.full(n, -1, dtype=np.int64)
    occ_now = np.full(n_cells, NO_ROBOT, dtype=np.int64)
    occ_next = np.full(n_cells, NO_ROBOT, dtype=np.int64)
    for a in range(n):
        occ_now[pos[a]] = a
        if fixed_next[a] >= 0:
            nxt[a] = fixed_next[a]
            occ_next[fixed_next[a]] = a
    plan = (nxt, occ_now, occ_next)
    frames = (
        np.empty(n, dtype=np.int64),  # stack: robots, each waiting for the one above
        np.empty((n, max_degree + 1), dtype=np.int64),  # candidates per frame
        np.empty(n, dtype=np.int64),  # how many candidates
        np.empty(n, dtype=np.int64),  # how many tried
        np.empty(n, dtype=np.int64),  # swap partner or NO_ROBOT
        np.empty(max_degree + 1, dtype=np.float64),  # sort keys
    )
    for i in range(n):  # robots standing where a fixed robot goes must leave first
        f = order[i]
        if fixed_next[f] < 0:
            continue
        k = occ_now[fixed_next[f]]
        if (
            k != NO_ROBOT
            and nxt[k] < 0
            and not _plan_from(k, floor, world, plan, frames, swap, flags)
        ):
            return nxt, k
    for i in range(n):
        a = order[i]
        if nxt[a] < 0:
            _plan_from(a, floor, world, plan, frames, swap, flags)
    return nxt, NO_ROBOT


def pibt_step(
    indptr: np.ndarray,
    indices: np.ndarray,
    positions: np.ndarray,
    goals: np.ndarray,
    tables: np.ndarray,
    table_of: np.ndarray,
    priority: np.ndarray,
    *,
    fixed: np.ndarray | None = None,
    frozen: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    swap: bool = False,
    free_first: bool = False,
    one_way: bool = False,
) -> np.ndarray:
    """The next cell of every robot, one PIBT step for all robots jointly.

    `positions` and `goals` are cells, one per robot; `tables[table_of[i]]` is robot i's
    distance table (`DistanceTables.pool` and `.rows(goals)`); robots with a higher `priority`
    plan first. `fixed[i] >= 0` is robot i's next cell, decided already (-1: plan it);
    `frozen[i]` True keeps robot i where it is. Ties between equally near candidates go by
    `rng` (drawn afresh each call) or else by cell id; with `free_first` a cell no robot stands
    in goes before an equally near one a robot stands in (a push that is not needed is not
    made: Okumura's tie-break in LaCAM's PIBT). With `one_way` (a floor with one-way moves)
    no robot enters a cell from which its goal cannot be reached, nor a pocket other than its
    goal (see `_candidates`). The answer has no two
    robots in one cell, no two robots swapping cells, every move along an edge or a wait,
    and the fixed and frozen robots where they were told. A `ValueError` names bad input:
    robots sharing a cell, fixed moves that are not edges or that collide, or a robot that
    cannot leave the cell a fixed robot moves into.
    """
    indptr = np.asarray(indptr, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    pos = np.asarray(positions, dtype=np.int64)
    n, n_cells = pos.shape[0], indptr.shape[0] - 1
    if n and (pos.min() < 0 or pos.max() >= n_cells):
        raise ValueError(f"robot positions must lie in 0..{n_cells - 1}")
    if np.unique(pos).size != n:
        raise ValueError("two robots stand in one cell")
    fixed_next = _fixed_moves(indptr, indices, pos, fixed, frozen)
    order = np.argsort(-np.asarray(priority, dtype=np.float64), kind="stable")
    if rng is not None:
        tie = rng.random(n_cells)
    else:
        tie = np.arange(n_cells, dtype=np.float64) / max(n_cells, 1)
    world = (
        pos,
        np.asarray(goals, dtype=np.int64),
        np.asarray(tables, dtype=np.int32),
        np.asarray(table_of, dtype=np.int64),
        tie,
    )
    flags = (bool(free_first), bool(one_way))
    nxt, stuck = _pibt((indptr, indices), world, order, fixed_next, swap, flags)
    if stuck != NO_ROBOT:
        raise ValueError(
            f"robot {stuck} at cell {pos[stuck]} cannot leave the cell a fixed robot moves into"
        )
    return nxt


def _fixed_moves(
    indptr: np.ndarray,
    indices: np.ndarray,
    pos: np.ndarray,
    fixed: np.ndarray | None,
    frozen: np.ndarray | None,
) -> np.ndarray:
    """Per robot its decided next cell or -1, checked: moves along edges, no two robots
    in one cell, no swap among them."""
    n = pos.shape[0]
    fixed_next = np.full(n, -1, dtype=np.int64)
    if fixed is not None:
        fixed = np.asarray(fixed, dtype=np.int64)
        if fixed.shape != (n,):
            raise ValueError(f"fixed must hold one cell (or -1) per robot, {n} robots")
        fixed_next[:] = fixed
    if frozen is not None:
        frozen = np.asarray(frozen, dtype=bool)
        if frozen.shape != (n,):
            raise ValueError(f"frozen must hold one flag per robot, {n} robots")
        clash = np.flatnonzero(frozen & (fixed_next >= 0) & (fixed_next != pos))
        if clash.size:
            raise ValueError(f"robot {clash[0]} is both frozen and fixed to another cell")
        fixed_next[frozen] = pos[frozen]
    decided = np.flatnonzero(fixed_next >= 0)
    targets = fixed_next[decided]
    if np.unique(targets).size != targets.size:
        raise ValueError("two fixed robots go to one cell")
    occupant = dict(zip(pos.tolist(), range(n), strict=True))
    for robot, target in zip(decided.tolist(), targets.tolist(), strict=True):
        here = int(pos[robot])
        if target != here and target not in indices[indptr[here] : indptr[here + 1]]:
            raise ValueError(f"fixed robot {robot}: no move from cell {here} to cell {target}")
        other = occupant.get(target)
        if other is not None and other != robot and fixed_next[other] == here:
            raise ValueError(f"fixed robots {robot} and {other} would swap cells")
    return fixed_next


class PibtPlanner:
    """Lifelong PIBT: `plan(positions, goals)` once per step returns every robot's next cell.

    Priorities follow the paper: each robot starts with a distinct fraction in [0, 1) (drawn
    from `rng`, or i / n), gains 1 every step it is away from its goal and falls back to its
    fraction when it stands on its goal or gets a new one. The goals belong to the caller (the
    task layer): the planner only reads them. `swap` turns on the corridor swap operation,
    `free_first` the tie-break to free cells (see `pibt_step`); `costs` (per edge) make the
    distance tables cheapest costs (see `DistanceTables`). A floor with one-way moves is
    planned `one_way` (see `pibt_step`).
    `max_tables` must cover the distinct goals of one step; by default the fleet size plus
    `EXTRA_TABLES` (kept for goals that come back), fixed at the first `plan`.
    """

    def __init__(
        self,
        indptr: np.ndarray,
        indices: np.ndarray,
        *,
        max_tables: int | None = None,
        rng: np.random.Generator | None = None,
        swap: bool = False,
        costs: np.ndarray | None = None,
        free_first: bool = False,
    ) -> None:
        self.indptr = np.asarray(indptr, dtype=np.int64)
        self.indices = np.asarray(indices, dtype=np.int64)
        self.one_way = is_one_way(self.indptr, self.indices)
        self._max_tables = max_tables
        self._costs = costs
        self.tables: DistanceTables | None = None
        self.rng = rng
        self.swap = swap
        self.free_first = free_first
        self.priority: np.ndarray | None = None
        self._fraction = np.empty(0)
        self._last_goals = np.empty(0, dtype=np.int64)

    def plan(
        self,
        positions: np.ndarray,
        goals: np.ndarray,
        *,
        fixed: np.ndarray | None = None,
        frozen: np.ndarray | None = None,
    ) -> np.ndarray:
        """Next cell per robot (see `pibt_step` for `fixed` and `frozen`)."""
        pos = np.asarray(positions, dtype=np.int64)
        goals = np.asarray(goals, dtype=np.int64)
        n = pos.shape[0]
        if goals.shape != (n,):
            raise ValueError(f"goals must hold one cell per robot, {n} robots")
        if self.tables is None:
            max_tables = self._max_tables or n + EXTRA_TABLES
            self.tables = DistanceTables(self.indptr, self.indices, max_tables, self._costs)
        if self.priority is None:
            order = self.rng.permutation(n) if self.rng is not None else np.arange(n)
            self._fraction = order / max(n, 1)
            self.priority = self._fraction.copy()
        elif self.priority.shape != (n,):
            raise ValueError(f"the fleet changed size: {self.priority.shape[0]} robots, now {n}")
        else:
            done = (pos == goals) | (goals != self._last_goals)
            self.priority = np.where(done, self._fraction, self.priority + 1.0)
        self._last_goals = goals.copy()
        rows = self.tables.rows(goals)
        return pibt_step(
            self.indptr,
            self.indices,
            pos,
            goals,
            self.tables.pool,
            rows,
            self.priority,
            fixed=fixed,
            frozen=frozen,
            rng=self.rng,
            swap=self.swap,
            free_first=self.free_first,
            one_way=self.one_way,
        )
