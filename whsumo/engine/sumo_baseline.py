"""`--controller sumo`: the "what if we just used SUMO" baseline, in the same SUMO world.

Tasks are published, allocated to the nearest free robot and serviced exactly as under whsumo's
controller, but a robot with a new goal is simply given SUMO's own fastest route to its
station's parkingArea and parks there: no sectors, no heat-map, no reservations, no entryways,
no junction guard. SUMO's car-following and right-of-way are all the coordination there is, so
this run may collide (counted) and lock up (reported as a deadlock); that is its point.
"""

from __future__ import annotations

from whsumo.engine.cosim import SumoEngine
from whsumo.engine.robots import MOVING_STATES
from whsumo.sim import SimError


class SumoBaselineEngine(SumoEngine):
    """SumoEngine with SUMO, not whsumo, routing and resolving conflicts."""

    def _unjam(self, t: int) -> None:
        return None

    def _grants(self) -> None:
        return None

    def _plan(self, closed: frozenset[int]) -> dict[int, int]:
        """Every connected robot on its way somewhere; its command is its goal station."""
        fleet = self.fleet
        return {r: fleet.goal[r] for r in range(fleet.n)
                if fleet.connected[r] and fleet.state[r] in MOVING_STATES}

    def _issue_commands(self, robots: list[int], delayed) -> None:
        for robot in robots:
            station = self.station_of_cell[self.fleet.goal[robot]]
            if self.sim.station_of(robot) == station or self.states.junction[robot]:
                continue  # already heading there, or inside a junction (routed once out)
            try:
                edges = self.sim.route_to(robot, station)
                self.sim.park_at(robot, station, edges, self.sim.places.service_s)
            except SimError:
                continue  # e.g. too close to brake for it now: tried again next step
