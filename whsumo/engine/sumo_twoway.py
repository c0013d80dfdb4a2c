"""The SUMO world on a two-way floor: SUMO's kinematics move the robots along the planned cells.

The controller's plans (cell sequences) become routes of passages (`whsumo.net.twoway`) with a
movement authority at the centre of the farthest cell granted; robots are read back as the cell
their centre is in (`whsumo.sim.twoway`). The executor between the two keeps the field's
temporal-plan-graph rule, with what SUMO's kinematics guarantee in place of "has left": a robot
is granted a cell only when no other robot holds it and no other robot's plan reaches it
earlier. A robot holds its own cell, the cells it was granted (a robot that SUMO has not yet
brought to a cell keeps it and the cells it was granted, whatever its plan says now), and the
cell it came from while the nearest point it could stop at, braking from its speed now
(`braking_distance`), leaves less than a body and `CLEAR_M` to that cell's centre. One
exception lets a robot follow another at one cell, at full speed, as the lock-step floor lets
it: a robot may be granted the cell of a robot that leaves it straight on, away from it, on
the passage the follower takes through it (the leader granted the cell beyond, or already in
it), since SUMO's car-following then keeps the follower behind the leader's rear, braking as
the leader brakes (a motion delay included), and the follower's authority ends a cell behind
the centre the leader drives to. A step grants in rounds, so a robot behind one that is
granted on later in the round follows it in the same step. So two robots never come closer
than a body length, and the collision monitor (whsumo.sim.monitor) counts no contact where
the plans are conflict-free.

Commands are checked against the floor first (`whsumo.engine.move_check`): an illegal command
is refused (the robot holds) and counted as a planner error. A robot's authority covers at most
`LOOKAHEAD_STEPS` moves of its plan in a straight line without a wait: robots drive straight
lines, and a standing robot whose next move leaves its cell by another side than its passage
does is turned on the spot (`TwoWaySim.turn`) before it goes on, once no other robot's rear
is over its cell (the turn puts its centre on the cell's centre, off the lane car-following
watched: a follower standing behind a braked leader's rear would be moved into it). Delays
hold a robot for the step; a disconnected robot gets nothing and stops at its last authority.
A ring of robots each planned into the next one's cell never starts here (none may enter
before the one ahead has left); the planners plan none for SUMO (`whsumo.plan.joint`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np

from whsumo.config import Scenario
from whsumo.engine.faults import FaultInjector
from whsumo.engine.move_check import MoveCheck
from whsumo.layout.floor import Layout
from whsumo.net.twoway import (
    direction_of,
    neighbours,
    passage_edge_id,
    stand_passage,
    straight_on,
)
from whsumo.plan.contract import LINK_LOST, Commands, FaultEvent, Sensed, Uncounted
from whsumo.sim import SimError
from whsumo.sim.twoway import TwoWaySim

LOOKAHEAD_STEPS = 2  # plan moves an authority may cover
REACHED_M = 0.1  # a robot this near its cell's centre (or past it) has reached the cell
MAX_PASSES = 8  # rounds of grants a step makes for robots following others out of their cells
CLEAR_M = 0.04  # the least gap between two robots' bodies a grant leaves, braking included


def braking_distance(speed: float | np.ndarray, decel: float, dt: float) -> float | np.ndarray:
    """How far SUMO's Euler update moves a robot from `speed` braking at `decel` to a stop,
    in steps of `dt` (each step's new speed times `dt`: 0.22 m from 1 m/s at 1.5 m/s^2 and
    0.25 s, where the continuous v^2 / 2b is 0.33 m)."""
    steps = np.floor(np.asarray(speed) / (decel * dt) + 1e-9)
    return dt * (steps * speed - decel * dt * steps * (steps + 1) / 2)


class TwoWaySumoWorld:
    """SUMO moving the robots of a two-way floor (`sim` must be open)."""

    name = "sumo"

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        start_cells: list[int],
        sim: TwoWaySim,
        faults: FaultInjector,
    ) -> None:
        self.sim = sim
        self.layout = layout
        self.faults = faults
        self.lookahead = max(1, min(LOOKAHEAD_STEPS, scenario.planner.k))
        self.near = neighbours(layout)
        self.check = MoveCheck(layout.graph)
        self.stand = sim.stand
        # a robot's rear keeps the cell it came from while the least point it can stop at,
        # braking now, is nearer than a body and CLEAR_M to that cell's centre (module doc)
        self.clear_offset = scenario.robot.length_m + CLEAR_M - layout.cell_m
        self.decel, self.dt = scenario.robot.decel, scenario.sim.step_length_s
        self.granted: dict[int, list[int]] = {}  # robot -> cells granted beyond its own
        # cell -> the robots whose rear is over it, where they can stop (`_held_cells`)
        self._rear_over: dict[int, list[int]] = {}
        self.steps_done = 0
        self.timing = {"commands": 0.0, "sumo": 0.0, "reads": 0.0}
        self._delayed = np.zeros(len(start_cells), dtype=bool)
        self._link_step = 0
        self._link_events: list[FaultEvent] = []
        self.collision_pairs: list[tuple[int, str, str]] = []
        self.states = sim.read()
        self.pos = self.states.cell.tolist()
        mismatched = [r for r in range(len(start_cells)) if self.pos[r] != start_cells[r]]
        if mismatched:
            raise SimError(
                f"robots {mismatched[:5]} do not start where the floor puts them: "
                "the export does not belong to this scenario"
            )

    # -- the world step ----------------------------------------------------------------------

    def observe(self) -> Sensed:
        step = self.steps_done + 1
        if self._link_step < step:
            self._link_events = self.faults.links(step)
            self._link_step = step
        authority = {
            e.robot: self.granted.get(e.robot, []) for e in self._link_events if e.kind == LINK_LOST
        }
        return Sensed(
            step=step,
            cells=list(self.pos),
            connected=list(self.faults.connected),
            delayed=self._delayed,
            blocked_behind=frozenset(),  # robots stand at cell centres: told apart by cell
            faults=tuple(self._link_events),
            authority=authority,
            safety_stops=Uncounted,  # SUMO's car-following reports no refused moves
            positions=self.states.xy,
            headings=self.states.heading,
        )

    def apply(self, commands: Commands) -> Sensed:
        self.observe()
        step = self.steps_done + 1
        connected = self.faults.connected
        delayed, delay_events = self.faults.delays(step)
        clock = time.perf_counter
        started = clock()
        plans = {r: commands.plans[r] for r in sorted(commands.plans) if connected[r]}
        self._issue(step, plans, delayed)
        for robot in np.flatnonzero(delayed).tolist():
            self.sim.hold(robot)
        stepped = clock()
        events = self.sim.step()
        read = clock()
        self.collision_pairs.extend((step, a, b) for a, b in events.collision_pairs)
        self.states = self.sim.read()
        self.pos = self.states.cell.tolist()
        self._drop_passed()
        self.timing["commands"] += stepped - started
        self.timing["sumo"] += read - stepped
        self.timing["reads"] += clock() - read
        self.steps_done = step
        self._delayed = delayed
        return Sensed(
            step=step,
            cells=list(self.pos),
            connected=list(connected),
            delayed=delayed,
            blocked_behind=frozenset(),
            faults=tuple(delay_events),
            authority={},  # links change only between steps
            safety_stops=Uncounted,
            positions=self.states.xy,
            headings=self.states.heading,
        )

    # -- plans -> grants -> SUMO commands ----------------------------------------------------

    def _held_cells(self) -> dict[int, list[int]]:
        """cell -> the robots holding it: each its own cell, the cell it is still coming out
        of, and the cells it was granted (a robot's rear may be in a cell another robot was
        granted: one that reverses into it waits for both)."""
        states = self.states
        stops_at = states.offset + braking_distance(states.speed, self.decel, self.dt)
        held: dict[int, list[int]] = {}
        self._rear_over = {}
        for robot, cell in enumerate(self.pos):
            held.setdefault(cell, []).append(robot)
            behind = int(states.came_from[robot])
            if behind >= 0 and stops_at[robot] < self.clear_offset:
                held.setdefault(behind, []).append(robot)
                self._rear_over.setdefault(behind, []).append(robot)
            for ahead in self.granted.get(robot, ()):
                held.setdefault(ahead, []).append(robot)
        return held

    def _issue(self, step: int, plans: Mapping[int, Sequence[int]], delayed: np.ndarray) -> None:
        """Check the plans, grant each robot the cells it may drive to now (module doc), and
        command it there."""
        refused = self.check.refuse_commands(step, self.pos, plans)
        held = self._held_cells()
        # who reaches each cell first by the plans (the temporal plan graph's order)
        first_at: dict[int, tuple[int, int]] = {}
        for robot, plan in plans.items():
            for t, cell in enumerate(plan[1 : 1 + 2 * self.lookahead], start=1):
                if cell not in first_at or (t, robot) < first_at[cell]:
                    first_at[cell] = (t, robot)
        waiting = [r for r in sorted(plans) if r not in refused and not delayed[r]]
        # a robot behind one that leaves its cell follows it once that one is granted on:
        # the robots waiting for such a grant try again while grants are made
        for _ in range(MAX_PASSES):
            before = dict(self.granted)
            waiting = [r for r in waiting if self._grant(step, r, plans[r], held, first_at)]
            if not waiting or self.granted == before:
                break

    def _grant(
        self,
        step: int,
        robot: int,
        plan: Sequence[int],
        held: dict[int, list[int]],
        first_at: Mapping[int, tuple[int, int]],
    ) -> bool:
        """Grant `robot` the cells of its plan it may drive to now and command it there;
        True when it waits for the robot in its next cell to be granted on first."""
        here = self.pos[robot]
        want = self._want(plan)
        want = self.check.legal_prefix(step, robot, here, want)
        granted = list(self.granted.get(robot, []))
        if granted and (want[: len(granted)] != granted):
            return False  # it is still driving to what it was granted: that stands
        reach = list(granted)
        behind_owner = False
        for t, cell in enumerate(want[len(granted) :], start=len(granted) + 1):
            previous = reach[-1] if reach else here
            owners = [owner for owner in held.get(cell, ()) if owner != robot]
            blocking = [owner for owner in owners if not self._follows(cell, previous, owner)]
            if blocking:
                behind_owner = all(
                    self.pos[owner] == cell and owner not in self.granted for owner in blocking
                )
                break
            first = first_at.get(cell)
            if first is not None and first[1] != robot and first[0] < t:
                break
            reach.append(cell)
            held.setdefault(cell, []).append(robot)
        if reach == granted and (granted or not want):
            return behind_owner
        after = self._after(plan, reach)
        self._command(robot, here, reach, after)
        return behind_owner

    def _follows(self, cell: int, previous: int, owner: int) -> bool:
        """Whether a robot coming into `cell` from `previous` may be granted it behind `owner`,
        which holds it: `owner` leaves it straight on, away from `previous`, on the passage the
        robot takes through it, so SUMO's car-following keeps the robot behind its rear
        (a minimum gap apart, braking as `owner` brakes, a motion delay included), and its
        authority ends at `cell`'s centre, a cell behind the centre `owner` drives to."""
        beyond = straight_on(self.layout, cell, previous)[1]
        if beyond < 0 or cell in self.granted.get(owner, ()):
            return False  # it is to come back into the cell (it reverses in the next)
        if self.pos[owner] == cell:  # its centre is in the cell: it must be granted beyond
            ahead = self.granted.get(owner)
            if not ahead or ahead[0] != beyond:
                return False
        elif self.pos[owner] != beyond or self.states.came_from[owner] != cell:
            return False  # it holds the cell as a grant of its own, not with its body
        edge: str | None = self.states.edge[owner]
        if edge is not None and self.sim.passage(edge)[0] != cell:
            edge = self.sim.edge_before(owner, edge)  # its rear's passage
        return edge == passage_edge_id(cell, previous, beyond)

    def _want(self, plan: Sequence[int]) -> list[int]:
        """The cells the plan moves through next in a straight line, up to its first wait or
        turn (a robot turns standing on a cell's centre), at most lookahead."""
        ahead: list[int] = []
        heading = None
        for previous, cell in zip(plan, plan[1:], strict=False):
            if cell == previous or len(ahead) >= self.lookahead or cell not in self.near[previous]:
                break
            towards = direction_of(self.layout, previous, cell)
            if heading is not None and towards != heading:
                break
            ahead.append(cell)
            heading = towards
        return ahead

    def _after(self, plan: Sequence[int], reach: list[int]) -> int | None:
        """The first cell the plan moves to after the end of `reach` (where the robot faces)."""
        if not reach:
            index = 0
        else:
            try:
                index = len(plan) - 1 - list(plan)[::-1].index(reach[-1])
            except ValueError:
                return None
        for cell in plan[index + 1 :]:
            if cell != plan[index]:
                return cell if cell in self.near[plan[index]] else None
        return None

    def _command(self, robot: int, here: int, reach: list[int], after: int | None) -> None:
        """Turn `robot` on the spot (when standing and facing elsewhere than its next move)
        and drive it straight through `reach`."""
        states, sim = self.states, self.sim
        edge_now = states.edge[robot]
        cell_now, _, exit_now = sim.passage(edge_now)
        turned = False
        if cell_now != here:  # its front is in the next cell already: it goes on from there
            if not reach or reach[0] != cell_now:
                return  # the plan goes elsewhere: it drives on to its authority first
            if len(reach) > 1 and reach[1] != exit_now:
                reach = reach[:1]  # it stops there and turns then
            previous, rest = cell_now, reach[1:]
        else:
            facing = reach[0] if reach else after
            if facing is not None and facing != exit_now:
                if not (states.stopped[robot] and abs(states.offset[robot]) < REACHED_M):
                    return  # moving, and its passage leads elsewhere: it stops first
                if self._rear_over.get(here):
                    # the turn puts its centre on the cell's centre, up to REACHED_M ahead
                    # of where it stands behind a leader's rear: it turns once that is clear
                    return
                edge_now = passage_edge_id(here, *stand_passage(self.layout, here, facing))
                turned = True
            previous, rest = here, reach
        edges = [edge_now]
        for cell in rest:
            edges.append(passage_edge_id(cell, *straight_on(self.layout, cell, previous)))
            previous = cell
        try:
            if turned:
                sim.turn(robot, edges[0], edges, self.stand)
            else:
                sim.authorize(robot, edges, self.stand)
        except SimError:
            return  # it keeps its last authority (it could no longer brake for the new one)
        self.granted[robot] = list(reach)

    def _drop_passed(self) -> None:
        """Granted cells the robot's centre has reached are its own now."""
        for robot, cells in list(self.granted.items()):
            here = self.pos[robot]
            if here in cells:
                cells = cells[cells.index(here) + 1 :]
            if cells:
                self.granted[robot] = cells
            else:
                del self.granted[robot]

    # -- results -----------------------------------------------------------------------------

    def describe(self, robot: int) -> dict:
        """Where SUMO has the robot: its passage and how far its centre is past the cell's."""
        return {
            "edge": self.states.edge[robot],
            "offset": round(float(self.states.offset[robot]), 2),
        }

    def diagnostics(self) -> dict:
        """What a reader of a run needs to look into a collision: SUMO's first pairs."""
        return {"collision_pairs": self.collision_pairs[:50]}

    def safety(self) -> dict[str, int]:
        """The event counts so far: `collisions` are the independent monitor's contacts
        (robots closer than their length, sampled every SUMO step), `sumo_collisions` SUMO's
        own; and the planner errors."""
        totals = self.sim.totals
        return {
            "conflicts": totals["contacts"],
            "collisions": totals["contacts"],
            "sumo_collisions": totals["collisions"],
            "teleports": totals["teleports"],
            "emergency_brakes": totals["emergency_brakes"],
            "emergency_stops": totals["emergency_stops"],
            "planner_errors": self.check.count,
        }

    def planner_errors(self) -> list[dict]:
        """The first planner errors (`whsumo.engine.move_check`), described."""
        return list(self.check.first)
