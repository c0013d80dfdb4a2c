"""Sector-level path planning: A* on the weighted sector graph G (paper, IV.A).

`SectorRouter` holds G as flat arrays (edge tails, heads, centre distances, each sector's
edges as compressed rows) so the weights of all edges are refreshed with one numpy expression
per step; `route` is A* with the straight-line distance between sector centres as heuristic,
which never overestimates because every weight is at least the edge's centre distance. Heap
entries carry a counter so nodes are never compared. The search itself is compiled
(`whsumo.plan.sector_astar`): on large floors it is the controller's hottest loop.
`SectorRouter` is the `Router` policy whsumo ships; `SectorRouting` is the controller part that
keeps every robot's route on it.
"""

from __future__ import annotations

import math
from typing import Protocol

import networkx as nx
import numpy as np

from whsumo.plan.answers import check_cost, check_route
from whsumo.plan.entryways import EntrywayReservations
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.heat import edge_weights
from whsumo.plan.robots import MOVING_STATES, Fleet
from whsumo.plan.sector_astar import astar


class Router(Protocol):
    """The sector-level routing policy: paths over the sector graph G under the current traffic.

    It sees the heat map h and the abnormal-robot map l once per step (`update`: read-only
    numpy arrays indexed by sector id) and answers `route` (a list of sector ids from `source`
    to `target`, both included; a path may pass `source` or `target` on the way) and `cost`
    (the current cost of a sector path, to decide when a route has become too dear and is
    planned again).
    `route` must honour `first_hops` (the neighbours the robot can leave its sector towards)
    and `last_hops` (the sectors `target` may be entered from, where its station is reachable)
    and raise ValueError when no path exists. A route that breaks these rules (or a cost that
    is not a number) is a `PolicyError` (`whsumo.plan.answers`).
    """

    def update(self, heat: np.ndarray, lost: np.ndarray) -> None: ...

    def route(
        self,
        source: int,
        target: int,
        first_hops: list[int] | None = None,
        last_hops: list[int] | None = None,
    ) -> list[int]: ...

    def cost(self, path: list[int]) -> float: ...


class SectorRouter:
    """A* over the sector graph with weights w_ij = d_ij (1 + k_h h_j + k_l l_j)."""

    def __init__(self, graph: nx.DiGraph, kh: float, kl: float) -> None:
        self.kh, self.kl = kh, kl
        nodes = sorted(graph.nodes)
        self.n = len(nodes)
        self.centre = np.array([graph.nodes[n]["centre"] for n in nodes], dtype=float)
        edges = sorted(graph.edges)
        self.tail = np.array([u for u, _ in edges], dtype=np.int64)
        self.head = np.array([v for _, v in edges], dtype=np.int64)
        self.distance = np.array([graph.edges[e]["distance"] for e in edges], dtype=float)
        self.edge_index = {e: i for i, e in enumerate(edges)}
        # Compressed rows (edges are sorted, so each sector's edges are contiguous, by head).
        self.out_start = np.searchsorted(self.tail, np.arange(self.n + 1)).astype(np.int64)
        self.out_edge = np.arange(len(edges), dtype=np.int64)
        self.weights = self.distance.copy()
        self._weights_list = self.weights.tolist()
        self._every_entry = np.ones(self.n, dtype=np.bool_)
        self._to_target: dict[int, np.ndarray] = {}

    def update(self, heat: np.ndarray, lost: np.ndarray) -> None:
        """Refresh every edge weight from the current heat and abnormal maps."""
        self.weights = edge_weights(self.distance, self.head, heat, lost, self.kh, self.kl)
        self._weights_list = self.weights.tolist()

    def cost(self, path: list[int]) -> float:
        """Current weight of a sector path."""
        w = self._weights_list
        return sum(w[self.edge_index[(a, b)]] for a, b in zip(path, path[1:], strict=False))

    def route(
        self,
        source: int,
        target: int,
        first_hops: list[int] | None = None,
        last_hops: list[int] | None = None,
    ) -> list[int]:
        """Cheapest sector path from `source` to `target` under the current weights.

        `first_hops` restricts the first step to those neighbours (a robot on a lane that
        leaves its sector can only go where that lane goes); `last_hops` restricts the sector
        the target is entered from (a station is reached only from its own lane). The path may
        pass through `source` or `target` on the way, and may end where it started.
        """
        if first_hops is None:
            if source == target:
                return [source]
            first_hops = self.head[self.out_start[source] : self.out_start[source + 1]].tolist()
        if last_hops is None:
            entry_ok = self._every_entry
        else:
            entry_ok = np.zeros(self.n, dtype=np.bool_)
            entry_ok[last_hops] = True
        edge_index = self.edge_index
        path = astar(
            source,
            target,
            np.array(first_hops, dtype=np.int64),
            np.array([edge_index[(source, v)] for v in first_hops], dtype=np.int64),
            entry_ok,
            self.out_start,
            self.head,
            self.out_edge,
            self.weights,
            self._straight_line(target),
        )
        if not len(path):
            raise ValueError(f"no sector path from {source} to {target}")
        return path.tolist()

    def _straight_line(self, target: int) -> np.ndarray:
        """Every sector centre's straight-line distance to `target`'s: A*'s heuristic, kept
        per target. Python's `math.hypot`, as the search has always used: the C library's hypot
        differs from it in the last bit for about 0.6 % of arguments, which is enough to order
        two keys that tie the other way and so to pick another of two equally cheap routes."""
        table = self._to_target.get(target)
        if table is None:
            dx = (self.centre[:, 0] - self.centre[target, 0]).tolist()
            dy = (self.centre[:, 1] - self.centre[target, 1]).tolist()
            table = self._to_target[target] = np.array(list(map(math.hypot, dx, dy)))
        return table


