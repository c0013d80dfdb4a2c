"""The discrete reference simulator: the paper's own model, robots move cell to cell in lock-step.

Each control step reads like the method: publish tasks -> fault injection (links) -> observe
(heat-map, sector weights) -> allocate tasks (greedy, nearest free robot) -> route (sector A*)
-> entryway reservations -> motion coordination per sector (rolling CA*/CBS) -> motion delays ->
execute -> record. Execution models each robot's onboard collision avoidance: a robot moves into
a cell only if that cell is free or being vacated in the same step, so a robot that ignored its
command (delay) or lost its link stops the robots behind it instead of being run into. Vertex
and swap conflicts are still checked after every step and counted (they must stay 0).
The SUMO engine drives the same planners; this module never imports SUMO.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from whsumo.config import Scenario
from whsumo.engine.lockstep import count_conflicts, resolve_moves
from whsumo.engine.robots import MOVING_STATES, SERVICE_STATES, Fleet, RobotState
from whsumo.layout import start_stations
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.metrics.records import StepRecord
from whsumo.plan.allocation import nearest_free_robot
from whsumo.plan.heat import abnormal_map, heat_map
from whsumo.plan.motion import Agent, Reservations, SectorWorld, plan_sector
from whsumo.plan.redundancy import k_step_reach, next_move_disconnected
from whsumo.plan.routing import SectorRouter
from whsumo.plan.tasks import TaskBoard, TaskState, TaskStream


@dataclass(frozen=True)
class RunOptions:
    """Per-run settings that are not part of the scenario's floor."""

    robots: int
    tasks: int
    frequency: float
    fm: float
    fc: float
    k: int
    kh: float
    kl: float
    horizon: int
    rolling: bool
    seed: int
    max_steps: int
    deadlock_steps: int
    service_steps: int
    reroute_threshold: float
    unjam_steps: int


def run_options(scenario: Scenario) -> RunOptions:
    """The options a scenario implies (CLI overrides go into the scenario first)."""
    fm, fc = scenario.uncertainty.rates
    service = int(np.ceil(scenario.sim.service_s / scenario.sim.control_step_s - 1e-9))
    return RunOptions(
        robots=scenario.fleet.robots, tasks=scenario.tasks.count,
        frequency=scenario.tasks.frequency, fm=fm, fc=fc, k=scenario.planner.k,
        kh=scenario.planner.kh, kl=scenario.planner.kl, horizon=scenario.planner.horizon,
        rolling=scenario.planner.rolling, seed=scenario.seed, max_steps=scenario.sim.max_steps,
        deadlock_steps=scenario.planner.deadlock_steps, service_steps=service,
        reroute_threshold=scenario.planner.reroute_threshold,
        unjam_steps=scenario.planner.unjam_steps)


