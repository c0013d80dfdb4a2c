"""K-step redundancy for robots that lost their radio link (paper, IV.B.3).

A disconnected robot keeps following the road-level path it was last given for at most K moves,
and stops early at its sector's exit-way. The coordinator cannot see it, so it estimates the
robot's reach from the same last path: the robot's cell plus the next cells of that path, up to
K moves, cut at the first exit-way. Those cells are closed to other robots, and robots already
inside them are halted, until the link is back. `KStepRedundancy` is that bookkeeping in the
controller: the closure of every disconnected robot and when it went offline. In SUMO the robot
may also still drive to the end of the movement authority it was last given; the world reports
those cells with the link loss and they are closed too.
"""

from __future__ import annotations

from collections.abc import Container, Sequence


def spatial_route(plan: Sequence[int]) -> list[int]:
    """The cells of a space-time plan in order, waits removed."""
    route: list[int] = []
    for cell in plan:
        if not route or route[-1] != cell:
            route.append(cell)
    return route


def k_step_reach(plan: Sequence[int], position: int, k: int, exitways: Container[int]) -> list[int]:
    """Cells a disconnected robot at `position` may still reach following `plan` (K moves)."""
    route = spatial_route(plan)
    if position not in route:
        return [position]
    i = route.index(position)
    reach = [position]
    if position in exitways:
        return reach
    for cell in route[i + 1 : i + 1 + k]:
        reach.append(cell)
        if cell in exitways:
            break
    return reach


def next_move_disconnected(
    plan: Sequence[int], position: int, moves_done: int, k: int, exitways: Container[int]
) -> int:
    """Where a disconnected robot goes next on its own: one cell along its last plan, or stay."""
    if moves_done >= k or position in exitways:
        return position
    route = spatial_route(plan)
    # It lost the link at route[0] or route[1] and has made `moves_done` moves since: look for
    # its cell from there on, so a route that comes back to a cell is still followed forwards.
    i = next((j for j in range(moves_done, len(route)) if route[j] == position), None)
    if i is None:
        return position
    return route[i + 1] if i + 1 < len(route) else position


class KStepRedundancy:
    """The cells closed for disconnected robots (`closures`: robot -> cells) and the step each
    went offline (`offline_since`)."""

    def __init__(
        self, exitways: Sequence[Container[int]], sector_of: Sequence[int], k: int
    ) -> None:
        self.exitways = exitways
        self.sector_of = sector_of
        self.k = k
        self.closures: dict[int, tuple[int, ...]] = {}
        self.offline_since: dict[int, int] = {}

    def lost(
        self,
        robot: int,
        step: int,
        last_plan: Sequence[int],
        position: int,
        authority: Sequence[int] = (),
    ) -> None:
        """`robot` lost its link at `step`: close its K-step reach along `last_plan`, and the
        cells of its movement `authority` beyond that reach."""
        cells = k_step_reach(last_plan, position, self.k, self.exitways[self.sector_of[position]])
        cells += [c for c in authority if c not in cells]
        self.closures[robot] = tuple(cells)
        self.offline_since[robot] = step

    def back(self, robot: int, step: int) -> int:
        """`robot`'s link is back: its cells reopen; returns the step it went offline."""
        del self.closures[robot]
        return self.offline_since.pop(robot, step)

    def closed_cells(self) -> frozenset[int]:
        """Every cell closed for some disconnected robot."""
        return frozenset(c for cells in self.closures.values() for c in cells)