class SectorRouting:
    """Each robot's sector path to its goal, kept on the heat-map (the controller's routing part).

    A robot's route is its list of sectors, current first, with the cost of each hop when it
    was planned. It is planned when the robot gets a goal, advanced when the robot enters the
    next sector and planned again there when the rest has become dearer than
    `reroute_threshold` allows; a robot that cannot reach its exit-way from where it is gets a
    new one. `unjam` sends robots stuck for `unjam_steps` out of another open exit. The sector
    graph search itself is the `router` policy (`Router`: `SectorRouter` by default).

    The routes are the motion level's own state: the coordinator it is handed to
    (`ControllerParts.routing`) steers them through these methods, and of the fleet they are
    all that is written here. The fleet, the entryway reservations and the router it reads
    are kept private: a coordinator sees them through its read-only views only.
    """

    def __init__(
        self,
        floor: FloorIndex,
        fleet: Fleet,
        router: Router,
        entryways: EntrywayReservations,
        reroute_threshold: float,
        unjam_steps: int,
    ) -> None:
        self.floor = floor
        self._fleet = fleet
        self._router = router
        self._entryways = entryways
        self.reroute_threshold = reroute_threshold
        self.unjam_steps = unjam_steps
        self.last_unjam = [0] * fleet.n
        # Cells of robots that stand in the road and are planned by nobody (served at a
        # drivable station, parked on a home cell): a crossing through one is taken last
        # (set each step by the coordinator).
        self.standing: frozenset[int] = frozenset()
        cell_m = floor.layout.cell_m
        self.sector_xy = [
            (s.centre[0] / cell_m - 0.5, s.centre[1] / cell_m - 0.5) for s in floor.layout.sectors
        ]
        # Robots stuck inside their goal's sector may leave it and come back (`unjam`) where
        # sectors meet at several crossings (two-way grid floors: packed one-cell aisles); on
        # the paper's floors they wait, as they always have.
        self.detours = any(len(pairs) > 1 for pairs in floor.crossings.values())

    def crossing(self, robot: int, sector: int, next_sector: int) -> tuple[int, int]:
        """The crossing (exit-way, entryway) the robot takes from `sector` into `next_sector`,
        its next route step: where sectors meet at several, the one on its way
        (`FloorIndex.crossing_towards`, aiming at the sector after or at the goal)."""
        floor = self.floor
        if len(floor.crossings[(sector, next_sector)]) == 1:
            return floor.crossings[(sector, next_sector)][0]
        route = self._fleet.route[robot]
        goal = self._fleet.goal[robot]
        aim = None
        if next_sector in route:
            i = route.index(next_sector)
            if i + 1 < len(route):
                aim = self.sector_xy[route[i + 1]]
            elif goal is not None:
                aim = floor.cell_xy[goal]
        standing, holder, pos = self.standing, self._entryways.entry_holder, self._fleet.pos

        def in_the_way(exit_cell: int, entry: int) -> bool:
            # a robot nobody plans stands there, or one stands in the entryway waiting to
            # cross the other way (it holds the exit-way): the two would wait on each other
            other = holder.get(exit_cell)
            facing = other is not None and other != robot and pos[other] == entry
            return facing or exit_cell in standing or entry in standing

        return floor.crossing_towards(sector, next_sector, self.probe(robot), aim, in_the_way)

    def probe(self, robot: int) -> int:
        """The road cell a robot plans from: its cell, its bay's lane cell, or the entryway it
        holds while still waiting outside."""
        cell = self._fleet.pos[robot]
        held = self._entryways.holding.get(robot)
        if held is not None and cell != held:
            return held
        return self.floor.succ[cell][0] if self.floor.is_bay[cell] else cell

    def reroute(self, robot: int, only: list[int] | None = None) -> None:
        """Sector path from where the robot plans from to its goal, leaving by an exit it can
        reach (one towards a sector in `only`, when that is possible)."""
        fleet, floor = self._fleet, self.floor
        goal = fleet.goal[robot]
        assert goal is not None, "a robot is routed only towards a goal"
        probe = self.probe(robot)
        sector = floor.sector_of[probe]
        if floor.sector_of[goal] == sector and probe in floor.dist(goal):
            route = [sector]
        else:
            hops = [
                n
                for n in floor.neighbours[sector]
                if any(probe in floor.dist(x) for x, _ in floor.crossings[(sector, n)])
            ]
            if only is not None and any(n in only for n in hops):
                hops = [n for n in hops if n in only]
            target = floor.sector_of[goal]
            reach_goal = floor.dist(goal)
            entries = [
                p
                for p in floor.predecessors[target]
                if any(e in reach_goal for _, e in floor.crossings[(p, target)])
            ]
            route = check_route(
                self._router,
                self._router.route(sector, target, hops, entries),
                sector,
                target,
                floor.neighbours,
                hops,
                entries,
            )
        fleet.route[robot] = route
        fleet.route_cost[robot] = [
            self._cost([a, b]) for a, b in zip(route, route[1:], strict=False)
        ]

    def _cost(self, path: list[int]) -> float:
        """The router's cost of `path`, checked (a number)."""
        return check_cost(self._router, self._router.cost(path), path)

    def unjam(self, t: int) -> None:
        """Robots stuck for `unjam_steps` take another exit of their sector, if they have one
        (with `detours`, robots stuck in their goal's sector too: out and back).

        Rolling planning keeps every single move safe, but robots that U-turn between two
        close junctions can wait on each other in a cycle; the paper's remedy for jams is to
        route around them, which also breaks such cycles. Deterministic: no random kicks.
        """
        fleet, floor = self._fleet, self.floor
        limit = self.unjam_steps
        occupied = None
        for robot in range(fleet.n):
            if (
                fleet.state[robot] not in MOVING_STATES
                or not fleet.connected[robot]
                or t - fleet.last_progress[robot] < limit
                or t - self.last_unjam[robot] < limit
            ):
                continue
            route = fleet.route[robot]
            if len(route) < 2 and not (self.detours and route):
                continue
            self.last_unjam[robot] = t
            if occupied is None:
                occupied = set(fleet.pos)
            # Another exit, and one that is open now: flipping between two blocked exits
            # would keep the robot where it is.
            sector = route[0]
            here = fleet.pos[robot]  # its own cell does not block it (it may stand on an exit)
            open_hops = [
                n
                for n in floor.neighbours[sector]
                if (len(route) < 2 or n != route[1])
                and any(not occupied & ({x, e} - {here}) for x, e in floor.crossings[(sector, n)])
            ]
            if not open_hops:
                continue
            if len(route) < 2:
                self._detour(robot, sector, open_hops[0])
            else:
                self.reroute(robot, only=open_hops)

    def _detour(self, robot: int, sector: int, hop: int) -> None:
        """Out to the neighbour `hop` and back: a robot stuck in its goal's sector (on a
        two-way floor, packed into an aisle with robots that must pass it) makes room."""
        route = [sector, hop, sector]
        self._fleet.route[robot] = route
        self._fleet.route_cost[robot] = [self._cost(route[:2]), self._cost(route[1:])]

    def local_goal(self, robot: int, sector: int) -> int:
        """Where the robot heads inside `sector`: its station, or the exit-way to the next sector.

        Entering a new sector advances the route; if the rest of the route has become too
        expensive (heat, abnormal robots) by more than the threshold, it is planned again.
        """
        fleet, floor = self._fleet, self.floor
        route = fleet.route[robot]
        if not route or route[0] != sector:
            if len(route) > 1 and route[1] == sector:
                route.pop(0)
                fleet.route_cost[robot].pop(0)
                if len(route) > 1:
                    planned = sum(fleet.route_cost[robot])
                    if self._cost(route) > (1.0 + self.reroute_threshold) * planned:
                        self.reroute(robot)
            else:
                self.reroute(robot)
            route = fleet.route[robot]
        goal = fleet.goal[robot]
        if len(route) == 1:
            assert goal is not None, "a robot heads for its station only with a goal"
            if self.probe(robot) in floor.dist(goal):
                return goal
            self.reroute(robot)
            route = fleet.route[robot]
            if len(route) == 1:
                return goal
        exit_cell = self.crossing(robot, sector, route[1])[0]
        if self.probe(robot) not in floor.dist(exit_cell):
            # It cannot get there from where it is (in SUMO a robot committed to a junction
            # crossing may end up past the branch its new route takes): route it again.
            self.reroute(robot)
            route = fleet.route[robot]
            if len(route) == 1 or route[0] != sector:
                if len(route) > 1:
                    return self.crossing(robot, route[0], route[1])[0]
                assert goal is not None, "a robot heads for its station only with a goal"
                return goal
            exit_cell = self.crossing(robot, sector, route[1])[0]
        return exit_cell
