"""Motion coordination inside one sector: space-time cooperative A* with a reservation table, and
conflict-based search (CBS) for the robots CA* cannot place.

Rolling planning (paper, IV.B): every step each sector plans every robot it holds over a short
window and commits each robot to its first move only. Robots are planned one after another in
priority order against a shared `Reservations` table (vertex reservations per (cell, t) and swap
checks across edges). Before anyone is planned, every robot's current cell is reserved for it at
t = 1, so a robot planned later can always wait where it is: the committed first moves are
conflict-free whatever happens further ahead. Each robot's plan is, in this order of cost:
last step's plan, kept while still valid and as fast (so equal-cost plans do not flip from step
to step); a walk along its shortest route that waits where the next cell is taken (the plan A*
would find when that route is the only one, as on one-way lanes); space-time A*. A robot for
which A* finds no conflict-free window is re-solved together with the robots standing in its way
by CBS (bounded); if that fails too, it keeps the longest conflict-free prefix A* found, which
still starts with a safe first move.

Pure code over integer cell ids: `succ[c]` lists the cells reachable from c in one move.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

CBS_WINDOW = 4  # steps over which CBS makes a group conflict-free


@dataclass
class Agent:
    """A robot to plan: where it is, where it is heading in this sector, how urgent it is."""

    id: int
    start: int
    goal: int
    priority: tuple = ()
    halted: bool = False  # inside a closed K-step area: must stay where it is
    no_enter: frozenset[int] = frozenset()  # cells it may not enter on its next move


@dataclass
class Reservations:
    """Who is where when: vertex reservations (cell, t) -> agent and cells held from t onwards.

    A held cell (a robot that reached its goal and stays) is also written into `vertex` up to
    `horizon`, so within the planning window one dictionary lookup answers "who is there".
    """

    vertex: dict[tuple[int, int], int] = field(default_factory=dict)
    hold: dict[int, tuple[int, int]] = field(default_factory=dict)  # cell -> (from_t, agent)
    horizon: int = 0

    @classmethod
    def kept(cls, robots_at: Iterable[tuple[int, int]]) -> Reservations:
        """A table where each (robot, cell) keeps its cell for the first move: the robots
        leaving a sector, handed to the next one, which may or may not leave (assume they stay)."""
        reservations = cls()
        for robot, cell in robots_at:
            reservations.vertex[(cell, 0)] = robot
            reservations.vertex[(cell, 1)] = robot
        return reservations

    def owner(self, cell: int, t: int) -> int | None:
        agent = self.vertex.get((cell, t))
        if agent is None and t > self.horizon:
            held = self.hold.get(cell)
            if held is not None and held[0] <= t:
                return held[1]
        return agent

    def free(self, cell: int, t: int, agent: int) -> bool:
        owner = self.owner(cell, t)
        return owner is None or owner == agent

    def move_ok(self, u: int, v: int, t: int, agent: int) -> bool:
        """May `agent` move u -> v between t and t+1? (v free at t+1, no swap with anyone)."""
        if not self.free(v, t + 1, agent):
            return False
        if u == v:
            return True
        other = self.owner(v, t)
        return other is None or other == agent or self.owner(u, t + 1) != other

    def cover(self, horizon: int) -> None:
        """Make the table answer from `vertex` alone for every t <= horizon."""
        if self.horizon >= horizon:
            return
        self.horizon = horizon
        for cell, (since, owner) in self.hold.items():
            for t in range(since, horizon + 1):
                self.vertex.setdefault((cell, t), owner)

    def add_path(self, agent: int, path: Sequence[int], hold_end: bool) -> None:
        vertex = self.vertex
        for t, cell in enumerate(path):
            vertex[(cell, t)] = agent
        if hold_end:
            end = path[-1]
            self.hold[end] = (len(path) - 1, agent)
            for t in range(len(path), self.horizon + 1):
                vertex[(end, t)] = agent

    def remove_path(self, agent: int, path: Sequence[int], hold_end: bool) -> None:
        cells = list(enumerate(path))
        if hold_end:
            cells += [(t, path[-1]) for t in range(len(path), self.horizon + 1)]
        for t, cell in cells:
            if self.vertex.get((cell, t)) == agent:
                del self.vertex[(cell, t)]
        if hold_end and self.hold.get(path[-1], (0, -1))[1] == agent:
            del self.hold[path[-1]]


@dataclass(frozen=True)
class SectorWorld:
    """What the planner may use: moves, the cells it may enter, cells it may not wait in."""

    succ: Sequence[Sequence[int]]
    allowed: Callable[[int], bool]
    no_wait: frozenset[int] = frozenset()
    blocked: frozenset[int] = frozenset()


def space_time_astar(  # noqa: C901 - the planner's inner search, kept flat for speed
    world: SectorWorld,
    agent: Agent,
    dist: Mapping[int, int],
    reservations: Reservations,
    horizon: int,
    constraints: frozenset = frozenset(),
    max_expansions: int = 4000,
) -> tuple[list[int], bool]:
    """Shortest-time path for one agent from its start to its goal avoiding reservations.

    Returns (path, complete): path[t] is the cell at time t; complete is True when the path
    reaches the goal (and can stay there) or runs conflict-free to the horizon. Otherwise the
    longest conflict-free prefix found is returned with complete=False (never empty: path[0] is
    the start). `constraints` holds CBS constraints: (cell, t) vertex or (u, v, t) edge.
    """
    start, goal, aid = agent.start, agent.goal, agent.id
    if agent.halted:
        path = [start] * (horizon + 1)
        return path, all(reservations.free(start, t, aid) for t in range(1, horizon + 1))
    succ, allowed, blocked, no_wait = world.succ, world.allowed, world.blocked, world.no_wait
    reservations.cover(horizon)
    vertex, no_enter = reservations.vertex, agent.no_enter
    big = len(dist) + horizon + 1
    # A start outside the table (a bay, or an entryway held from the sector before) is one
    # move more than its best next cell: waiting there must not look free (h = 0), or a robot
    # whose route is longer than the window waits there for ever.
    h_start = dist.get(start)
    if h_start is None:
        h_start = _moves_to_goal(world, start, dist)
        h_start = big if h_start is None else h_start
    h0 = h_start
    counter = 0
    open_heap = [(h0, 0, 0, counter, start, 0)]
    parent: dict[tuple[int, int], tuple[int, int] | None] = {(start, 0): None}
    best_state, best_key = (start, 0), (0, h0)
    expansions = 0
    goal_reached = None
    while open_heap:
        _, _, _, _, cell, t = heapq.heappop(open_heap)
        expansions += 1
        if cell == goal and _can_stay(reservations, constraints, goal, t, horizon, aid):
            goal_reached = (cell, t)
            break
        if t >= horizon:
            if cell not in no_wait:
                goal_reached = (cell, t)
                break
            continue
        if (t, -dist.get(cell, big)) > best_key:
            best_state, best_key = (cell, t), (t, -dist.get(cell, big))
        if expansions > max_expansions:
            break
        moves = [
            c for c in succ[cell] if (c in dist and allowed(c) or c == goal) and c not in blocked
        ]
        if cell not in no_wait or t == 0 and not moves:
            moves.append(cell)
        nt = t + 1
        for nxt in moves:
            if (nxt, nt) in parent:
                continue
            if constraints and ((nxt, nt) in constraints or (cell, nxt, t) in constraints):
                continue
            if t == 0 and nxt in no_enter:
                continue
            # Reservations.move_ok, inlined: this loop is the planner's hot spot.
            # (the window never passes reservations.horizon, so holds are in `vertex` too)
            other = vertex.get((nxt, nt))
            if other is not None and other != aid:
                continue
            if nxt != cell:
                other = vertex.get((nxt, t))
                if other is not None and other != aid and vertex.get((cell, nt)) == other:
                    continue
            hn = dist.get(nxt, h_start if nxt == start else 0)
            parent[(nxt, nt)] = (cell, t)
            counter += 1
            # Equal cost: prefer the later time, then moving now over waiting now (a robot that
            # could dodge at once does, instead of planning the same dodge one step later).
            heapq.heappush(open_heap, (nt + hn, -nt, nxt == cell, counter, nxt, nt))
    end = goal_reached or best_state
    path = _unwind(parent, end)
    return path, goal_reached is not None


def _can_stay(
    reservations: Reservations, constraints: frozenset, cell: int, t: int, horizon: int, agent: int
) -> bool:
    if reservations.horizon < horizon:
        reservations.cover(horizon)
    vertex = reservations.vertex  # covered up to the horizon: one lookup per time
    for later in range(t + 1, horizon + 1):
        owner = vertex.get((cell, later))
        if owner is not None and owner != agent or constraints and (cell, later) in constraints:
            return False
    held = reservations.hold.get(cell)
    return held is None or held[1] == agent


def _unwind(parent: dict, state: tuple[int, int]) -> list[int]:
    path = []
    node = state
    while node is not None:
        path.append(node[0])
        node = parent[node]
    path.reverse()
    return path


def plan_sector(
    world: SectorWorld,
    agents: Sequence[Agent],
    dist_for: Callable[[int], Mapping[int, int]],
    reservations: Reservations,
    horizon: int,
    cbs_budget: int = 64,
    previous: Mapping[int, Sequence[int]] | None = None,
) -> dict[int, list[int]]:
    """Plan every agent of one sector; returns agent id -> path (path[1] is its next cell).

    `reservations` may already hold other robots' cells (closed areas, incoming robots); it is
    filled with the plans made here. `previous` holds last step's plans: an agent that made
    its first move keeps the rest of its plan when that is still conflict-free and no slower
    than a fresh one, so equally good plans do not flip from step to step (a rolling planner
    that re-chooses among ties every step can wait for ever).
    """
    reservations.cover(horizon)
    ordered = sorted(agents, key=lambda a: a.priority)
    for agent in ordered:
        # Everyone may wait: their cell at t=0 and t=1 is theirs until they are planned.
        reservations.vertex[(agent.start, 0)] = agent.id
        reservations.vertex.setdefault((agent.start, 1), agent.id)
    plans: dict[int, list[int]] = {}
    failed: list[Agent] = []
    for agent in ordered:
        if reservations.vertex.get((agent.start, 1)) == agent.id:
            del reservations.vertex[(agent.start, 1)]
        dist = dist_for(agent.goal)
        path, complete = _quick_plan(
            world, agent, dist, reservations, horizon, previous.get(agent.id) if previous else None
        )
        if path is None:
            path, complete = space_time_astar(world, agent, dist, reservations, horizon)
            if complete and len(path) > 2 and path[1] == path[0]:
                path = _move_early(world, agent, path, reservations, horizon)
            kept = _kept_plan(
                world, agent, reservations, horizon, previous.get(agent.id) if previous else None
            )
            if kept is not None and (not complete or len(kept) <= len(path)):
                path, complete = kept, True
        if len(path) < 2:
            path = path + [path[-1]]
        plans[agent.id] = path
        reservations.add_path(agent.id, path, hold_end=complete and path[-1] == agent.goal)
        if not complete:
            failed.append(agent)
    if failed and cbs_budget > 0:
        _resolve_with_cbs(
            world, ordered, failed, plans, dist_for, reservations, horizon, cbs_budget
        )
    return plans


def _resolve_with_cbs(
    world: SectorWorld,
    ordered: Sequence[Agent],
    failed: list[Agent],
    plans: dict[int, list[int]],
    dist_for: Callable[[int], Mapping[int, int]],
    reservations: Reservations,
    horizon: int,
    cbs_budget: int,
) -> None:
    """Re-solve each agent A* could not place, with the agents in its way, by CBS; a group
    CBS solves gets its new plans (in `plans` and `reservations`)."""
    by_id = {a.id: a for a in ordered}
    solved_groups: list[set[int]] = []
    for agent in failed:
        if agent.halted:
            continue
        if any(agent.id in g for g in solved_groups):
            continue
        group = _blockers(agent, plans, by_id, dist_for, world.succ)
        # Only first moves are committed: a short conflict-free window is enough for CBS.
        solved = cbs(
            world,
            [by_id[i] for i in group],
            dist_for,
            reservations,
            min(horizon, CBS_WINDOW),
            cbs_budget,
        )
        if solved is not None:
            solved_groups.append(set(group))
            for aid in group:
                old = plans[aid]
                reservations.remove_path(aid, old, hold_end=old[-1] == by_id[aid].goal)
            for aid, path in solved.items():
                plans[aid] = path
                reservations.add_path(aid, path, hold_end=path[-1] == by_id[aid].goal)


def _valid(
    world: SectorWorld, agent: Agent, path: Sequence[int], reservations: Reservations, horizon: int
) -> bool:
    """Is `path` (from the agent's start) conflict-free, allowed, and ending where it may?"""
    aid = agent.id
    if len(path) < 2 or path[0] != agent.start or path[1] in agent.no_enter:
        return False
    reservations.cover(horizon)
    vertex, blocked, no_wait, succ = reservations.vertex, world.blocked, world.no_wait, world.succ
    for t in range(len(path) - 1):
        u, v = path[t], path[t + 1]
        if v in blocked or (u == v and u in no_wait):
            return False
        if u != v and v not in succ[u]:
            return False
        # Reservations.move_ok, inlined (the table is covered up to the horizon)
        owner = vertex.get((v, t + 1))
        if owner is not None and owner != aid:
            return False
        if u != v:
            other = vertex.get((v, t))
            if other is not None and other != aid and vertex.get((u, t + 1)) == other:
                return False
    end = path[-1]
    if end == agent.goal:
        return _can_stay(reservations, frozenset(), end, len(path) - 1, horizon, aid)
    return len(path) - 1 >= horizon and end not in world.no_wait


def _move_early(
    world: SectorWorld, agent: Agent, path: list[int], reservations: Reservations, horizon: int
) -> list[int]:
    """Among plans as fast as `path` (which starts with a wait), one that moves at once.

    A* breaks ties arbitrarily; a rolling planner that commits "wait now, dodge later" every
    step never dodges. Moving the first wait to the latest place it still fits keeps the
    arrival time and makes the first move a real one when that is possible.
    """
    ahead = path[1:]
    for k in range(1, len(ahead)):
        candidate = ahead[: k + 1] + [ahead[k]] + ahead[k + 1 :]
        if _valid(world, agent, candidate, reservations, horizon):
            return candidate
    return path


def _kept_plan(
    world: SectorWorld,
    agent: Agent,
    reservations: Reservations,
    horizon: int,
    previous: Sequence[int] | None,
) -> list[int] | None:
    """Last step's plan without its executed first move, if it still holds."""
    if agent.halted or not previous or len(previous) < 3 or previous[1] != agent.start:
        return None
    kept = list(previous[1 : horizon + 2])
    if kept[-1] != agent.goal and len(kept) - 1 < horizon:
        return None
    return kept if _valid(world, agent, kept, reservations, horizon) else None


def _quick_plan(
    world: SectorWorld,
    agent: Agent,
    dist: Mapping[int, int],
    reservations: Reservations,
    horizon: int,
    previous: Sequence[int] | None,
) -> tuple[list[int] | None, bool]:
    """A plan found without searching: last step's plan when it is optimal, else the walk along
    the shortest route (or last step's plan when that walk is no faster). (None, False) when
    neither works and A* has to search."""
    if agent.halted:
        return None, False
    best = _moves_to_goal(world, agent.start, dist)
    kept = _kept_plan(world, agent, reservations, horizon, previous)
    if kept is not None and best is not None and len(kept) - 1 <= best:
        return kept, True
    if best is None:
        return None, False
    path = _follow_route(world, agent, dist, reservations, horizon)
    if path is None:
        return None, False
    if kept is not None and len(kept) <= len(path) and path[-1] == agent.goal:
        return kept, True
    return path, True


def _moves_to_goal(world: SectorWorld, cell: int, dist: Mapping[int, int]) -> int | None:
    """Moves from `cell` to the goal: from the table, or one more than the best next cell for
    a robot that starts outside it (in a bay, or waiting at the sector's entryway)."""
    known = dist.get(cell)
    if known is not None:
        return known
    options = [dist[c] for c in world.succ[cell] if c in dist and c not in world.blocked]
    return 1 + min(options) if options else None


def _follow_route(  # noqa: C901 - the walk most robots are planned by, kept flat for speed
    world: SectorWorld,
    agent: Agent,
    dist: Mapping[int, int],
    reservations: Reservations,
    horizon: int,
) -> list[int] | None:
    """Space-time plan along the agent's shortest spatial route: move whenever the next cell
    is free, wait (where waiting is allowed) whenever it is not.

    On one-way lanes and one-way roundabouts the shortest route is the only route, and moving
    at the first chance gives the earliest arrival, so this is the plan A* would find, at a
    fraction of its cost. None when the route needs a wait where none is allowed or ends
    where the robot may not stay; A* handles those.
    """
    aid, goal = agent.id, agent.goal
    route = [agent.start]
    cell = agent.start
    here_to_goal = _moves_to_goal(world, cell, dist)
    while cell != goal and len(route) <= horizon:
        if here_to_goal is None:
            return None  # the goal cannot be reached from here
        options = [
            c
            for c in world.succ[cell]
            if dist.get(c) == here_to_goal - 1
            and c not in world.blocked
            and (c == goal or world.allowed(c))
        ]
        here_to_goal -= 1
        if not options:
            return None
        cell = min(options)
        route.append(cell)
    no_wait = world.no_wait
    reservations.cover(horizon)
    vertex = reservations.vertex

    def move_ok(u: int, v: int, at: int) -> bool:  # Reservations.move_ok on the covered table
        owner = vertex.get((v, at + 1))
        if owner is not None and owner != aid:
            return False
        other = vertex.get((v, at))
        return other is None or other == aid or vertex.get((u, at + 1)) != other

    path = [agent.start]
    i = 0
    t = 0
    while t < horizon:
        here = route[i]
        if here == goal and _can_stay(reservations, frozenset(), goal, t, horizon, aid):
            break
        # Cells where waiting is not allowed (a junction) are entered only when the robot can
        # drive through them without stopping: don't block the box.
        run = 0
        while (
            i + run + 1 < len(route)
            and (run == 0 or route[i + run] in no_wait)
            and not (t == 0 and run == 0 and route[i + 1] in agent.no_enter)
            and move_ok(route[i + run], route[i + run + 1], t + run)
        ):
            run += 1
            if route[i + run] not in no_wait:
                break
        if run and (route[i + run] not in no_wait or t + run >= horizon):
            path.extend(route[i + 1 : i + run + 1])
            i += run
            t += run
        elif here not in no_wait and vertex.get((here, t + 1)) in (None, aid):
            path.append(here)
            t += 1
        else:
            return None
    path = path[: horizon + 1]
    if len(path) < 2:
        path.append(path[-1])
    # Every move and wait was checked on the way; only where the plan ends remains to check.
    end = path[-1]
    if end == goal:
        return (
            path if _can_stay(reservations, frozenset(), end, len(path) - 1, horizon, aid) else None
        )
    return path if len(path) - 1 >= horizon and end not in no_wait else None


def _blockers(
    agent: Agent,
    plans: dict[int, list[int]],
    by_id: dict[int, Agent],
    dist_for: Callable[[int], Mapping[int, int]],
    succ: Sequence[Sequence[int]],
    limit: int = 5,
) -> list[int]:
    """The agent plus the agents standing in its way, transitively: whoever occupies one of
    the next cells of a member's shortest route (a full roundabout is such a chain). Agents
    whose plans merely cross those cells later stay fixed, as background."""
    at_cell = {a.start: a.id for a in by_id.values()}
    group = [agent.id]
    queue = [agent.id]
    while queue and len(group) < limit:
        member = by_id[queue.pop(0)]
        for cell in _greedy_route(member, dist_for, succ, 4)[1:]:
            other = at_cell.get(cell)
            if other is not None and other not in group and other in plans:
                group.append(other)
                queue.append(other)
                if len(group) >= limit:
                    break
    return sorted(group, key=lambda a: by_id[a].priority)


def _greedy_route(agent: Agent, dist_for, succ, length: int) -> list[int]:
    """The first cells of the agent's shortest route to its goal, ignoring everyone else."""
    dist = dist_for(agent.goal)
    route = [agent.start]
    cell = agent.start
    for _ in range(length):
        if cell == agent.goal:
            break
        options = [c for c in succ[cell] if c in dist]
        if not options:
            break
        cell = min(options, key=lambda c: (dist[c], c))
        route.append(cell)
    return route


def cbs(
    world: SectorWorld,
    group: Sequence[Agent],
    dist_for: Callable[[int], Mapping[int, int]],
    background: Reservations,
    horizon: int,
    budget: int,
) -> dict[int, list[int]] | None:
    """Conflict-based search for `group` against the fixed `background` reservations.

    The group's own current reservations are lifted from the background for the search. Returns
    paths for every member that are conflict-free over the `horizon` window (a member's path
    may be a prefix that stops short of its goal, but it always holds a first move), or None
    when `budget` high-level nodes find none.
    """
    members = {a.id for a in group}
    lifted = Reservations(
        vertex={k: v for k, v in background.vertex.items() if v not in members},
        hold={k: v for k, v in background.hold.items() if v[1] not in members},
        horizon=background.horizon,
    )
    for a in group:  # the group's own t=0 cells stay theirs
        lifted.vertex[(a.start, 0)] = a.id

    def solve(agent: Agent, constraints: frozenset) -> tuple[list[int], float] | None:
        """A path and its cost; a prefix that stops short of the window costs more than any
        complete path. Only first moves are committed, so a prefix is still usable, but it
        must contain that first move: [start] alone has no safe next cell."""
        dist = dist_for(agent.goal)
        path, complete = space_time_astar(world, agent, dist, lifted, horizon, constraints)
        if len(path) < 2:
            return None
        cost = len(path) - 1 if complete else 10 * (horizon + 1) + dist.get(path[-1], horizon)
        return path, cost

    paths: dict[int, list[int]] = {}
    costs: dict[int, float] = {}
    for a in group:
        solved = solve(a, frozenset())
        if solved is None:
            return None
        paths[a.id], costs[a.id] = solved
    counter = 0
    none: dict[int, frozenset] = {a.id: frozenset() for a in group}
    # (cost, tie-break, constraints per member, paths, costs): the counter keeps dicts uncompared
    heap: list[tuple[float, int, dict[int, frozenset], dict[int, list[int]], dict[int, float]]]
    heap = [(sum(costs.values()), counter, none, paths, costs)]
    by_id = {a.id: a for a in group}
    while heap and budget > 0:
        budget -= 1
        _, _, constraints, paths, costs = heapq.heappop(heap)
        conflict = first_conflict(paths, horizon)
        if conflict is None:
            return paths
        a, b, kind, t, cells = conflict
        for agent_id, constraint in (
            (a, _constraint(kind, t, cells, first=True)),
            (b, _constraint(kind, t, cells, first=False)),
        ):
            child_constraints = dict(constraints)
            child_constraints[agent_id] = constraints[agent_id] | {constraint}
            solved = solve(by_id[agent_id], child_constraints[agent_id])
            if solved is None or solved[0] == paths[agent_id]:
                continue  # no path, or the constraint changed nothing: a dead branch
            child_paths = dict(paths)
            child_costs = dict(costs)
            child_paths[agent_id], child_costs[agent_id] = solved
            counter += 1
            heapq.heappush(
                heap,
                (sum(child_costs.values()), counter, child_constraints, child_paths, child_costs),
            )
    return None


def _constraint(kind: str, t: int, cells: tuple, first: bool):
    if kind == "vertex":
        return (cells[0], t)
    u, v = cells
    return (u, v, t - 1) if first else (v, u, t - 1)


def _at(path: Sequence[int], t: int) -> int:
    return path[t] if t < len(path) else path[-1]


def first_conflict(paths: dict[int, list[int]], horizon: int):
    """The earliest vertex or swap conflict among `paths` (a, b, kind, t, cells) or None."""
    ids = sorted(paths)
    length = min(horizon + 1, max(len(p) for p in paths.values()))
    for t in range(length):
        seen: dict[int, int] = {}
        for i in ids:
            cell = _at(paths[i], t)
            if cell in seen:
                return (seen[cell], i, "vertex", t, (cell,))
            seen[cell] = i
        if t == 0:
            continue
        for x in range(len(ids)):
            for y in range(x + 1, len(ids)):
                pa, pb = paths[ids[x]], paths[ids[y]]
                if (
                    _at(pa, t - 1) == _at(pb, t)
                    and _at(pb, t - 1) == _at(pa, t)
                    and _at(pa, t) != _at(pa, t - 1)
                ):
                    return (ids[x], ids[y], "edge", t, (_at(pa, t - 1), _at(pa, t)))
    return None
