"""Motion coordination inside one sector: space-time cooperative A* with a reservation table, and
conflict-based search (CBS) for the robots CA* cannot place.

Rolling planning (paper, IV.B): every step each sector plans every robot it holds over a short
window and commits each robot to its first move only. Robots are planned one after another in
priority order against a shared `Reservations` table (vertex reservations per (cell, t) and swap
checks across edges). Before anyone is planned, every robot's current cell is reserved for it at
t = 1, so a robot planned later can always wait where it is: the committed first moves are
conflict-free whatever happens further ahead. A robot for which CA* finds no conflict-free
window is re-solved together with the robots that block it by CBS (bounded); if that fails too,
it keeps the longest conflict-free prefix A* found, which still starts with a safe first move.

Pure code over integer cell ids: `succ[c]` lists the cells reachable from c in one move.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

WAIT_FOREVER = 1 << 30


@dataclass
class Agent:
    """A robot to plan: where it is, where it is heading in this sector, how urgent it is."""

    id: int
    start: int
    goal: int
    priority: tuple = ()
    halted: bool = False  # inside a closed K-step area: must stay where it is


@dataclass
class Reservations:
    """Who is where when: vertex reservations (cell, t) -> agent and cells held from t onwards."""

    vertex: dict[tuple[int, int], int] = field(default_factory=dict)
    hold: dict[int, tuple[int, int]] = field(default_factory=dict)  # cell -> (from_t, agent)

    def owner(self, cell: int, t: int) -> int | None:
        agent = self.vertex.get((cell, t))
        if agent is not None:
            return agent
        held = self.hold.get(cell)
        if held is not None and held[0] <= t:
            return held[1]
        return None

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

    def add_path(self, agent: int, path: Sequence[int], hold_end: bool) -> None:
        for t, cell in enumerate(path):
            self.vertex[(cell, t)] = agent
        if hold_end:
            self.hold[path[-1]] = (len(path) - 1, agent)

    def remove_path(self, agent: int, path: Sequence[int], hold_end: bool) -> None:
        for t, cell in enumerate(path):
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


def space_time_astar(world: SectorWorld, agent: Agent, dist: dict[int, int],
                     reservations: Reservations, horizon: int,
                     constraints: frozenset = frozenset(),
                     max_expansions: int = 4000) -> tuple[list[int], bool]:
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
    big = len(dist) + horizon + 1
    h0 = dist.get(start, big)
    counter = 0
    open_heap = [(h0, -0, counter, start, 0)]
    parent: dict[tuple[int, int], tuple[int, int] | None] = {(start, 0): None}
    best_state, best_key = (start, 0), (0, h0)
    expansions = 0
    goal_reached = None
    while open_heap:
        _, neg_t, _, cell, t = heapq.heappop(open_heap)
        expansions += 1
        if cell == goal and _can_stay(reservations, constraints, goal, t, horizon, aid):
            goal_reached = (cell, t)
            break
        if t >= horizon:
            if cell not in world.no_wait:
                goal_reached = (cell, t)
                break
            continue
        if (t, -dist.get(cell, big)) > best_key:
            best_state, best_key = (cell, t), (t, -dist.get(cell, big))
        if expansions > max_expansions:
            break
        moves = [c for c in world.succ[cell]
                 if (world.allowed(c) or c == goal) and c not in world.blocked]
        if cell not in world.no_wait or t == 0 and not moves:
            moves.append(cell)
        for nxt in moves:
            nt = t + 1
            if (nxt, nt) in parent:
                continue
            if constraints and ((nxt, nt) in constraints or (cell, nxt, t) in constraints):
                continue
            if not reservations.move_ok(cell, nxt, t, aid):
                continue
            hn = dist.get(nxt)
            if hn is None:
                if nxt != goal:
                    continue
                hn = 0
            parent[(nxt, nt)] = (cell, t)
            counter += 1
            heapq.heappush(open_heap, (nt + hn, -nt, counter, nxt, nt))
    end = goal_reached or best_state
    path = _unwind(parent, end)
    return path, goal_reached is not None


def _can_stay(reservations: Reservations, constraints: frozenset, cell: int, t: int,
              horizon: int, agent: int) -> bool:
    for later in range(t + 1, horizon + 1):
        if not reservations.free(cell, later, agent) or (cell, later) in constraints:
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


def plan_sector(world: SectorWorld, agents: Sequence[Agent],
                dist_for: Callable[[int], dict[int, int]], reservations: Reservations,
                horizon: int, cbs_budget: int = 64) -> dict[int, list[int]]:
    """Plan every agent of one sector; returns agent id -> path (path[1] is its next cell).

    `reservations` may already hold other robots' cells (closed areas, incoming robots); it is
    filled with the plans made here.
    """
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
        path, complete = space_time_astar(world, agent, dist, reservations, horizon)
        if len(path) < 2:
            path = path + [path[-1]]
        plans[agent.id] = path
        reservations.add_path(agent.id, path, hold_end=complete and path[-1] == agent.goal)
        if not complete:
            failed.append(agent)
    if failed and cbs_budget > 0:
        by_id = {a.id: a for a in ordered}
        for agent in failed:
            group = _blockers(agent, plans, reservations, horizon, by_id)
            solved = cbs(world, [by_id[i] for i in group], dist_for, reservations, plans,
                         horizon, cbs_budget)
            if solved is not None:
                for aid in group:
                    old = plans[aid]
                    reservations.remove_path(aid, old, hold_end=old[-1] == by_id[aid].goal)
                for aid, path in solved.items():
                    plans[aid] = path
                    reservations.add_path(aid, path, hold_end=path[-1] == by_id[aid].goal)
    return plans


def _blockers(agent: Agent, plans: dict[int, list[int]], reservations: Reservations,
              horizon: int, by_id: dict[int, Agent]) -> list[int]:
    """The agent plus the planned agents whose reservations lie on its cheapest route."""
    group = [agent.id]
    path = plans[agent.id]
    cells = set(path)
    for other, other_path in plans.items():
        if other != agent.id and other in by_id and cells & set(other_path):
            group.append(other)
    return sorted(group, key=lambda a: by_id[a].priority)[:4]


def cbs(world: SectorWorld, group: Sequence[Agent], dist_for: Callable[[int], dict[int, int]],
        background: Reservations, plans: dict[int, list[int]], horizon: int,
        budget: int) -> dict[int, list[int]] | None:
    """Conflict-based search for `group` against the fixed `background` reservations.

    The group's own current reservations are lifted from the background for the search. Returns
    conflict-free, complete paths for every member, or None within `budget` high-level nodes.
    """
    members = {a.id for a in group}
    lifted = Reservations(
        vertex={k: v for k, v in background.vertex.items() if v not in members},
        hold={k: v for k, v in background.hold.items() if v[1] not in members},
    )
    for a in group:  # the group's own t=0 cells stay theirs
        lifted.vertex[(a.start, 0)] = a.id

    def solve(agent: Agent, constraints: frozenset) -> list[int] | None:
        path, complete = space_time_astar(world, agent, dist_for(agent.goal), lifted, horizon,
                                          constraints)
        return path if complete else None

    root_paths = {}
    for a in group:
        path = solve(a, frozenset())
        if path is None:
            return None
        root_paths[a.id] = path
    counter = 0
    heap = [(sum(len(p) for p in root_paths.values()), counter,
             {a.id: frozenset() for a in group}, root_paths)]
    by_id = {a.id: a for a in group}
    while heap and budget > 0:
        budget -= 1
        cost, _, constraints, paths = heapq.heappop(heap)
        conflict = first_conflict(paths, horizon)
        if conflict is None:
            return paths
        a, b, kind, t, cells = conflict
        for agent_id, constraint in ((a, _constraint(kind, t, cells, first=True)),
                                     (b, _constraint(kind, t, cells, first=False))):
            new_constraints = dict(constraints)
            new_constraints[agent_id] = constraints[agent_id] | {constraint}
            path = solve(by_id[agent_id], new_constraints[agent_id])
            if path is None:
                continue
            new_paths = dict(paths)
            new_paths[agent_id] = path
            counter += 1
            heapq.heappush(heap, (sum(len(p) for p in new_paths.values()), counter,
                                  new_constraints, new_paths))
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
                if (_at(pa, t - 1) == _at(pb, t) and _at(pb, t - 1) == _at(pa, t)
                        and _at(pa, t) != _at(pa, t - 1)):
                    return (ids[x], ids[y], "edge", t, (_at(pa, t - 1), _at(pa, t)))
    return None
