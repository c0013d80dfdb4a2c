"""Making way on a two-way floor: which standing robots must move aside, and to where.

On the field's floors a robot with no task waits where it is (there is no robot station to go
back to): the motion level plans it last, with its own cell as goal, so it steps aside when a
robot planned before it needs its cell; robots that stand still for a while (idle at the
start, dwelling) are planned around. Two cases resolve slowly or never that way: a waiting
robot on the cell another robot's errand needs (its plan keeps it there until the other is
next to it), and standing robots that cut a robot off from its goal. Each step
`Ways.in_the_way` finds the free standing robots of both cases: those on a wanted goal cell,
and, for every robot that has made no progress for `STALLED_STEPS` steps and cannot reach its
goal without passing a standing robot, those on its shortest path. `Ways.aside` picks where
each goes: the nearest cell, breadth first over the moves, that no robot stands on, heads for
or needs (an endpoint cell only when nothing else is left). With 10,000 robots on a floor of
tens of thousands of cells these searches are most of the task level's time, so they run
compiled (numba) over the floor's moves as compressed rows, with cell sets as masks; they
visit cells in the order of the successor lists, so they find what a plain breadth-first
search over those lists finds.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np
from numba import njit

from whsumo.plan.pibt import csr_from_successors

STALLED_STEPS = 3  # steps without progress before a robot's way is looked at
RECHECK_EVERY = 5  # and again every this many steps while it stays stalled
# Ways looked at per step at most: each is a search over the floor, and a jam of thousands of
# robots must not cost thousands of them in one step (the others wait for their next turn).
MAX_WAY_CHECKS = 32
NO_CELL = -1
NO_ROBOT = -1


class Ways:
    """The searches of making way over one floor (`succ`: each cell's successors, in the
    order a search tries them)."""

    def __init__(self, succ: Sequence[Sequence[int]]) -> None:
        self.n_cells = len(succ)
        self.indptr, self.indices = csr_from_successors(succ)
        self._nowhere = np.zeros(self.n_cells, dtype=np.bool_)

    def mask(self, cells: Collection[int]) -> np.ndarray:
        """`cells` as a bool mask over the floor's cells."""
        mask = np.zeros(self.n_cells, dtype=np.bool_)
        if cells:
            mask[np.fromiter(cells, dtype=np.int64, count=len(cells))] = True
        return mask

    def in_the_way(
        self,
        free_standing: dict[int, int],
        standing: Collection[int],
        movers: Sequence[tuple[int, int, int]],
        step: int,
    ) -> tuple[list[int], set[int]]:
        """(the robots to move aside, the cells they must keep clear).

        `free_standing` maps cell -> robot for robots that stand and may move (no task);
        `standing` every cell where a robot stands still; `movers` (cell, goal, last progress)
        of the robots heading for a goal."""
        ways = np.asarray(movers, dtype=np.int64).reshape(-1, 3)
        cells, goals, last_progress = ways[:, 0], ways[:, 1], ways[:, 2]
        robot_at = np.full(self.n_cells, NO_ROBOT, dtype=np.int64)
        if free_standing:
            robot_at[np.fromiter(free_standing, dtype=np.int64, count=len(free_standing))] = (
                np.fromiter(free_standing.values(), dtype=np.int64, count=len(free_standing))
            )
        on_goals = robot_at[goals[goals != cells]]
        stalled = step - last_progress
        due = (stalled >= STALLED_STEPS) & ((stalled - STALLED_STEPS) % RECHECK_EVERY == 0)
        looked_at = np.flatnonzero(due)[:MAX_WAY_CHECKS]
        cut_off = np.empty(0, dtype=np.int64)
        if looked_at.size:
            cut_off = _cut_off_paths(
                self.indptr, self.indices, cells[looked_at], goals[looked_at], self.mask(standing)
            )
        blockers = np.concatenate((on_goals, robot_at[cut_off]))
        needed = set(goals.tolist())
        needed.update(cut_off.tolist())
        return np.unique(blockers[blockers != NO_ROBOT]).tolist(), needed

    def aside(
        self,
        starts: Sequence[int],
        taken: Collection[int],
        needed: Collection[int],
        endpoints: Collection[int],
        standing: Collection[int] = (),
    ) -> list[int | None]:
        """Where each robot at `starts` goes aside, in turn: the nearest cell that is not
        `taken` (nor chosen for a robot before it), not `needed` and no endpoint; failing
        that the nearest neither taken nor needed; None if there is none. The search does
        not pass `standing` robots (a robot cannot drive through them)."""
        if not starts:
            return []
        chosen = _aside_all(
            self.indptr,
            self.indices,
            np.asarray(starts, dtype=np.int64),
            self.mask(taken),
            self.mask(needed),
            self.mask(endpoints),
            self.mask(standing),
        )
        return [None if c == NO_CELL else c for c in chosen.tolist()]

    def path(self, start: int, goal: int, avoid: Collection[int] = ()) -> list[int] | None:
        """A shortest path start -> goal (breadth first) that enters no `avoid` cell but the
        goal, or None."""
        blocked = self.mask(avoid) if avoid else self._nowhere
        found = _path(self.indptr, self.indices, start, goal, blocked, _scratch(self.n_cells))
        return None if found.size == 0 else found.tolist()