class DiscreteEngine:
    """The lifelong loop on the discrete floor; `step()` advances one control step."""

    def __init__(self, scenario: Scenario, layout: Layout, options: RunOptions) -> None:
        self.layout = layout
        self.options = options
        n_cells = layout.n_cells
        self.succ = [sorted(layout.graph.successors(c)) for c in range(n_cells)]
        self.pred = [sorted(layout.graph.predecessors(c)) for c in range(n_cells)]
        self.is_bay = (layout.kind == CellKind.BAY).tolist()
        self.junction_cells = frozenset(np.flatnonzero(layout.kind == CellKind.JUNCTION).tolist())
        self.junction_of_cell = {c: j.id for j in layout.junctions for c in j.cells}
        self.approach_of_cell = {p: self.junction_of_cell[c] for c in self.junction_of_cell
                                 for p in self.pred[c] if p not in self.junction_of_cell}
        self.sector_of = layout.sector_of.tolist()
        self.sector_of_np = layout.sector_of.astype(np.int64)
        graph = layout.sector_graph()
        self.crossing = {(a, b): (d["exitway"], d["entryway"])
                         for a, b, d in graph.edges(data=True)}
        self.exitways = [frozenset(s.exitways) for s in layout.sectors]
        self.road_cells = [frozenset(c for c in s.cells if not self.is_bay[c])
                           for s in layout.sectors]
        self.exit_of_entry = {e: x for x, e in self.crossing.values()}
        self.neighbours = [sorted(graph.successors(s)) for s in range(len(layout.sectors))]
        self.predecessors = [sorted(graph.predecessors(s)) for s in range(len(layout.sectors))]
        self.router = SectorRouter(graph, options.kh, options.kl)
        self.capacity = np.array([s.capacity for s in layout.sectors], dtype=float)
        self.heat_sum = np.zeros(len(layout.sectors))  # per-sector heat, summed over steps
        self.heat_peak = np.zeros(len(layout.sectors))
        task_rng, self.delay_rng, self.link_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(options.seed).spawn(3))
        self.stream = TaskStream(scenario.tasks, layout, task_rng, count=options.tasks,
                                 frequency=options.frequency)
        self.board = TaskBoard(layout)
        self.tasks = []
        cells = [s.cell for s in start_stations(layout, scenario)][: options.robots]
        self.fleet = Fleet(cells)
        self.robot_station_cells = frozenset(s.cell for s in layout.stations_of_kind("robot"))
        self._robot_station_array = np.array(sorted(self.robot_station_cells), dtype=np.int64)
        self.station_cells = [s.cell for s in layout.stations]
        self.entry_holder: dict[int, int] = {}  # entryway cell -> robot holding it
        self.holding: dict[int, int] = {}  # robot -> entryway cell it holds
        self.closures: dict[int, list[int]] = {}  # disconnected robot -> closed cells
        self.offline_since: dict[int, int] = {}  # disconnected robot -> step it went offline
        self.delayed_prev = np.zeros(self.fleet.n, dtype=bool)
        self._dist_cache: dict[int, dict[int, int]] = {}
        self.step_index = 0
        self.conflicts = 0
        self.deadlocked: list[int] = []
        self.fixed_path: list[list[int]] = [[] for _ in range(self.fleet.n)]
        self.last_unjam = [0] * self.fleet.n
        self._home_order: dict[int, list[int]] = {}
        self.vacating: dict[int, int] = {}  # robot -> working station it has yet to leave

    # -- observe -----------------------------------------------------------------------------

    def _heat(self) -> tuple[np.ndarray, np.ndarray]:
        fleet = self.fleet
        sectors = self.sector_of_np[np.array(fleet.pos)]
        counted = np.array([s is not RobotState.IDLE for s in fleet.state])
        abnormal = self.delayed_prev | ~np.array(fleet.connected)
        return (heat_map(sectors, counted, self.capacity),
                abnormal_map(sectors, abnormal, self.capacity))

    # -- task level --------------------------------------------------------------------------

    def _allocate(self, t: int) -> None:
        fleet = self.fleet
        free_at = {fleet.pos[r]: r for r in range(fleet.n) if fleet.is_free(r)}
        if not free_at:
            return
        is_bay = self.is_bay.__getitem__
        for task, working in self.board.eligible():
            found = nearest_free_robot(self.pred, self.station_cells[task.pickup], free_at.get,
                                       is_bay)
            if found is None:
                break
            robot, _ = found
            del free_at[fleet.pos[robot]]
            self.board.assign(task, working, robot, t)
            fleet.home[robot] = None  # leaves (or gives up) its robot station
            fleet.task[robot] = task
            fleet.advance(robot, RobotState.TO_PICKUP, t)
            self._set_goal(robot, self.station_cells[task.pickup])
            if not free_at:
                break

    def _set_goal(self, robot: int, goal: int) -> None:
        fleet = self.fleet
        fleet.goal[robot] = goal
        self._reroute(robot)
        if not self.options.rolling:
            self.fixed_path[robot] = self._full_path(robot)

    def _probe(self, robot: int) -> int:
        """The road cell a robot plans from: its cell, its bay's lane cell, or the entryway it
        holds while still waiting outside."""
        cell = self.fleet.pos[robot]
        held = self.holding.get(robot)
        if held is not None and cell != held:
            return held
        return self.succ[cell][0] if self.is_bay[cell] else cell

    def _reroute(self, robot: int, only: list[int] | None = None) -> None:
        """Sector path from where the robot plans from to its goal, leaving by an exit it can
        reach (one towards a sector in `only`, when that is possible)."""
        fleet = self.fleet
        goal = fleet.goal[robot]
        probe = self._probe(robot)
        sector = self.sector_of[probe]
        if self.sector_of[goal] == sector and probe in self._dist(goal):
            route = [sector]
        else:
            hops = [n for n in self.neighbours[sector]
                    if probe in self._dist(self.crossing[(sector, n)][0])]
            if only is not None and any(n in only for n in hops):
                hops = [n for n in hops if n in only]
            target = self.sector_of[goal]
            reach_goal = self._dist(goal)
            entries = [p for p in self.predecessors[target]
                       if self.crossing[(p, target)][1] in reach_goal]
            route = self.router.route(sector, target, hops, entries)
        fleet.route[robot] = route
        fleet.route_cost[robot] = [self.router.cost([a, b])
                                   for a, b in zip(route, route[1:], strict=False)]

    def _unjam(self, t: int) -> None:
        """Robots stuck for `unjam_steps` take another exit of their sector, if they have one.

        Rolling planning keeps every single move safe, but robots that U-turn between two
        close junctions can wait on each other in a cycle; the paper's remedy for jams is to
        route around them, which also breaks such cycles. Deterministic: no random kicks.
        """
        fleet = self.fleet
        limit = self.options.unjam_steps
        occupied = None
        for robot in range(fleet.n):
            if (fleet.state[robot] not in MOVING_STATES or not fleet.connected[robot]
                    or t - fleet.last_progress[robot] < limit
                    or t - self.last_unjam[robot] < limit):
                continue
            route = fleet.route[robot]
            if len(route) < 2:
                continue
            self.last_unjam[robot] = t
            if occupied is None:
                occupied = set(fleet.pos)
            # Another exit, and one that is open now: flipping between two blocked exits
            # would keep the robot where it is.
            sector = route[0]
            open_hops = [n for n in self.neighbours[sector] if n != route[1]
                         and not occupied & set(self.crossing[(sector, n)])]
            if open_hops:
                self._reroute(robot, only=open_hops)

    def _local_goal(self, robot: int, sector: int) -> int:
        """Where the robot heads inside `sector`: its station, or the exit-way to the next sector.

        Entering a new sector advances the route; if the rest of the route has become too
        expensive (heat, abnormal robots) by more than the threshold, it is planned again.
        """
        fleet = self.fleet
        route = fleet.route[robot]
        if not route or route[0] != sector:
            if len(route) > 1 and route[1] == sector:
                route.pop(0)
                fleet.route_cost[robot].pop(0)
                if len(route) > 1:
                    planned = sum(fleet.route_cost[robot])
                    if self.router.cost(route) > (1.0 + self.options.reroute_threshold) * planned:
                        self._reroute(robot)
            else:
                self._reroute(robot)
            route = fleet.route[robot]
        if len(route) == 1:
            if self._probe(robot) in self._dist(fleet.goal[robot]):
                return fleet.goal[robot]
            self._reroute(robot)
            route = fleet.route[robot]
            if len(route) == 1:
                return fleet.goal[robot]
        exit_cell = self.crossing[(sector, route[1])][0]
        if self._probe(robot) not in self._dist(exit_cell):
            # It cannot get there from where it is (in SUMO a robot committed to a junction
            # crossing may end up past the branch its new route takes): route it again.
            self._reroute(robot)
            route = fleet.route[robot]
            if len(route) == 1 or route[0] != sector:
                return fleet.goal[robot] if len(route) == 1 else self.crossing[
                    (route[0], route[1])][0]
            exit_cell = self.crossing[(sector, route[1])][0]
        return exit_cell

    def _dist(self, goal: int) -> dict[int, int]:
        """Moves to `goal` from every road cell of its sector (reverse BFS, cached)."""
        table = self._dist_cache.get(goal)
        if table is not None:
            return table
        sector = self.sector_of[goal]
        table = {goal: 0}
        frontier = [goal]
        d = 0
        while frontier:
            d += 1
            nxt = []
            for cell in frontier:
                for p in self.pred[cell]:
                    if p not in table and self.sector_of[p] == sector and not self.is_bay[p]:
                        table[p] = d
                        nxt.append(p)
            frontier = nxt
        self._dist_cache[goal] = table
        return table

    def _full_path(self, robot: int) -> list[int]:
        """Plan-once baseline: the whole cell path to the goal along the current sector route."""
        fleet = self.fleet
        path = [fleet.pos[robot]]
        route = fleet.route[robot]
        for i, sector in enumerate(route):
            goal = fleet.goal[robot] if i + 1 == len(route) else self.crossing[(sector,
                                                                                route[i + 1])][0]
            dist = self._dist(goal)
            cell = path[-1]
            while cell != goal:
                options = [c for c in self.succ[cell] if c in dist]
                cell = min(options, key=lambda c: (dist[c], c))
                path.append(cell)
            if i + 1 < len(route):
                path.append(self.crossing[(sector, route[i + 1])][1])
        return path

    # -- faults ------------------------------------------------------------------------------

    def _link_faults(self, t: int) -> None:
        fleet = self.fleet
        rng = self.link_rng
        offline = sorted(self.closures)
        if offline:
            back = rng.random(len(offline)) < self.options.fc
            for robot, ok in zip(offline, back, strict=True):
                if ok:
                    self.reconnect(robot, t)
        online = [r for r in range(fleet.n) if fleet.connected[r]]
        if online and (self.options.fm > 0 or self.options.fc < 1.0):
            self.disconnect(online[int(rng.integers(len(online)))])

    def disconnect(self, robot: int) -> None:
        """`robot` loses its radio link: no more commands; its K-step reach is closed."""
        self.fleet.connected[robot] = False
        self.fleet.moves_offline[robot] = 0
        self.offline_since[robot] = self.step_index
        self.closures[robot] = self._closure(robot)

    def reconnect(self, robot: int, t: int) -> None:
        """`robot`'s link is back at step `t`: its cells reopen and it is planned again."""
        fleet = self.fleet
        fleet.connected[robot] = True
        # time offline is not time stuck: the clock of its progress stood still meanwhile
        since = self.offline_since.pop(robot, t)
        if fleet.last_progress[robot] < since:
            fleet.last_progress[robot] += t - since
        del self.closures[robot]
        if not self.options.rolling:
            self._replan_sector_fixed(self.sector_of[fleet.pos[robot]])

    def _closure(self, robot: int) -> list[int]:
        """The cells a robot that has just lost its link may still reach (K-step closure)."""
        fleet = self.fleet
        sector = self.sector_of[fleet.pos[robot]]
        return k_step_reach(fleet.last_plan[robot], fleet.pos[robot], self.options.k,
                            self.exitways[sector])

    def _replan_sector_fixed(self, sector: int) -> None:
        fleet = self.fleet
        for r in range(fleet.n):
            if (fleet.connected[r] and fleet.state[r] in MOVING_STATES
                    and self.sector_of[fleet.pos[r]] == sector):
                self._reroute(r)
                self.fixed_path[r] = self._full_path(r)

    def _delays(self) -> np.ndarray:
        """Which robots ignore their command this step (motion delay, rate f_m)."""
        return self.delay_rng.random(self.fleet.n) < self.options.fm

    # -- motion level ------------------------------------------------------------------------

    def _grants(self) -> None:
        """Release entryways robots have passed; grant free ones to robots at exit-ways."""
        fleet = self.fleet
        self._release_entryways()
        closed = self._closed_cells()
        for robot in range(fleet.n):
            if (robot in self.holding or not fleet.connected[robot]
                    or fleet.state[robot] not in MOVING_STATES):
                continue
            cell = fleet.pos[robot]
            sector = self.sector_of[cell]
            if self.options.rolling:
                if self._local_goal(robot, sector) != cell or len(fleet.route[robot]) == 1:
                    continue
                entry = self.crossing[(sector, fleet.route[robot][1])][1]
            else:
                path = self.fixed_path[robot]
                i = path.index(cell)
                if i + 1 >= len(path) or self.sector_of[path[i + 1]] == sector:
                    continue
                entry = path[i + 1]
            if entry in self.entry_holder or entry in closed:
                continue
            self.entry_holder[entry] = robot
            self.holding[robot] = entry

    def _release_entryways(self) -> None:
        """An entryway is held until its robot has passed it (or gone another way)."""
        pos = self.fleet.pos
        for entry, robot in list(self.entry_holder.items()):
            if pos[robot] not in (entry, self.exit_of_entry[entry]):
                del self.entry_holder[entry]
                del self.holding[robot]

    def _closed_cells(self) -> frozenset[int]:
        return frozenset(c for cells in self.closures.values() for c in cells)

    def _plan(self, closed: frozenset[int]) -> dict[int, int]:
        """Each sector plans its robots; returns robot -> next cell for every commanded robot."""
        fleet = self.fleet
        by_sector: dict[int, list[Agent]] = defaultdict(list)
        leaving: dict[int, list[int]] = defaultdict(list)
        barred = self._junction_admission()
        for robot in range(fleet.n):
            if not fleet.connected[robot] or fleet.state[robot] not in MOVING_STATES:
                continue
            cell = fleet.pos[robot]
            sector = self.sector_of[cell]
            if robot in self.holding and cell != self.holding[robot]:
                target_sector = self.sector_of[self.holding[robot]]
                leaving[sector].append(robot)
                sector = target_sector
            goal = self._local_goal(robot, sector) if self.options.rolling else -1
            dist = self._dist(goal).get(cell) if goal >= 0 else None
            halted = cell in closed or self._held_back(robot)
            no_enter = barred.get(robot, frozenset())
            # Halted robots first (they stay), then robots inside junctions (they must move),
            # then the rest nearest-to-goal first; robots kept out of a junction this step go
            # last, so their later plans never hold up the robots that were let in.
            tier = 0 if halted else 1 if cell in self.junction_cells else 3 if no_enter else 2
            priority = (tier, dist if dist is not None else 1 << 20, robot)
            by_sector[sector].append(Agent(robot, cell, goal, priority, halted, no_enter))
        intents: dict[int, int] = {}
        for sector in sorted(by_sector):
            agents = by_sector[sector]
            reservations = Reservations()
            for robot in leaving.get(sector, ()):
                # A robot handed to the next sector may or may not leave: assume it stays.
                reservations.vertex[(fleet.pos[robot], 0)] = robot
                reservations.vertex[(fleet.pos[robot], 1)] = robot
            if self.options.rolling:
                world = SectorWorld(self.succ, self.road_cells[sector].__contains__,
                                    self.junction_cells, closed)
                previous = {a.id: self._previous_plan(a.id, a.start) for a in agents}
                plans = plan_sector(world, agents, self._dist, reservations,
                                    self.options.horizon, previous=previous)
            else:
                plans = self._plan_fixed(agents, reservations, closed)
            for agent in agents:
                path = plans[agent.id]
                fleet.last_plan[agent.id] = path
                intents[agent.id] = path[1] if len(path) > 1 else path[0]
        return intents

    def _held_back(self, robot: int) -> bool:
        """Whether the world keeps `robot` where it is this step whatever it is told (never, on
        the lock-step floor)."""
        return False

    def _previous_plan(self, robot: int, start: int) -> list[int]:
        """Last step's plan, as the planner's plan reuse expects it (index 1 = where the robot
        is now when it made its first move)."""
        return self.fleet.last_plan[robot]

    def _junction_admission(self) -> dict[int, frozenset[int]]:
        """Robots that may not enter a junction this step, with that junction's cells.

        A roundabout is never filled: with one cell free it can always turn, so it cannot lock.
        Each step a junction admits at most as many robots as it has room for, those waiting
        longest first.
        """
        fleet = self.fleet
        inside = defaultdict(int)
        waiting = defaultdict(list)
        for robot, cell in enumerate(fleet.pos):
            junction = self.junction_of_cell.get(cell)
            if junction is not None:
                inside[junction] += 1
                continue
            junction = self.approach_of_cell.get(cell)
            if junction is not None and fleet.state[robot] in MOVING_STATES:
                waiting[junction].append(robot)
        for robot, cells in self.closures.items():
            # A disconnected robot may still drive into a junction on its last plan.
            if self.junction_of_cell.get(fleet.pos[robot]) is None:
                heading = {self.junction_of_cell.get(c) for c in cells} - {None}
                for junction in heading:
                    inside[junction] += 1
        barred = {}
        for junction, robots in waiting.items():
            cells = self.layout.junctions[junction].cells
            room = max(0, len(cells) - 1 - inside[junction])
            robots.sort(key=lambda r: (fleet.last_progress[r], r))
            for robot in robots[room:]:
                barred[robot] = frozenset(cells)
        return barred

    def _plan_fixed(self, agents: list[Agent], reservations: Reservations,
                    closed: frozenset[int]) -> dict[int, list[int]]:
        """Plan-once baseline: follow the fixed path, wait whenever the next cell is taken."""
        for agent in agents:
            reservations.vertex[(agent.start, 0)] = agent.id
            reservations.vertex.setdefault((agent.start, 1), agent.id)
        plans = {}
        for agent in sorted(agents, key=lambda a: a.priority):
            if reservations.vertex.get((agent.start, 1)) == agent.id:
                del reservations.vertex[(agent.start, 1)]
            path = self.fixed_path[agent.id]
            i = path.index(agent.start) if agent.start in path else len(path) - 1
            nxt = path[i + 1] if i + 1 < len(path) else agent.start
            crossing = self.sector_of[nxt] != self.sector_of[agent.start]
            if (agent.halted or nxt in closed or not reservations.move_ok(agent.start, nxt, 0,
                                                                          agent.id)
                    or (crossing and self.holding.get(agent.id) != nxt)):
                nxt = agent.start
            # The rest of the fixed path as the plan (the K-step closure reads only its first K
            # moves; the SUMO engine needs to see a junction crossing through to its exit).
            plans[agent.id] = [agent.start, nxt] + path[i + 2: i + 1 + self.options.horizon]
            reservations.vertex[(nxt, 1)] = agent.id
        return plans

    # -- execution ---------------------------------------------------------------------------

    def _world_step(self, intents: dict[int, int], delayed: np.ndarray) -> tuple[int, list[int]]:
        """Carry out one control step in the world; returns (safety stops, robots that moved).

        Here the world is the lock-step floor; the SUMO engine overrides this with SUMO."""
        before = list(self.fleet.pos)
        stops, movers = self._execute(intents, delayed)
        self.conflicts += count_conflicts(before, self.fleet.pos)
        return stops, movers

    def _execute(self, intents: dict[int, int], delayed: np.ndarray) -> tuple[int, list[int]]:
        """Move robots with onboard collision avoidance; returns (safety stops, movers)."""
        fleet = self.fleet
        pos = fleet.pos
        target = {}
        for robot in range(fleet.n):
            if fleet.connected[robot]:
                nxt = intents.get(robot, pos[robot])
            elif fleet.state[robot] in MOVING_STATES:
                nxt = next_move_disconnected(fleet.last_plan[robot], pos[robot],
                                             fleet.moves_offline[robot], self.options.k,
                                             self.exitways[self.sector_of[pos[robot]]])
            else:
                nxt = pos[robot]
            if delayed[robot]:
                nxt = pos[robot]
            if nxt != pos[robot]:
                target[robot] = nxt
        return resolve_moves(pos, target)

    # -- after the move ----------------------------------------------------------------------

    def _arrivals_and_service(self, t: int, movers: list[int]) -> None:
        fleet = self.fleet
        for robot in movers:
            fleet.last_progress[robot] = t
            if not fleet.connected[robot]:
                fleet.moves_offline[robot] += 1
            station = self.vacating.pop(robot, None)
            if station is not None:
                self.board.release(station)
        for robot in range(fleet.n):
            state = fleet.state[robot]
            if state in MOVING_STATES and fleet.pos[robot] == fleet.goal[robot]:
                if state is RobotState.TO_PICKUP:
                    fleet.advance(robot, RobotState.PICKING, t)
                    fleet.service_left[robot] = self.options.service_steps
                elif state is RobotState.TO_WORKING:
                    fleet.advance(robot, RobotState.DROPPING, t)
                    fleet.service_left[robot] = self.options.service_steps
                else:
                    fleet.advance(robot, RobotState.IDLE, t)
                    fleet.goal[robot] = None
            elif state in SERVICE_STATES:
                if fleet.service_left[robot] > 0:
                    fleet.service_left[robot] -= 1
                if fleet.service_left[robot] == 0 and fleet.connected[robot]:
                    self._service_done(robot, t)

    def _service_done(self, robot: int, t: int) -> None:
        fleet = self.fleet
        task = fleet.task[robot]
        if fleet.state[robot] is RobotState.PICKING:
            task.picked = t
            task.state = TaskState.PICKED
            fleet.advance(robot, RobotState.TO_WORKING, t)
            self._set_goal(robot, self.station_cells[task.working])
            return
        # The next task for this working station may not be sent here before this robot has
        # left the bay: a robot waiting at the bay's lane cell would lock it in.
        self.board.finish(task, t, keep_working=True)
        self.vacating[robot] = task.working
        fleet.task[robot] = None
        # A station is taken when reserved or when a robot still stands in it.
        taken = {h for h in fleet.home if h is not None}
        taken.update(p for p in fleet.pos if p in self.robot_station_cells)
        home = self._free_robot_station(fleet.pos[robot], taken)
        fleet.home[robot] = home
        fleet.advance(robot, RobotState.RETURNING, t)
        self._set_goal(robot, home)

    def _free_robot_station(self, cell: int, taken: set[int]) -> int:
        """The free robot station nearest to `cell` (C5: where a robot that delivered goes).

        Nearest by floor distance (|dx| + |dy|), ordered once per working station with numpy;
        a road search per delivery cost more than the rest of the step at 1000 robots, and a
        returning robot is free for the next task anyway, so the choice is not critical.
        """
        order = self._home_order.get(cell)
        if order is None:
            x, y = self.layout.x, self.layout.y
            stations = self._robot_station_array
            distance = np.abs(x[stations] - x[cell]) + np.abs(y[stations] - y[cell])
            order = stations[np.argsort(distance, kind="stable")].tolist()
            self._home_order[cell] = order
        return next(station for station in order if station not in taken)

    def _deadlocks(self, t: int) -> list[int]:
        fleet = self.fleet
        limit = self.options.deadlock_steps
        return [r for r in range(fleet.n)
                if fleet.state[r] is not RobotState.IDLE and fleet.connected[r]
                and t - fleet.last_progress[r] > limit]

    def describe(self, robot: int) -> dict:
        """Where a robot is and what it is doing (for deadlock reports)."""
        fleet = self.fleet
        cell = fleet.pos[robot]
        return {"robot": robot, "state": fleet.state[robot].value, "cell": cell,
                "x": int(self.layout.x[cell]), "y": int(self.layout.y[cell]),
                "goal": fleet.goal[robot], "waiting_steps": self.step_index
                - fleet.last_progress[robot]}

    # -- the loop ----------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        return self.stream.exhausted and self.board.finished == len(self.tasks)

    def step(self) -> StepRecord:
        """One control step of the lifelong loop."""
        self.step_index += 1
        t = self.step_index
        fleet = self.fleet
        started = time.perf_counter()
        published = self.stream.publish(t)
        self.tasks.extend(published)
        self.board.add(published)
        self._link_faults(t)
        heat, lost = self._heat()
        self.router.update(heat, lost)
        self.heat_sum += heat
        np.maximum(self.heat_peak, heat, out=self.heat_peak)
        self._allocate(t)
        if self.options.rolling:
            self._unjam(t)
        self._grants()
        closed = self._closed_cells()
        intents = self._plan(closed)
        cal_time = time.perf_counter() - started
        # The world moves (not controller time): delays, onboard avoidance, the safety check.
        delayed = self._delays()
        stops, movers = self._world_step(intents, delayed)
        started = time.perf_counter()
        self._release_entryways()
        self._arrivals_and_service(t, movers)
        cal_time += time.perf_counter() - started
        active = np.array([s is not RobotState.IDLE for s in fleet.state])
        self.delayed_prev = delayed & active
        if t % 10 == 0:
            self.deadlocked = self._deadlocks(t)
        finished = self.board.finished
        in_progress = self.board.assigned - finished
        return StepRecord(
            step=t, cal_time=cal_time, delayed=int(self.delayed_prev.sum()),
            lost=sum(1 for c in fleet.connected if not c), max_heat=float(heat.max()),
            mean_heat=float(heat.mean()), tasks_waiting=len(self.board.waiting),
            tasks_in_progress=in_progress, tasks_finished=finished,
            moving=len(movers), safety_stops=stops)
