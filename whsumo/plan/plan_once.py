"""The plan-once baseline coordinator: each leg is planned once, robots wait on conflict.

When a robot gets a goal its whole cell path is fixed along its sector route (shortest inside
each sector); every step it moves to the next cell of that path when the cell is free, and waits
otherwise. It crosses into the next sector only with the entryway granted. When a disconnected
robot's link is back, every robot of its sector is routed and planned again. No rolling
replanning: this is what the paper's rolling planning is compared with (`--no-rolling`).
"""

from __future__ import annotations

from whsumo.plan.coordination import (
    ControllerParts,
    sector_agents,
)
from whsumo.plan.motion import Agent, Reservations
from whsumo.plan.robots import MOVING_STATES


class PlanOnceCoordinator:
    """Fixed paths per leg (`fixed_path`: robot -> cells), followed with waits."""

    parts: ControllerParts  # given by attach(), before the first step

    def __init__(self, horizon: int) -> None:
        self.horizon = horizon
        self.fixed_path: list[list[int]] = []

    def attach(self, parts: ControllerParts) -> None:
        self.parts = parts
        self.fixed_path = [[] for _ in range(parts.fleet.n)]

    def prepare(self, step: int) -> None:
        return None

    def goal_set(self, robot: int) -> None:
        self.fixed_path[robot] = self._full_path(robot)

    def link_back(self, robot: int) -> None:
        """Its sector is routed and planned again, every connected robot on its way in it."""
        parts = self.parts
        fleet, sector_of = parts.fleet, parts.floor.sector_of
        sector = sector_of[fleet.pos[robot]]
        for r in range(fleet.n):
            if (
                fleet.connected[r]
                and fleet.state[r] in MOVING_STATES
                and sector_of[fleet.pos[r]] == sector
            ):
                parts.routing.reroute(r)
                self.fixed_path[r] = self._full_path(r)

    def wanted_entryway(self, robot: int, cell: int, sector: int) -> int | None:
        """The next cell of its fixed path, when that cell lies in the next sector."""
        path = self._path_through(robot, cell)
        i = path.index(cell)
        if i + 1 >= len(path) or self.parts.floor.sector_of[path[i + 1]] == sector:
            return None
        return path[i + 1]

    def plan(
        self, step: int, closed: frozenset[int], blocked_behind: frozenset[int]
    ) -> dict[int, list[int]]:
        parts = self.parts
        by_sector, leaving = sector_agents(
            parts, step, closed, blocked_behind, with_local_goals=False
        )
        plans: dict[int, list[int]] = {}
        for sector in sorted(by_sector):
            reservations = Reservations.kept(
                (r, parts.fleet.pos[r]) for r in leaving.get(sector, ())
            )
            plans.update(self._plan_fixed(by_sector[sector], reservations, closed))
        return plans

    def _path_through(self, robot: int, cell: int) -> list[int]:
        """The robot's fixed path, planned again from `cell` if it is no longer on it (in
        SUMO a robot observed in the cell behind or ahead of where its path has it)."""
        if cell not in self.fixed_path[robot]:
            self.parts.routing.reroute(robot)
            self.fixed_path[robot] = self._full_path(robot)
        return self.fixed_path[robot]

    def _full_path(self, robot: int) -> list[int]:
        """The whole cell path to the goal along the robot's current sector route."""
        parts = self.parts
        fleet, floor = parts.fleet, parts.floor
        path = [fleet.pos[robot]]
        route = fleet.route[robot]
        last = fleet.goal[robot]
        assert last is not None, "a leg's path is planned only towards a goal"
        for i, sector in enumerate(route):
            goal = last if i + 1 == len(route) else floor.crossing[(sector, route[i + 1])][0]
            dist = floor.dist(goal)
            cell = path[-1]
            while cell != goal:
                options = [c for c in floor.succ[cell] if c in dist]
                cell = min(options, key=lambda c: (dist[c], c))
                path.append(cell)
            if i + 1 < len(route):
                path.append(floor.crossing[(sector, route[i + 1])][1])
        return path

    def _plan_fixed(
        self, agents: list[Agent], reservations: Reservations, closed: frozenset[int]
    ) -> dict[int, list[int]]:
        """Follow the fixed path, wait whenever the next cell is taken."""
        sector_of, holding = self.parts.floor.sector_of, self.parts.entryways.holding
        for agent in agents:
            reservations.vertex[(agent.start, 0)] = agent.id
            reservations.vertex.setdefault((agent.start, 1), agent.id)
        plans = {}
        for agent in sorted(agents, key=lambda a: a.priority):
            if reservations.vertex.get((agent.start, 1)) == agent.id:
                del reservations.vertex[(agent.start, 1)]
            path = self._path_through(agent.id, agent.start)
            i = path.index(agent.start)
            nxt = path[i + 1] if i + 1 < len(path) else agent.start
            crossing = sector_of[nxt] != sector_of[agent.start]
            if (
                agent.halted
                or nxt in closed
                or not reservations.move_ok(agent.start, nxt, 0, agent.id)
                or (crossing and holding.get(agent.id) != nxt)
            ):
                nxt = agent.start
            # The rest of the fixed path as the plan (the K-step closure reads only its first K
            # moves; the SUMO world needs to see a junction crossing through to its exit). A
            # robot that waits still has its next cell ahead: the plan goes on from there, not
            # one cell further (that would be a jump, which the world refuses).
            ahead = i + 1 if nxt == agent.start else i + 2
            plans[agent.id] = [agent.start, nxt] + path[ahead : i + 1 + self.horizon]
            reservations.vertex[(nxt, 1)] = agent.id
        return plans
