"""Junction connection reservations for continuous motion (the SUMO engine's junction rule).

In SUMO a robot crosses a junction on one connection (an internal lane), and two robots on
connections that cross or merge can collide; SUMO's own right-of-way did not prevent that at 1 m
geometry (docs/cosim-notes.md). `JunctionGuard` is the coordinator's rule instead: a robot may
drive past its stop line only while it holds its connection, and a connection is granted only
when it is compatible (not a foe) with every connection already held at that junction. Grants
go in request order; a robot holds at most one connection and releases it once its rear has
left the junction. Pure code over foe matrices (numpy booleans), no SUMO here.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


class JunctionGuard:
    """Who holds which connection of which junction; grants only compatible connections."""

    def __init__(self, foes: Mapping[str, np.ndarray]) -> None:
        self.foes = {j: np.asarray(m, dtype=bool) for j, m in foes.items()}
        # junction -> robot -> link it holds there
        self.held: dict[str, dict[int, int]] = {j: {} for j in self.foes}
        self.where: dict[int, tuple[str, int]] = {}  # robot -> (junction, link)

    def request(self, robot: int, junction: str, link: int) -> bool:
        """Grant `robot` connection `link` of `junction` if no held connection is its foe.

        A robot already holding that connection keeps it (True); holding another one, it is
        refused until it has released it.
        """
        current = self.where.get(robot)
        if current is not None:
            return current == (junction, link)
        foes = self.foes[junction]
        if any(foes[link, other] for other in self.held[junction].values()):
            return False
        self.held[junction][robot] = link
        self.where[robot] = (junction, link)
        return True

    def release(self, robot: int) -> None:
        """The robot has left its junction (or will not enter it after all)."""
        junction_link = self.where.pop(robot, None)
        if junction_link is not None:
            del self.held[junction_link[0]][robot]

    def holders(self, junction: str) -> dict[int, int]:
        """Robot -> connection, for every robot holding a connection of `junction`."""
        return dict(self.held[junction])