def _scratch(n_cells: int) -> tuple[np.ndarray, np.ndarray]:
    return np.full(n_cells, NO_CELL, dtype=np.int64), np.empty(n_cells, dtype=np.int64)


@njit(cache=True)
def _path(indptr, indices, start, goal, avoid, scratch):  # pragma: no cover - compiled
    """A shortest path start -> goal entering no `avoid` cell but the goal (an empty array if
    there is none); `scratch` (parents, all NO_CELL, and a queue) is left as it was."""
    if start == goal:
        return np.array([start], dtype=np.int64)
    parent, queue = scratch
    parent[start] = start
    queue[0] = start
    head, tail = 0, 1
    found = False
    while head < tail and not found:
        cell = queue[head]
        head += 1
        for e in range(indptr[cell], indptr[cell + 1]):
            other = indices[e]
            if parent[other] != NO_CELL or (avoid[other] and other != goal):
                continue
            parent[other] = cell
            if other == goal:
                found = True
                break
            queue[tail] = other
            tail += 1
    length = 0
    if found:
        at = goal
        length = 1
        while at != start:
            at = parent[at]
            length += 1
    path = np.empty(length, dtype=np.int64)
    if found:
        at = goal
        for i in range(length - 1, -1, -1):
            path[i] = at
            at = parent[at]
    for i in range(tail):  # the goal is never queued: its parent is reset on its own
        parent[queue[i]] = NO_CELL
    parent[goal] = NO_CELL
    return path


@njit(cache=True)
def _cut_off_paths(indptr, indices, cells, goals, standing):  # pragma: no cover - compiled
    """The cells of the shortest paths of the robots at `cells` to `goals` that are cut off by
    the `standing` cells (no way round them), one after the other."""
    n_cells = indptr.shape[0] - 1
    scratch = (np.full(n_cells, NO_CELL, dtype=np.int64), np.empty(n_cells, dtype=np.int64))
    nowhere = np.zeros(n_cells, dtype=np.bool_)
    out = np.empty(0, dtype=np.int64)
    for i in range(cells.shape[0]):
        if _path(indptr, indices, cells[i], goals[i], standing, scratch).size > 0:
            continue  # a way round the standing robots exists: traffic, not a blockade
        path = _path(indptr, indices, cells[i], goals[i], nowhere, scratch)
        if path.size > 0:
            out = np.concatenate((out, path))
    return out


@njit(cache=True)
def _aside_all(indptr, indices, starts, taken, needed, endpoints, standing):  # pragma: no cover
    """`Ways.aside` for every start in turn; a chosen cell is taken for those after it."""
    n_cells = indptr.shape[0] - 1
    seen = np.zeros(n_cells, dtype=np.bool_)
    queue = np.empty(n_cells, dtype=np.int64)
    chosen = np.full(starts.shape[0], NO_CELL, dtype=np.int64)
    for i in range(starts.shape[0]):
        start = starts[i]
        seen[start] = True
        queue[0] = start
        head, tail = 0, 1
        fallback = NO_CELL
        found = NO_CELL
        while head < tail and found == NO_CELL:
            cell = queue[head]
            head += 1
            for e in range(indptr[cell], indptr[cell + 1]):
                other = indices[e]
                if seen[other] or standing[other]:
                    continue
                seen[other] = True
                queue[tail] = other
                tail += 1
                if taken[other] or needed[other]:
                    continue
                if not endpoints[other]:
                    found = other
                    break
                if fallback == NO_CELL:
                    fallback = other
        for j in range(tail):
            seen[queue[j]] = False
        cell = found if found != NO_CELL else fallback
        chosen[i] = cell
        if cell != NO_CELL:
            taken[cell] = True
    return chosen
