"""The SUMO world: SUMO moves the robots, with its own kinematics, through the sim layer.

Every control step the controller plans from where the robots really are (this world's
observation); `apply` turns each connected robot's plan into SUMO commands, lets SUMO move the
fleet for one control step, and reads back where every robot got to. The faults of the step
(`FaultInjector`) hold delayed robots; robots whose link is down get no commands.

Commands (docs/design.md, "Two worlds, one controller" and "The execution layer"):
- every command is checked against the floor before it goes further
  (`whsumo.engine.move_check`): a plan that starts elsewhere than the robot, a first move that
  is not an edge, two robots committed to one cell or a swap is refused (the robot holds at
  its cell), and a plan is cut before its first move that is not an edge; each is a planner
  error;
- the checked plans go to one `Executor` in strict mode, kept over the run
  (`whsumo.execute`): a robot is released a cell only once every robot planned there before
  it has left it, i.e. its rear is out (progress is read back as the nodes completed: the
  cells a robot's body has left). A plan from the cell a robot's front is in is prefixed with
  the node its rear is still over, and the cells SUMO was told to drive a robot through stay
  released through a replan; a plan that leaves them is not taken
  (`whsumo.engine.kinematic`). Junction cells are crossed in one movement: the executor does
  not order their visits (the guard below does) and releases a crossing whole, up to the cell
  beyond, or not at all. A planned rotation is held (no kinematic robot can start one); any
  other cycle is a planner error;
- SUMO is told, within that movement authority, a stop at the end of the farthest cell the
  robot reaches without waiting in the next `LOOKAHEAD_STEPS` cells (two cells keep a robot
  cruising, one would make it brake at every cell), with the route up to it;
- a stop cannot lie inside a junction, so crossing one is a single commitment: a robot is given
  an authority past the stop line only when its plan crosses the junction without waiting and
  reaches the first cell beyond it, it is first at its stop line, and `JunctionGuard` grants its
  SUMO connection (no robot holds a foe connection there); otherwise its authority is the end
  of its lane. The grant is kept until the robot's rear has left the junction. Foes are
  measured on the robots' bodies too (`whsumo.plan.junction_geometry`): while a connection is
  held, a robot at a stop line its body would come too near waits short of it (nor leaves a
  bay there), and a crossing is granted only when no robot is, or can no longer be stopped,
  nearer such a stop line. Behind a robot crossing from its lane a robot stops SUMO's gap
  short of the line until that one's rear is that far past it (SUMO sees no leader beyond
  the end of a route), and it enters no bay beside a stop line that asks a clearance;
- each reach is checked against the cells other robots really hold and have been given this
  step (`_issue_commands`), so a robot the guard keeps waiting is never driven into from
  behind; on a lane that turns a corner between junctions it ends where the robot's
  centre stays a length from its leader's (`whsumo.plan.lane_corners`);
- a plan that enters its goal bay parks the robot there; a parked robot whose plan leaves the bay
  is driven out when nobody is in or heading for its access cell (SUMO then lets it in at a gap);
- a delayed robot is held for the step; a disconnected robot gets nothing and stops at its last
  authority by itself. The observation reports those cells with the link loss, so the
  coordinator closes, besides the K-step closure, every cell up to that authority (a junction
  crossing cannot be stopped halfway);
- the SUMO-routing baseline's commands (`Commands.park_at`) send a robot to its station on
  SUMO's own fastest route, once per goal.

Observation: a robot's cell is the cell under its front (its bay when parked). Since the
executor lets a robot into a cell only once the robot before it there has left it, two fronts
never share a lane cell (`shared_cells` counts them, for the diagnostics).
Safety: `collisions` are the independent monitor's contacts (`whsumo.sim.monitor`: two robots
closer than their length, on any lanes, sampled every SUMO step); `sumo_collisions`, teleports
and emergency brakes are SUMO's own counts, each event once.
"""

from __future__ import annotations

import bisect
import math
import time
from collections import defaultdict
from collections.abc import Mapping, Sequence

import numpy as np

from whsumo.config import Scenario
from whsumo.engine.faults import FaultInjector
from whsumo.engine.kinematic import anchor_plans, split_cycles
from whsumo.engine.move_check import CYCLE, MoveCheck
from whsumo.execute import STRICT, ExecutionError, Executor
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.plan.contract import LINK_LOST, Commands, FaultEvent, Sensed, Uncounted
from whsumo.plan.junction_geometry import GAP_M, MAX_CLEARANCE_M, Crossing, junction_bodies
from whsumo.plan.junction_guard import JunctionGuard
from whsumo.plan.lane_corners import LaneCorners
from whsumo.sim import RobotStates, SimError, SumoSim, junction_conflicts, lane_shapes
from whsumo.sim.places import edge_of_lane

LOOKAHEAD_STEPS = 2  # plan steps an authority may cover on a lane (at most K)
BRAKE_MARGIN_M = 0.02  # slack on top of v^2 / 2 decel when shrinking an authority
CLEAR_M = 0.02  # a rear this far into the exit lane has left the junction


