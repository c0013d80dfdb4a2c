"""Entryway reservation (paper, IV.B): a robot crosses into the next sector only with its grant.

A robot at the exit-way of its sector asks the next sector for the entryway its route crosses
into; the entryway is granted to one robot at a time, and never while it lies in a cell closed
for a disconnected robot. The grant is held until the robot has passed the entryway (it is no
longer in the exit-way or the entryway) or has gone another way. While it waits outside, the
robot is planned by the sector it enters (it plans from the entryway it holds).

Where sectors meet both ways at one cell pair (the tiles of a two-way grid floor), robots could
hold each other's cells in a ring (two facing each other across a border, four round a corner
where four tiles meet), and none could move: an entryway is not granted when the robot standing
in it holds, through a chain of such grants, the asking robot's own cell, nor while a robot
that nobody plans (served there, parked) stands in it.
"""

from __future__ import annotations

from collections.abc import Callable, Container, Sequence

from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.robots import MOVING_STATES, Fleet


class EntrywayReservations:
    """Who holds which entryway: `entry_holder` (entryway cell -> robot) and its inverse
    `holding` (robot -> entryway cell)."""

    def __init__(self, floor: FloorIndex) -> None:
        self.floor = floor
        self.entry_holder: dict[int, int] = {}
        self.holding: dict[int, int] = {}

    def release(self, pos: Sequence[int]) -> None:
        """An entryway is held until its robot has passed it (or gone another way)."""
        exits_of_entry = self.floor.exits_of_entry
        for entry, robot in list(self.entry_holder.items()):
            if pos[robot] != entry and pos[robot] not in exits_of_entry[entry]:
                del self.entry_holder[entry]
                del self.holding[robot]

    def grant(
        self, fleet: Fleet, closed: Container[int], wanted: Callable[[int, int, int], int | None]
    ) -> None:
        """Grant free entryways to the robots that want one: `wanted(robot, cell, sector)` is
        the entryway a connected, moving robot without a grant asks for now (None: none)."""
        sector_of = self.floor.sector_of
        at = {cell: robot for robot, cell in enumerate(fleet.pos)}
        for robot in range(fleet.n):
            cell = fleet.pos[robot]
            held = self.holding.get(robot)
            if (
                held is not None
                and held != cell
                or not fleet.connected[robot]
                or fleet.state[robot] not in MOVING_STATES
            ):
                continue
            entry = wanted(robot, cell, sector_of[cell])
            if entry is None or entry == held:
                continue
            if entry in self.entry_holder or entry in closed:
                continue
            there = at.get(entry)
            if there is not None and (
                not fleet.connected[there]
                or fleet.state[there] not in MOVING_STATES
                or self._closes_cycle(robot, there, at, fleet.pos)
            ):
                continue
            if held is not None:
                # It stands in the entryway it holds, which is also an exit-way of that sector
                # (a tile of a two-way floor it is to leave again): the new grant replaces it.
                del self.entry_holder[held]
            self.entry_holder[entry] = robot
            self.holding[robot] = entry

    def _closes_cycle(self, robot: int, there: int, at: dict[int, int], pos: Sequence[int]) -> bool:
        """Would `robot` wait for itself: does the chain of entryways held, from the robot
        `there`, lead back to it?"""
        seen: set[int] = set()
        while there not in seen:
            if there == robot:
                return True
            seen.add(there)
            held = self.holding.get(there)
            if held is None or held == pos[there] or held not in at:
                return False
            there = at[held]
        return False