class SumoWorld:
    """SUMO moving the robots (`sim` must be open), robots starting at `start_cells`."""

    name = "sumo"

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        start_cells: list[int],
        sim: SumoSim,
        faults: FaultInjector,
    ) -> None:
        self.sim = sim
        self.faults = faults
        self.cells = sim.places.cells
        self.decel = scenario.robot.decel
        # a disconnected robot must stop within K cells on its last authority
        self.lookahead = max(1, min(LOOKAHEAD_STEPS, scenario.planner.k))
        self.robot_length = scenario.robot.length_m
        tables = junction_conflicts(sim.places.net_file)
        bodies = {j: _bodies(t, self.robot_length) for j, t in tables.items()}
        self.guard = JunctionGuard({j: _guard_foes(t) | bodies[j].foes for j, t in tables.items()})
        # junction -> link -> incoming lane -> metres a robot there stays before the stop line
        # while the link is held (`whsumo.plan.junction_geometry`)
        self.clearance = {j: b.clearance for j, b in bodies.items()}
        self.junction_ahead = {  # incoming lane -> the junction it ends at
            c.from_lane: t.junction for t in tables.values() for c in t.connections
        }
        self.stop_cell = {  # incoming lane -> its last cell (ending at the stop line)
            lane: cells[-1]
            for lane in self.junction_ahead
            if (cells := self.cells.lane_cells(lane))
        }
        # lanes that turn a corner between junctions: how near robots may follow on them
        self.corners = LaneCorners(lane_shapes(sim.places.net_file), self.robot_length)
        self._corner_fronts: dict[str, list[float]] = {}  # such a lane -> its robots' fronts
        self.authority_at: dict[int, tuple[str, float]] = {}  # robot -> its authority's place
        self._on_lane: dict[str, set[int]] = {}  # lane -> robots on it or with authority on it
        self._issued: set[int] = set()  # robots commanded so far this step
        self._commanded: set[int] = set()
        self.link_index = {
            (t.junction, c.from_edge, c.to_edge): c.index
            for t in tables.values()
            for c in t.connections
        }
        self.link_lane = {  # (junction, link) -> its internal lane and that lane's metres
            (t.junction, c.index): (c.via, c.length) for t in tables.values() for c in t.connections
        }
        self.kind = layout.kind.tolist()
        self.lane_cell = layout.kind == CellKind.LANE
        # where each cell begins on its lane (0 for a junction cell: a robot's internal lane)
        self.cell_start = np.array(
            [p.start if p.kind == "lane" else 0.0 for p in self.cells.places]
        )
        self.pred = [sorted(layout.graph.predecessors(c)) for c in range(layout.n_cells)]
        self.station_of_cell = {s.cell: s.sumo_id for s in layout.stations}
        # robot -> (junction, lane before it, lane after it, first cell after it)
        self.passage: dict[int, tuple[str, str, str, int]] = {}
        self.committed: dict[int, list[int]] = {}  # robot -> cells up to its authority
        self.collision_pairs: list[tuple[int, str, str]] = []
        self.contacts_where: list[list] = []  # see `_where_contacts`
        self.check = MoveCheck(layout.graph)
        self._claims: dict[int, list[tuple[int, int, bool]]] = {}
        self._occupant_of: dict[int, int] = {}
        self._lane_leader: dict[str, float] = {}  # lane -> front position of its first robot
        self.shared_cells = 0  # observations of two fronts in one lane cell, not split
        self._behind: set[int] = set()  # without the executor: rear robots of such pairs
        # The execution layer: every robot's remaining plan as a temporal plan graph, in strict
        # mode (a robot enters a cell only once the robot planned there before it has reached
        # its next cell). Its authorities bound what SUMO is told; a crossing begun may need
        # the lane cells before, every cell of the junction and the exit cell.
        # Switched on by `sim.execute` (docs/design.md, "The execution layer").
        junction_span = max((len(j.cells) for j in layout.junctions), default=0)
        self.executor = (
            Executor(
                start_cells,
                mode=STRICT,
                max_authority=max(scenario.planner.k, self.lookahead + junction_span + 1),
                junctions={cell for junction in layout.junctions for cell in junction.cells},
            )
            if scenario.sim.execute
            else None
        )
        # refused cycles the planner's own plans do not close (rotations, mostly): held
        self.cycles_held = 0
        self.overruns = 0  # robots SUMO took outside their authority (the executor re-placed them)
        self.plans_kept = 0  # plans not taken: they left cells SUMO was told (`anchor_plans`)
        self.routed_by_sumo: set[int] = set()  # robots the baseline sent on SUMO's own routes
        # robot-steps a robot due to move was held: by the executor (its next cell not
        # released), of those behind a robot whose rear is still over that cell or that is
        # delayed; by SUMO (released, yet its front stayed in its cell: the junction guard, a
        # bay's exit, car-following)
        self.holds = dict.fromkeys(
            ("executor", "executor_rear", "executor_delayed", "executor_standing",
             "executor_late_leader", "executor_junction", "executor_junction_rear", "sumo"), 0
        )  # fmt: skip
        # this step's robots held behind a leader whose rear is still over their next cell:
        # follower -> (leader, the cell the leader's front is in, the lane it is on), see
        # `_release_within`
        self._rear_waits: dict[int, tuple[int, int, str]] = {}
        self.released_within = 0  # cells released to such followers within a control step
        self.steps_done = 0
        # seconds spent, over the run, turning plans into commands, stepping SUMO, reading it
        self.timing = {"commands": 0.0, "sumo": 0.0, "reads": 0.0}
        self._delayed = np.zeros(len(start_cells), dtype=bool)
        self._link_step = 0  # the step whose link faults have been drawn
        self._link_events: list[FaultEvent] = []
        self._authority: dict[int, list[int]] = {}
        self.states = sim.read_states()
        self.pos = self._observe(self.states)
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
            if self.executor is not None:
                self.executor.set_links(self.faults.connected)
            # A robot that has just lost its link may still drive to the end of its last
            # authority (unless parked: then that authority led into its bay).
            self._authority = {
                e.robot: self.committed.get(e.robot, [])
                for e in self._link_events
                if e.kind == LINK_LOST and not self.states.parked[e.robot]
            }
        return Sensed(
            step=step,
            cells=list(self.pos),
            connected=list(self.faults.connected),
            delayed=self._delayed,
            blocked_behind=frozenset(self._behind),
            faults=tuple(self._link_events),
            authority=self._authority,
            safety_stops=Uncounted,  # SUMO's car-following reports no refused moves
            positions=self.states.xy,
            headings=self.states.heading,
        )

    def apply(self, commands: Commands) -> Sensed:
        self.observe()  # the step's link faults come first, observed or not
        step = self.steps_done + 1
        connected = self.faults.connected
        delayed, delay_events = self.faults.delays(step)
        timing, clock = self.timing, time.perf_counter
        started = clock()
        if commands.park_at:
            self._route_to_stations({r: g for r, g in commands.park_at.items() if connected[r]})
        if self.executor is not None:
            robots = self._execute(step, commands.plans, connected)
            self._issue_commands(step, robots, delayed)
            free = self._count_holds(step, np.asarray(connected) & ~delayed, delayed)
        elif commands.plans:
            robots = [r for r in sorted(commands.plans) if connected[r]]
            self._issue_commands(step, robots, delayed, commands.plans)
        for robot in np.flatnonzero(delayed).tolist():
            self.sim.hold(robot)
        stepped = clock()
        events = self.sim.step(between=self._release_within if self._rear_waits else None)
        read = clock()
        self.collision_pairs.extend((step, a, b) for a, b in events.collision_pairs)
        self.states = states = self.sim.read_states()
        self._where_contacts(step, states, delayed)
        self._release_passages(states)
        before = np.asarray(self.pos)
        self.pos = self._observe(states)
        if self.executor is not None:
            self.holds["sumo"] += int((free & (states.cell == before)).sum())
            self._progress(states)
        timing["commands"] += stepped - started
        timing["sumo"] += read - stepped
        timing["reads"] += clock() - read  # the bulk read and the observation made of it
        self.steps_done = step
        self._delayed = delayed
        return Sensed(
            step=step,
            cells=list(self.pos),
            connected=list(connected),
            delayed=delayed,
            blocked_behind=frozenset(self._behind),
            faults=tuple(delay_events),
            authority={},  # links change only between steps
            safety_stops=Uncounted,  # SUMO's car-following holds robots back without a count
            positions=states.xy,
            headings=states.heading,
        )

    def _exec(self) -> Executor:
        """The executor, on its path (`sim.execute`)."""
        assert self.executor is not None, "only with sim.execute"
        return self.executor

    def _execute(
        self, step: int, plans: Mapping[int, Sequence[int]], connected: Sequence[bool]
    ) -> list[int]:
        """Check the connected robots' plans, give them to the executor and release the
        authorities; the robots to command this step (sorted): those with a plan, and those
        still carrying one out.

        A plan that leaves the cells SUMO was told to drive the robot through is not taken
        (`whsumo.engine.kinematic.anchor_plans`: e.g. inside a junction SUMO can route it
        nowhere else, nor stop it). A plan the executor refuses as a
        cycle the planner's own plans do not close on its model of the floor (a rotation,
        which no kinematic robot can start, or a cycle through what the world keeps) leaves
        the robots waiting on their remaining plans; a cycle of the planner's own plans is a
        planner error (`whsumo.engine.kinematic.split_cycles`).
        """
        fresh = {r: plans[r] for r in sorted(plans) if connected[r]}
        refused = self.check.refuse_commands(step, self.pos, fresh)
        legal = self.check.legal_plans(step, {r: p for r, p in fresh.items() if r not in refused})
        for robot in refused:  # an illegal command is not carried out, nor followed later
            legal[robot] = [self.pos[robot]]
        executor = self._exec()
        planned = legal
        anchored, committed, kept = anchor_plans(executor, self.pos, planned, self.committed)
        self.plans_kept += len(kept)
        # a plan anchored behind the robot's front starts that many cells before where the
        # planner saw it: its times are the planner's, not one step late (`Executor.submit`)
        early = np.zeros(len(self.pos), dtype=np.int64)
        for robot, plan in anchored.items():
            early[robot] = len(plan) - len(planned.get(robot, plan))
        report = executor.submit(step, anchored, committed, early)
        rings, cycles = split_cycles(step, self.pos, planned, report, list(connected))
        self.cycles_held += len(rings)
        for robot in cycles:
            self.check.record(step, robot, CYCLE, [self.pos[robot], *planned[robot][1:2]])
        executor.release(step, self._lead())
        unfinished = ~executor.finished
        return [
            r
            for r in range(len(self.pos))
            if connected[r] and (r in fresh or unfinished[r] or r in self.passage)
        ]

    def _lead(self) -> np.ndarray:
        """Per robot whether its front, as last observed, is a node ahead of the node the
        executor has it at (its rear still over the cell behind): it reaches the nodes
        ahead a step sooner (`Executor.release`). A robot the executor has moved on since
        (mid-step) counts none, which only delays it."""
        return (np.asarray(self.pos) != self._exec().cells).astype(np.int64)

    def _count_holds(self, step: int, free: np.ndarray, delayed: np.ndarray) -> np.ndarray:
        """Count this step's holds (`holds`); the robots free to move, released beyond the
        cell their front is in and due to move on: SUMO holds those that do not."""
        ex, robots = self._exec(), np.arange(len(self.pos))
        rows, width = ex.rows, ex.rows.cells.shape[1]
        front = np.asarray(self.pos)
        col = ex.pos + (front != ex.cells)  # the node the front is in (one ahead when straddling)
        nxt = np.minimum(col + 1, width - 1)
        due = (col + 1 < rows.length) & (rows.keys[robots, nxt] <= step + 1) & free
        released = ex.granted > col
        held = due & ~released
        leader, at = ex.pred_robot[robots, nxt], ex.pred_col[robots, nxt]
        lead = np.maximum(leader, 0)
        waits = held & (leader >= 0) & (ex.pos[lead] == at)
        rear = waits & (front[lead] != ex.cells[lead])
        self.holds["executor"] += int(held.sum())
        self.holds["executor_rear"] += int(rear.sum())
        self.holds["executor_delayed"] += int((waits & delayed[lead]).sum())
        self.holds["executor_standing"] += int((waits & (front[lead] == ex.cells[lead])).sum())
        late = held & (leader >= 0) & (ex.pos[lead] < at)
        self.holds["executor_late_leader"] += int(late.sum())
        crossing = held & (leader < 0)
        self.holds["executor_junction"] += int(crossing.sum())
        lane = self.lane_cell
        rear &= ~delayed[lead] & lane[rows.cells[robots, nxt]]
        # at a stop line: held until the exit cell beyond the junction is free; behind a
        # leader whose rear is still over it, as above
        column = np.arange(width)[None, :]
        beyond = lane[rows.cells] & (column > col[:, None]) & (column < rows.length[:, None])
        exit_col = np.argmax(beyond, axis=1)
        crossing &= beyond.any(axis=1)
        leader_x, at_x = ex.pred_robot[robots, exit_col], ex.pred_col[robots, exit_col]
        lead_x = np.maximum(leader_x, 0)
        crossing &= (leader_x >= 0) & (ex.pos[lead_x] == at_x) & (front[lead_x] != ex.cells[lead_x])
        self.holds["executor_junction_rear"] += int(crossing.sum())
        crossing &= ~delayed[lead_x]
        leader = np.where(crossing, leader_x, leader)
        lane_id = self.states.lane_id
        self._rear_waits = {
            f: (int(leader[f]), int(front[leader[f]]), lane_id(int(leader[f])))
            for f in np.flatnonzero(rear | crossing).tolist()
        }
        return due & released

    def _release_within(self) -> None:
        """Between SUMO's substeps: a robot held behind a leader whose rear was still over
        its next cell gets that cell the moment the leader's rear has left it, not a control
        step later. The leader's node is completed in the executor, the authorities released
        again, and the follower's SUMO stop moved on along its lane (`_extend`); one at a
        stop line asks the junction guard for its crossing as at a control step (`_issue`)."""
        ex, clear = self._exec(), self.robot_length + CLEAR_M
        followers = []
        for follower, (leader, cell, lane_then) in list(self._rear_waits.items()):
            if ex.cells[leader] == cell:  # completed already (it leads two followers)
                followers.append(follower)
                del self._rear_waits[follower]
                continue
            lane, pos = self.sim.front(leader)
            if lane == lane_then and pos - self.cell_start[cell] < clear:
                continue  # its rear is still over the cell behind (as `_progress` reads it)
            ex.advance(leader, cell)
            followers.append(follower)
            del self._rear_waits[follower]
        if not followers:
            return
        ex.release(self.steps_done + 1, self._lead())
        for follower in followers:
            self._extend(follower)

    def _extend(self, robot: int) -> None:
        """Tell SUMO, mid-step, what a follower's authority now holds: a junction crossing
        (`_cross`) or more of its lane (`_extend_lane`)."""
        ahead = self._ahead(robot)
        if len(ahead) > 1 and self.kind[ahead[1]] == CellKind.JUNCTION:
            self._cross(robot)
        else:
            self._extend_lane(robot)

    def _on_a_lane(self, robot: int) -> bool:
        """`robot` is on a lane of the floor, not crossing a junction (in SUMO or by the
        guard's grant) and not parked: what a mid-step release may move on."""
        states = self.states
        return (
            robot not in self.passage
            and not states.parked[robot]
            and bool(states.on_road[robot])
            and states.lane_id(robot)[0] != ":"
        )

    def _cross(self, robot: int) -> None:
        """Mid-step, `robot` at a stop line asks for the crossing its authority now holds:
        as at a control step (`_issue`: first on its lane, the guard's grant, the bodies'
        clearances), from the step's start, which for a robot standing at its stop line is
        where it still is. A robot still rolling up to its stop line is commanded only once
        the guard has granted the crossing: it is then told a stop beyond the junction, on
        another lane, so where it has got to since the step's start does not matter; refused,
        it keeps the stop it was told (a new one on its lane, from where it was at the step's
        start, might be one it can no longer brake for)."""
        states = self.states
        if not self._on_a_lane(robot):
            return
        want = self._want(robot, self._ahead(robot))
        rolling = float(states.speed[robot]) > 0.05
        self._issue(robot, want, states, False, crossing_only=rolling)
        self.released_within += robot in self.passage

    def _extend_lane(self, robot: int) -> None:
        """Move `robot`'s SUMO stop on along its lane to the end of its authority (as far as
        `_want` goes), mid-step: only plain lane cells of the lane it is on, away from corners
        and bays; a stop line keeps the clearance the guard's links ask (`_stop_short`)."""
        lane_now = self.states.lane_id(robot)
        if not self._on_a_lane(robot) or lane_now in self.corners:
            return
        start, told = self.pos[robot], self.committed.get(robot, [])
        reach = []
        for cell in self._want(robot, self._ahead(robot)):
            if not self.lane_cell[cell] or self.cells[cell].lane != lane_now:
                break
            reach.append(cell)
        short = self._stop_short(robot, start, reach)
        if not reach or len(reach) <= len(told) or reach[: len(told)] != told:
            return
        place = self.cells[reach[-1]]
        try:
            self.sim.drive(robot, [edge_of_lane(lane_now)], lane_now, place.end - short)
        except SimError:
            return
        self.committed[robot] = reach
        self.authority_at[robot] = (lane_now, place.end - short)
        self.released_within += 1

    def _progress(self, states: RobotStates) -> None:
        """The graph nodes the robots completed this step: the cells their rears have left. A
        robot's front may be one node ahead of its rear; a robot SUMO took outside its
        authority is placed where its front is (counted: with every SUMO authority inside the
        executor's, that never happens)."""
        executor = self._exec()
        # the rear has left the cell behind the front's: the front is a length into its cell
        clear = states.parked | ~states.on_road
        clear |= states.pos - self.cell_start[states.cell] >= self.robot_length + CLEAR_M
        try:
            executor.observe(self.pos, ~clear)
        except ExecutionError:  # robot by robot, placing those outside their authority
            for robot in np.flatnonzero(executor.cells != states.cell).tolist():
                front = self.pos[robot]
                ahead = executor.authority(robot)
                if front not in ahead:
                    executor.place(robot, front)
                    self.overruns += robot not in self.routed_by_sumo  # (those drive no plan)
                    continue
                index = ahead.index(front)
                if clear[robot]:
                    executor.advance(robot, front)
                elif index > 0:
                    executor.advance(robot, ahead[index - 1])

    def _ahead(self, robot: int) -> list[int]:
        """The robot's front cell and the cells of its authority beyond it."""
        authority = self._exec().authority(robot)
        front = self.pos[robot]
        if front in authority:
            authority = authority[authority.index(front) + 1 :]
        return [front, *authority]

    def _where_contacts(self, step: int, states: RobotStates, delayed: np.ndarray) -> None:
        """Where the robots of the monitor's first contacts were at the end of the step they
        began in (lane, front position, cell, and what the executor held): for the reader of
        a run that had one."""
        monitor = self.sim.monitor
        first = monitor.count.first if monitor is not None else []
        for _, a, b, gap in first[len(self.contacts_where) :]:
            self.contacts_where.append(
                [step, gap, *(self._where(robot, states, delayed) for robot in (a, b))]
            )

    def _where(self, robot: int, states: RobotStates, delayed: np.ndarray) -> dict:
        where = {
            "robot": robot,
            "lane": states.lane_id(robot),
            "pos": round(float(states.pos[robot]), 2),
            "cell": int(states.cell[robot]),
            "delayed": bool(delayed[robot]),
            "crossing": robot in self.passage,
        }
        if self.executor is not None:
            where["node"] = int(self.executor.cells[robot])
            where["authority"] = self.executor.authority(robot)
            where["told"] = self.committed.get(robot, [])
        return where

    def _route_to_stations(self, goals: dict[int, int]) -> None:
        """The SUMO-routing baseline: each robot parks at its goal station on SUMO's route."""
        self.routed_by_sumo.update(goals)
        for robot in sorted(goals):
            station = self.station_of_cell[goals[robot]]
            if self.sim.station_of(robot) == station or self.states.junction[robot]:
                continue  # already heading there, or inside a junction (routed once out)
            try:
                edges = self.sim.route_to(robot, station)
                self.sim.park_at(robot, station, edges, self.sim.places.service_s)
            except SimError:
                continue  # e.g. too close to brake for it now: tried again next step

    # -- plan -> commands --------------------------------------------------------------------

    def _issue_commands(
        self,
        step: int,
        robots: list[int],
        delayed: np.ndarray,
        plans: Mapping[int, Sequence[int]] | None = None,
    ) -> None:
        """Command `robots`, each after the robot whose cell it wants next (see `_issue`):
        within their executor authorities, or without the executor along their `plans`.

        A robot's reach is checked against the cells the robots around it really hold and
        have been given this step (`claims`: cell -> [(robot, step index, ends there)]), so a
        robot that lags its plan, or that the junction guard keeps waiting, is never driven
        into from behind: the planner's table says the cell is free, SUMO says it is not.
        """
        states = self.states
        claims: dict[int, list[tuple[int, int, bool]]] = defaultdict(list)
        commanded = set(robots)
        for robot, cell in enumerate(self.pos):
            if self.kind[cell] == CellKind.LANE and robot not in commanded:
                claims[cell].append((robot, 0, True))  # not moved by us this step: it stays
        self._claims = claims
        self._occupant_of = {cell: robot for robot, cell in enumerate(self.pos)}
        leader: dict[str, float] = {}
        corner_fronts: dict[str, list[float]] = defaultdict(list)
        for robot in np.flatnonzero(states.on_road).tolist():
            lane = states.lane_id(robot)
            leader[lane] = max(leader.get(lane, 0.0), float(states.pos[robot]))
            if lane in self.corners:
                corner_fronts[lane].append(float(states.pos[robot]))
        self._lane_leader = leader
        self._corner_fronts = {lane: sorted(fronts) for lane, fronts in corner_fronts.items()}
        self._on_lane = self._robots_by_lane(states)
        self._issued = set()
        self._commanded = commanded
        if plans is None:
            # What each robot may drive through: its executor authority, as far as `_want`
            # takes it (the plans were checked against the floor before the executor).
            wants = {robot: self._want(robot, self._ahead(robot)) for robot in robots}
        else:
            wants = self._wants_of_plans(step, robots, plans)
        # Depth first: a robot is commanded once the robots in the cells it wants are. A cycle
        # (robots wanting each other's cells) is broken by keeping one of them where it is.
        order = sorted(robots, key=lambda r: r not in self.passage)  # committed crossings first
        done: set[int] = set()
        visiting: set[int] = set()
        for root in order:
            stack = [root]
            while stack:
                robot = stack[-1]
                if robot in done:
                    stack.pop()
                    continue
                visiting.add(robot)
                blocker = self._unresolved_blocker(robot, wants[robot], done, commanded)
                if blocker is not None and blocker not in visiting:
                    stack.append(blocker)
                    continue
                self._issue(
                    robot, wants[robot] if blocker is None else [], states, bool(delayed[robot])
                )
                self._issued.add(robot)
                visiting.discard(robot)
                done.add(robot)
                stack.pop()

    def _wants_of_plans(
        self, step: int, robots: list[int], plans: Mapping[int, Sequence[int]]
    ) -> dict[int, list[int]]:
        """Without the executor: the cells each robot's plan drives it through next. The
        system's check comes before anything becomes a SUMO route or stop: an illegal command
        is refused (the robot holds at its cell), an authority is cut before a move that is
        not an edge of the floor."""
        refused = self.check.refuse_commands(step, self.pos, {r: plans[r] for r in robots})
        wants: dict[int, list[int]] = {}
        for robot in robots:
            plan = plans[robot]
            if robot in refused:
                wants[robot] = []
                continue
            want = self._want(robot, plan)
            if robot in self.passage and self.passage[robot][3] not in plan:
                wants[robot] = want  # the crossing it is in: the world's own cells
            else:
                wants[robot] = self.check.legal_prefix(step, robot, plan[0], want)
        return wants

    def _robots_by_lane(self, states: RobotStates) -> dict[str, set[int]]:
        """Lane -> the robots on it or with their authority on it."""
        on_lane: dict[str, set[int]] = defaultdict(set)
        for robot in np.flatnonzero(states.on_road).tolist():
            on_lane[states.lane_id(robot)].add(robot)
        for robot, (lane, _) in self.authority_at.items():
            on_lane[lane].add(robot)
        return on_lane

    def _want(self, robot: int, path: Sequence[int]) -> list[int]:
        """The cells `robot`'s plan drives it through next: up to `lookahead` moves
        without a wait; through a junction only when the plan crosses it without waiting, up
        to the first cell beyond; a robot already crossing, at least that far."""
        kind = self.kind
        if robot in self.passage:
            _, _, exit_lane, exit_cell = self.passage[robot]
            if exit_cell not in path:  # the plan went another way: the crossing cannot
                return [] if path[0] == exit_cell else [exit_cell]
            cut = path.index(exit_cell)
            cells = list(path[1 : cut + 1])
            for c in path[cut + 1 : cut + self.lookahead]:
                if c == path[cut] or kind[c] != CellKind.LANE or self.cells[c].lane != exit_lane:
                    break
                cells.append(c)
            return cells
        ahead: list[int] = []
        for i in range(1, len(path)):
            c = path[i]
            if c == path[i - 1]:
                break  # the plan waits here
            if len(ahead) >= self.lookahead and not (
                ahead and kind[ahead[-1]] == CellKind.JUNCTION
            ):
                break  # (a crossing begun inside the window goes on to its exit cell)
            ahead.append(c)
            if kind[c] == CellKind.BAY:
                break
        # a crossing that does not reach a lane cell beyond the junction is not started
        while ahead and kind[ahead[-1]] == CellKind.JUNCTION:
            ahead.pop()
        return ahead

    def _unresolved_blocker(
        self, robot: int, want: list[int], resolved: set[int], commanded: set[int]
    ) -> int | None:
        """A robot not yet commanded that holds a lane cell `robot` wants."""
        occupant = self._occupant_of
        for cell in want:
            other = occupant.get(cell)
            if (
                other is not None
                and other != robot
                and other in commanded
                and other not in resolved
            ):
                return other
        return None

    def _issue(
        self,
        robot: int,
        want: list[int],
        states: RobotStates,
        delayed: bool,
        crossing_only: bool = False,
    ) -> None:
        """Cut `want` at the first cell another robot holds or has been given or that would
        bring it within a length of its leader round a lane's corner, get the junction
        crossing from the guard, and command the rest; with `crossing_only`, only if the
        guard granted the crossing (else the robot keeps the stop it was told)."""
        kind, claims = self.kind, self._claims
        start = self.pos[robot]
        crossing = robot in self.passage
        if delayed and not crossing:
            want = []  # held this step: it asks for nothing (a crossing begun goes on)
        if (
            want
            and kind[start] == CellKind.BAY
            and (
                any(other != robot for other, _, _ in claims.get(want[0], ()))
                or self._clearance_at(robot, want[0]) > 0
            )
        ):
            # leave a bay only onto a lane cell nobody else is in or heading for, and not at a
            # stop line a robot crossing asks to be kept clear (it comes out at the bay's end)
            want = []
        reach, crossing = self._reach(robot, start, want, states, crossing)
        if crossing_only and not crossing:
            return
        if (
            reach
            and kind[reach[-1]] == CellKind.BAY
            and self._clearance_at(robot, reach[-2] if len(reach) > 1 else start) > 0
        ):
            # SUMO parks a robot in a bay beside a stop line with its front at the line: it
            # waits out the clearance the links held there ask on the lane, as any robot does
            reach.pop()
        short = 0.0
        exit_cell = self.passage[robot][3] if robot in self.passage else None
        if not crossing or (reach and reach[-1] != exit_cell):
            # a crossing that drives on past its exit cell to the stop line of the next
            # junction keeps the clearance the links held there ask, as any robot does
            short = self._stop_short(robot, start, reach)
        if not crossing:
            short = max(
                short, self._past_corner_limit(robot, reach[-1] if reach else start, states)
            )
        old_reach = self.committed.get(robot, [])
        target = self._command(robot, start, reach, states, short)
        cells = [start] + reach
        if target not in cells:
            # It keeps its last authority (it could not brake for the new one, or SUMO
            # refused it): claim what it will really drive through.
            ahead = old_reach[old_reach.index(start) + 1 :] if start in old_reach else old_reach
            cells = [start] + ahead
        last = cells.index(target) if target in cells else 0
        for index, cell in enumerate(cells[: last + 1]):
            if kind[cell] == CellKind.LANE:
                claims[cell].append((robot, index, index == last))

    def _reach(
        self, robot: int, start: int, want: list[int], states: RobotStates, crossing: bool
    ) -> tuple[list[int], bool]:
        """The cells of `want` `robot` may drive through (cut at the first one another robot
        holds or has been given, or past its corner limit, `_corner_limit`), and whether it
        crosses a junction; a crossing begun (`crossing`) cannot stop inside the junction."""
        kind = self.kind
        crossed = crossing
        reach: list[int] = []
        for index, cell in enumerate(want, start=1):
            if kind[cell] == CellKind.JUNCTION:
                reach.append(cell)
                continue
            if not crossing and not self._free(cell, index, robot):
                break
            entering = bool(reach) and kind[reach[-1]] == CellKind.JUNCTION
            if not (entering and crossed) and self._past_corner_limit(robot, cell, states) > 0:
                break  # round a corner of the lane it would come within a length of its leader
            if entering and not crossing:
                if not self._grant(robot, start, reach, cell, states):
                    break
                crossing = True
            reach.append(cell)
        while reach and kind[reach[-1]] == CellKind.JUNCTION:
            reach.pop()  # a crossing cut before its exit is not started
        return reach, crossing

    def _past_corner_limit(self, robot: int, cell: int, states: RobotStates) -> float:
        """How far an authority at the end of `cell` would lie past `_corner_limit` on its lane
        (negative or -infinity: not past it; -infinity for a cell not on a lane)."""
        if self.kind[cell] != CellKind.LANE:
            return -math.inf
        place = self.cells[cell]
        return place.end - self._corner_limit(robot, place.lane, place.end, states)

    def _corner_limit(self, robot: int, lane: str, front_to: float, states: RobotStates) -> float:
        """The farthest front `robot`, asked to drive to `front_to` on `lane`, may reach behind
        the robot ahead of it there, if a corner of the lane could bring them within a length
        (`whsumo.plan.lane_corners`); infinity otherwise."""
        fronts = self._corner_fronts.get(lane)
        if not fronts:
            return math.inf
        # its front on the lane (or leaving a bay on it, at the bay's end); not there yet: -inf
        mine = float(states.pos[robot]) if states.lane_id(robot) == lane else -math.inf
        ahead = bisect.bisect_right(fronts, mine)
        if ahead == len(fronts):
            return math.inf
        return self.corners.follow_limit(lane, fronts[ahead], mine, front_to)

    def _stop_short(self, robot: int, start: int, reach: list[int]) -> float:
        """How far before the end of its reach a robot that does not cross stops: at a stop
        line, the clearance the links held at the junction ahead ask (`_clearance_at`); a
        reach that would end in a cell it may not enter at all is cut before it."""
        short = self._clearance_at(robot, reach[-1] if reach else start)
        if short >= MAX_CLEARANCE_M and reach:
            reach.pop()
            short = self._clearance_at(robot, reach[-1] if reach else start)
        return min(short, MAX_CLEARANCE_M)

    def _clearance_at(self, robot: int, cell: int) -> float:
        """How far before its stop line `robot` must stop when its authority ends in `cell`:
        the most any link another robot holds at the junction ahead asks of the cell's lane
        (0 for a cell not at a stop line)."""
        place = self.cells[cell]
        lane = place.lane
        if self.kind[cell] != CellKind.LANE or self.stop_cell.get(lane) != cell:
            return 0.0
        junction = self.junction_ahead[lane]
        clearance = self.clearance[junction]
        holders = self.guard.holders(junction)
        bodies = max(
            (clearance[link].get(lane, 0.0) for other, link in holders.items() if other != robot),
            default=0.0,
        )
        return max(bodies, self._gap_behind_crossing(robot, lane, junction, holders))

    def _gap_behind_crossing(
        self, robot: int, lane: str, junction: str, holders: Mapping[int, int]
    ) -> float:
        """How far before its stop line a robot on `lane` stops while a robot crossing from
        that lane may still stand with its rear less than SUMO's gap past the line (0 if none).

        The stop-line clearances (`whsumo.plan.junction_geometry`) take it that SUMO keeps a
        follower its gap behind the robot ahead; but a robot whose route ends at its stop line
        (or in a bay there) looks for leaders on its route only: once the rear of the one ahead
        has left the lane, SUMO drives it right up to the line, and a robot delayed there with
        its rear just past the line is then 0.79 m away, centre to centre, round a left turn.
        A rear at or behind the line is taken as at the line (a delay can stop it anywhere
        from there on), so the stop is told before the follower is too near to brake for it.
        """
        states, need = self.states, 0.0
        for other, link in holders.items():
            passage = self.passage.get(other)
            if other == robot or passage is None or passage[1] != lane:
                continue
            lane_now, (inside, inside_m) = states.lane_id(other), self.link_lane[junction, link]
            if lane_now == lane:
                front = float(states.pos[other]) - self.cells[self.stop_cell[lane]].end
            elif lane_now == inside:
                front = float(states.pos[other])  # metres past the stop line
            elif lane_now == passage[2]:
                front = inside_m + float(states.pos[other])
            else:
                continue  # parked, or gone
            rear = max(0.0, front - self.robot_length)  # metres past the stop line
            need = max(need, GAP_M + 1e-3 - rear)
        return need

    def _clear_of_bodies(self, robot: int, junction: str, link: int, states: RobotStates) -> bool:
        """No robot but `robot` is, or may get before it can be stopped, nearer its stop line
        than link `link` of `junction` asks of its lane: a robot commanded later this step is
        stopped short of it (if it can brake), any other one drives to its authority."""
        for lane, clearance in self.clearance[junction][link].items():
            line = self.cells[self.stop_cell[lane]].end if lane in self.stop_cell else None
            if line is None:
                continue
            for other in self._on_lane.get(lane, ()):
                if other == robot or states.parked[other]:
                    continue  # (a robot parked in a bay stands beside the lane)
                # on the lane, or leaving a bay on it (SUMO lets it in at the bay's end)
                on_it = states.lane_id(other) == lane
                front = float(states.pos[other]) if on_it else -1e9
                authority = self.authority_at.get(other)
                farthest = authority[1] if authority and authority[0] == lane else front
                if other in self._commanded and other not in self._issued and on_it:
                    speed = float(states.speed[other])
                    farthest = min(
                        farthest, front + speed * speed / (2.0 * self.decel) + BRAKE_MARGIN_M
                    )
                if max(farthest, front) > line - clearance + 1e-6:
                    return False
        return True

    def _free(self, cell: int, index: int, robot: int) -> bool:
        """`robot` may be in `cell` `index` steps from now: nobody stops there, and whoever
        passes through it gets there earlier."""
        for other, when, ends in self._claims.get(cell, ()):
            if other != robot and (ends or when >= index):
                return False
        return True

    def _grant(
        self, robot: int, start: int, reach: list[int], exit_cell: int, states: RobotStates
    ) -> bool:
        """Ask the guard for the connection from the lane before `reach`'s junction cells to
        `exit_cell`'s lane; on a grant the robot is crossing until its rear is out."""
        lane_now = states.lane_id(robot)
        if not states.on_road[robot] or lane_now[0] == ":":
            return False  # still in its bay, or already inside a junction
        if states.pos[robot] < self._lane_leader.get(lane_now, 0.0):
            return False  # another robot is ahead of it on its lane
        first = next(i for i, c in enumerate(reach) if self.kind[c] == CellKind.JUNCTION)
        before = reach[first - 1] if first > 0 else start
        if self.kind[before] != CellKind.LANE:
            return False
        junction = self.cells[reach[first]].junction
        from_lane = self.cells[before].lane
        exit_lane = self.cells[exit_cell].lane
        link = self.link_index.get((junction, edge_of_lane(from_lane), edge_of_lane(exit_lane)))
        if (
            link is None
            or self.guard.where.get(robot) is None
            and (not self._clear_of_bodies(robot, junction, link, states))
        ):
            return False
        if not self.guard.request(robot, junction, link):
            return False
        self.passage[robot] = (junction, from_lane, exit_lane, exit_cell)
        return True

    def _command(
        self, robot: int, start: int, reach: list[int], states: RobotStates, short: float = 0.0
    ) -> int:
        """Park, drive or hold `robot` as far as the last cell of `reach` (`short` metres
        before its end); the cell its authority really ends in (an authority it can no longer
        brake for stays)."""
        lane_now = states.lane_id(robot)
        if reach and self.kind[reach[-1]] == CellKind.BAY:
            station = self.station_of_cell[reach[-1]]
            if self.sim.station_of(robot) != station:
                try:
                    self.sim.park_at(
                        robot,
                        station,
                        self._edges(lane_now, [start] + reach),
                        self.sim.places.service_s,
                    )
                except SimError:
                    return self._current_target(robot, start)
            self.committed[robot] = reach
            self.authority_at.pop(robot, None)  # it parks: no authority on a lane
            return reach[-1]
        if not reach:
            if self.kind[start] != CellKind.LANE:
                return start  # parked and staying (or inside a junction: nothing to say)
            reach_cells, target = [start], start
        else:
            reach_cells, target = reach, reach[-1]
        if lane_now and lane_now[0] == ":":
            edges = list(self.sim.route(robot))  # inside a junction the route cannot change
        else:
            edges = self._edges(lane_now, [start] + reach_cells)
        if not self._drive(robot, edges, target, states, short):
            return self._current_target(robot, start)
        self.committed[robot] = reach
        return target

    def _current_target(self, robot: int, start: int) -> int:
        committed = self.committed.get(robot)
        return committed[-1] if committed else start

    def _edges(self, lane_now: str, cells: list[int]) -> list[str]:
        """The route from the robot's edge now through the lanes of `cells`."""
        edges: list[str] = []
        if lane_now and lane_now[0] != ":":
            edges.append(edge_of_lane(lane_now))
        for cell in cells:
            place = self.cells[cell]
            if place.kind == "junction" or not place.lane:
                continue
            edge = edge_of_lane(place.lane)
            if not edges or edges[-1] != edge:
                edges.append(edge)
        return edges

    def _drive(
        self, robot: int, edges: list[str], target: int, states: RobotStates, short: float = 0.0
    ) -> bool:
        """Authority at the end of `target` (less `short` metres), unless the robot can no
        longer brake for it."""
        place = self.cells[target]
        lane, pos = place.lane, place.end - short
        if states.lane_id(robot) == lane and not states.parked[robot]:
            speed = float(states.speed[robot])
            room = pos - float(states.pos[robot])
            if room < speed * speed / (2.0 * self.decel) + BRAKE_MARGIN_M:
                return False
        try:
            self.sim.drive(robot, edges, lane, pos)
        except SimError:
            return False
        self.authority_at[robot] = (lane, pos)
        self._on_lane.setdefault(lane, set()).add(robot)
        return True

    def _release_passages(self, states: RobotStates) -> None:
        """A crossing ends when the robot's rear has left the junction (or it parked)."""
        for robot, (_, from_lane, exit_lane, _) in list(self.passage.items()):
            lane = states.lane_id(robot)
            if lane[0] == ":" or (lane == from_lane and not states.parked[robot]):
                continue  # inside, or not there yet
            if (
                lane == exit_lane
                and not states.parked[robot]
                and states.pos[robot] < self.robot_length + CLEAR_M
            ):
                continue  # its rear is still in the junction
            del self.passage[robot]
            self.guard.release(robot)

    # -- observation -------------------------------------------------------------------------

    def _observe(self, states: RobotStates) -> list[int]:
        """Each robot's cell: the cell under its front (its bay when parked). Two fronts in
        one lane cell are counted (`shared_cells`): the executor lets a robot into a cell only
        once the one before it there has reached its next cell, so they should never be."""
        self._behind = set()
        if self.executor is None:
            return self._observe_split(states)
        cells = states.cell.tolist()
        on_lane = self.lane_cell[states.cell] & ~states.parked
        _, counts = np.unique(states.cell[on_lane], return_counts=True)
        self.shared_cells += int((counts > 1).sum())
        return cells

    def _observe_split(self, states: RobotStates) -> list[int]:
        """Without the executor: each robot's planner cell, two fronts in one cell told apart
        (see module doc)."""
        cells = states.cell.tolist()
        values, counts = np.unique(states.cell, return_counts=True)
        shared = values[counts > 1].tolist()
        if not shared:
            return cells
        taken = set(cells)
        # The robots of each shared cell, by robot id (one sort for all: not a scan per cell)
        by_cell = np.argsort(states.cell, kind="stable")
        first = np.searchsorted(states.cell[by_cell], shared).tolist()
        for cell, a, n in zip(shared, first, counts[counts > 1].tolist(), strict=True):
            robots = sorted(by_cell[a : a + n].tolist(), key=lambda r: -float(states.pos[r]))
            place = self.cells[cell]
            if len(robots) == 2 and place.kind == "lane":
                behind = self._cell_behind(cell, place, taken)
                if behind is None or behind in taken:
                    # No room behind (a queue packed at SUMO's 0.85 m standstill gap): the one
                    # in front, close to the next cell, counts as in it. The two must not look
                    # like one cell: the planner would let the rear one go first, which SUMO
                    # cannot do, and the front one would wait for it for ever.
                    ahead = self._cell_ahead(cell, place)
                    if ahead is not None and ahead not in taken:
                        cells[robots[0]] = ahead
                        taken.add(ahead)
                        continue
            for rear in robots[1:]:
                behind = self._cell_behind(cell, place, taken)
                if behind is not None and behind not in taken:
                    cells[rear] = behind
                    taken.add(behind)
                else:
                    self.shared_cells += 1
                    if place.kind == "lane":
                        self._behind.add(rear)  # it cannot move before the one ahead does
        return cells

    def _cell_ahead(self, cell: int, place) -> int | None:
        """The next cell of the same lane, if there is one."""
        return self._along_lane(cell, place.lane, 1)

    def _cell_behind(self, cell: int, place, taken) -> int | None:
        """Where a robot is whose front shares `cell` with a robot ahead: the lane cell behind,
        or at the start of a lane the free junction cell it is coming out of."""
        if place.kind != "lane":
            return None
        behind = self._along_lane(cell, place.lane, -1)
        if behind is not None:
            return behind
        ring = [c for c in self.pred[cell] if self.kind[c] == CellKind.JUNCTION and c not in taken]
        return ring[0] if ring else None

    def _along_lane(self, cell: int, lane: str, step: int) -> int | None:
        """The cell `step` cells from `cell` along `lane`, None past either end."""
        lane_cells = self.cells.lane_cells(lane)
        i = lane_cells.index(cell) + step
        return lane_cells[i] if 0 <= i < len(lane_cells) else None

    # -- results -----------------------------------------------------------------------------

    def describe(self, robot: int) -> dict:
        """Where SUMO has the robot: its lane and its front's position on it."""
        return {"lane": self.states.lane_id(robot), "pos": round(float(self.states.pos[robot]), 2)}

    def diagnostics(self) -> dict:
        """What a reader of a run needs to look into a collision or an odd observation."""
        monitor = self.sim.monitor
        ids = self.sim.robot_ids
        return {
            "collision_pairs": self.collision_pairs[:50],
            # the monitor's first contacts: SUMO time, the two robots, their centres' distance
            "contacts_first": [[t, ids[a], ids[b], gap] for t, a, b, gap in monitor.count.first]
            if monitor is not None
            else [],
            "shared_cell_observations": self.shared_cells,
            "contacts_where": self.contacts_where,
            "cycles_held": self.cycles_held,
            "authority_overruns": self.overruns,
            "plans_kept": self.plans_kept,
            "holds": dict(self.holds),
            "released_within_step": self.released_within,
        }

    def safety(self) -> dict[str, int]:
        """The event counts so far (final once the SUMO session is closed): `collisions` are
        the independent monitor's contacts (robots closer than their length, sampled every
        SUMO step), `sumo_collisions` SUMO's own; in SUMO a conflict is a collision."""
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


def _bodies(table, length_m: float):
    """The body-based foes and stop-line clearances of one junction's links."""
    return junction_bodies(
        [Crossing(c.shape, c.from_shape, c.to_shape, c.from_lane) for c in table.connections],
        length_m,
    )


def _guard_foes(table) -> np.ndarray:
    """SUMO's foe matrix, plus: connections that leave one lane or enter one lane are foes.

    Connections from the same lane share their first metres, and SUMO's car-following does
    not see a leader on a sibling internal lane (robots following each other into different
    turns collided in the junction); the same connection twice is plain following (the
    bodies' foes, `_bodies`, make a tight turn one robot at a time)."""
    foes = table.foes.copy()
    for a in table.connections:
        for b in table.connections:
            if a.index != b.index and (a.from_edge == b.from_edge or a.to_edge == b.to_edge):
                foes[a.index, b.index] = True
    return foes
