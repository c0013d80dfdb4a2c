"""`TwoWaySim`: a libsumo run of a two-way floor's export (its passage network).

The session, stepping and SUMO's own event counts are `SumoSim`'s; what differs is the floor's
network (`whsumo.net.twoway`): every cell is passages through its centre, so a robot stands on a
passage, not in a bay, and a robot's cell is the cell its centre is in, found from its edge id
and lane position alone (no lookup tables: a passage is one cell long). `authorize` gives a
robot its route of passages and a movement authority (a SUMO stop) on the last one; `turn`
turns a standing robot on the spot onto another passage of its cell (sumo moves it there in the
next substep, where it is held, then it gets its new route and authority).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from whsumo.errors import SimError
from whsumo.net.twoway import parse_passage, stand_pos
from whsumo.sim.backend import api
from whsumo.sim.commands import LONG_STOP_S
from whsumo.sim.session import _STARTUP_STEPS, SumoSim


@dataclass(frozen=True)
class TwoWayStates:
    """One snapshot of the fleet on a two-way floor, arrays indexed by robot number.

    `cell` is the cell the robot's centre is in, `offset` how far (m) that centre is past the
    cell's centre along its way (negative: still coming in), `came_from` the cell it entered
    `cell` from (-1 at a dead end's closed side), `edge` the passage its front is on, `xy` its
    centre (m) and `heading` (radians, counter-clockwise from +x), as the collision monitor
    computes them."""

    time: float
    cell: np.ndarray
    offset: np.ndarray
    came_from: np.ndarray
    edge: tuple[str, ...]
    pos: np.ndarray  # the front's lane position (m)
    speed: np.ndarray
    stopped: np.ndarray
    xy: np.ndarray
    heading: np.ndarray

    @property
    def lane(self) -> tuple[str, ...]:
        """Every robot's lane (a passage has one)."""
        return tuple(f"{edge}_0" for edge in self.edge)

    def lane_id(self, robot: int) -> str:
        """The SUMO lane id `robot` is on."""
        return f"{self.edge[robot]}_0"


class TwoWaySim(SumoSim):
    """A libsumo session over a two-way floor's export (see module doc)."""

    def __init__(self, export_dir: str | Path, **kwargs) -> None:
        super().__init__(export_dir, **kwargs)
        self.half_length = 0.5 * self.places.robot_length
        self.stand = stand_pos(self.places.cell_m, self.places.robot_length)
        self.authority: list[tuple[str, float] | None] = [None] * len(self.robot_ids)
        self._turns: dict[int, tuple[str, list[str], float]] = {}
        self._passage: dict[str, tuple[int, int, int]] = {}

    def read_states(self) -> TwoWayStates:  # type: ignore[override]
        """The fleet as a two-way run reads it (`read`): what a replay reads and compares."""
        return self.read()

    def _wait_for_fleet(self) -> None:
        """Step until every robot is inserted and stands at its start stop."""
        for _ in range(_STARTUP_STEPS):
            api.simulationStep()
            present = set(api.vehicle.getIDList())
            if present.issuperset(self.robot_ids) and all(
                api.vehicle.isStopped(v) for v in self.robot_ids
            ):
                break
        else:
            missing = [v for v in self.robot_ids if v not in set(api.vehicle.getIDList())]
            raise SimError(
                f"{len(missing)} robots (first {missing[:1]}) were not inserted and stopped "
                f"within {_STARTUP_STEPS} SUMO steps"
            )
        for robot, vid in enumerate(self.robot_ids):
            stop = api.vehicle.getStops(vid, 1)[0]
            edge, pos = stop.lane.rsplit("_", 1)[0], float(stop.endPos)
            # the export's start stop ends with the scenario (a plain sumo run then ends): a
            # robot of a run waits there until it is told to move, however long that is
            api.vehicle.replaceStop(vid, 0, "")
            api.vehicle.setStop(vid, edge, pos, 0, LONG_STOP_S)
            self.authority[robot] = (edge, pos)
            self._commands[robot].route = tuple(api.vehicle.getRoute(vid))

    def passage(self, edge: str) -> tuple[int, int, int]:
        """(cell, entry, exit) of a passage edge (cached: asked for every robot every step)."""
        found = self._passage.get(edge)
        if found is None:
            found = parse_passage(edge)
            if found is None:
                raise SimError(f"edge {edge!r} is not a passage of a two-way floor")
            self._passage[edge] = found
        return found

    def edge_before(self, robot: int, edge: str) -> str | None:
        """The passage before `edge` on the route `robot` was last given (None: `edge` is not
        on it, or is its first): the passage its rear is still on when its front is on `edge`."""
        route = self._commands[robot].route
        index = route.index(edge) if edge in route else 0
        return route[index - 1] if index > 0 else None

    def read(self) -> TwoWayStates:
        """Every robot's cell, offset, passage, speed and centre (see `TwoWayStates`)."""
        self._require_open()
        vehicle = api.vehicle
        n = len(self.robot_ids)
        cell = np.empty(n, dtype=np.int64)
        came_from = np.empty(n, dtype=np.int64)
        offset = np.empty(n)
        front = np.empty(n)
        speed = np.empty(n)
        stopped = np.zeros(n, dtype=bool)
        xy = np.empty((n, 2))
        heading = np.empty(n)
        edges = []
        half_cell = 0.5 * self.places.cell_m
        try:
            for robot, vid in enumerate(self.robot_ids):
                edge = vehicle.getRoadID(vid)
                here, entry, _ = self.passage(edge)
                front[robot] = vehicle.getLanePosition(vid)
                centre = front[robot] - self.half_length
                if centre >= 0 or entry < 0:
                    cell[robot], offset[robot] = here, centre - half_cell
                    came_from[robot] = entry
                else:  # the front has crossed into the next cell, the centre not yet
                    cell[robot], offset[robot] = entry, half_cell + centre
                    came_from[robot] = -1
                speed[robot] = vehicle.getSpeed(vid)
                stopped[robot] = vehicle.isStopped(vid)
                x, y = vehicle.getPosition(vid)
                theta = np.radians(90.0 - vehicle.getAngle(vid))  # SUMO: clockwise from north
                xy[robot] = (
                    x - self.half_length * np.cos(theta),
                    y - self.half_length * np.sin(theta),
                )
                heading[robot] = theta
                edges.append(edge)
        except api.TraCIException as exc:
            raise SimError(f"reading the fleet failed: {exc}") from None
        return TwoWayStates(
            api.simulation.getTime(),
            cell,
            offset,
            came_from,
            tuple(edges),
            front,
            speed,
            stopped,
            xy,
            heading,
        )

    def authorize(self, robot: int, edges: Sequence[str], pos: float) -> None:
        """Route `robot` along the passages `edges` (its current one first) and move its
        authority to `pos` on the last. `SimError` when SUMO refuses (the robot could no
        longer brake for it): the route and authority it had stay."""
        self._require_open()
        vid = self.robot_ids[robot]
        command = self._commands[robot]
        authority = (edges[-1], float(pos))
        self._record("authorize", robot, tuple(edges), pos)
        if authority == self.authority[robot] and tuple(edges) == command.route:
            return
        old_route, old_authority = command.route, self.authority[robot]
        try:
            if tuple(edges) != command.route:
                api.vehicle.setRoute(vid, list(edges))
                command.route = tuple(edges)
            # a new route drops a stop it no longer passes: ask before removing it
            pending = api.vehicle.getStops(vid, 1)
            if authority != old_authority or not pending:
                if pending:
                    api.vehicle.replaceStop(vid, 0, "")
                api.vehicle.setStop(vid, edges[-1], float(pos), 0, LONG_STOP_S)
                self.authority[robot] = authority
        except api.TraCIException as exc:
            self._restore(robot, old_route, old_authority)
            raise SimError(f"{vid}: cannot take authority {edges[-1]}@{pos:g}: {exc}") from None

    def _restore(
        self, robot: int, route: tuple[str, ...], authority: tuple[str, float] | None
    ) -> None:
        vid = self.robot_ids[robot]
        command = self._commands[robot]
        try:
            api.vehicle.setRoute(vid, list(route))
            command.route = route
        except api.TraCIException:
            pass  # the route it drives is still the one given before
        if authority is not None and not api.vehicle.getStops(vid, 1):
            try:
                api.vehicle.setStop(vid, authority[0], authority[1], 0, LONG_STOP_S)
            except api.TraCIException:
                # its old stop is off the route it has now: stop where it can on it
                self._stop_on_route(robot)
                return
        self.authority[robot] = authority

    def _stop_on_route(self, robot: int) -> None:
        """Give `robot` a stop at the centre of the first passage of its route it can still
        brake for (it must never run off its route: SUMO would remove it)."""
        vid = self.robot_ids[robot]
        route = api.vehicle.getRoute(vid)
        for edge in route[api.vehicle.getRouteIndex(vid) :]:
            try:
                api.vehicle.setStop(vid, edge, self.stand, 0, LONG_STOP_S)
            except api.TraCIException:
                continue
            self.authority[robot] = (edge, self.stand)
            return
        raise SimError(f"{vid}: no stop possible on its route {route}")

    def turn(self, robot: int, edge: str, edges: Sequence[str], pos: float) -> None:
        """Turn standing `robot` on the spot onto passage `edge` of its cell, then route it
        along `edges` (starting with `edge`) with its authority at `pos` on the last."""
        self._require_open()
        vid = self.robot_ids[robot]
        self._record("turn", robot, edge, tuple(edges), pos)
        cell, entry, exit_ = self.passage(edge)
        cx, cy = self.places.cell_centres[cell]
        # the front half a body from the centre, towards the passage's exit
        ends = api.lane.getShape(f"{edge}_0")
        dx, dy = ends[-1][0] - cx, ends[-1][1] - cy
        norm = float(np.hypot(dx, dy)) or 1.0
        x, y = cx + self.half_length * dx / norm, cy + self.half_length * dy / norm
        angle = float(np.degrees(np.arctan2(dx, dy)))  # SUMO: clockwise from north
        try:
            api.vehicle.replaceStop(vid, 0, "")
        except api.TraCIException:
            pass
        api.vehicle.setSpeed(vid, 0.0)
        # SUMO maps the point onto the lanes within `matchThreshold` (default 100 m): on a
        # large floor that is thousands of passages per call (0.04 s each at 38,586 cells);
        # the passage is known, a cell's reach is enough
        api.vehicle.moveToXY(
            vid, edge, 0, x, y, angle, keepRoute=2, matchThreshold=self.places.cell_m
        )
        self.authority[robot] = None
        self._commands[robot].route = (edge,)
        self._turns[robot] = (edge, list(edges), float(pos))

    def _after_first_substep(self) -> None:
        """Robots turned on the spot get their route and authority after the first substep of
        the control step (SUMO moves them onto their new passage in it); every substep is
        sampled by the collision monitor and counted as the one-way session's are."""
        if self._turns:
            self._finish_turns()

    def _finish_turns(self) -> None:
        for robot, (edge, edges, pos) in sorted(self._turns.items()):
            vid = self.robot_ids[robot]
            api.vehicle.setSpeed(vid, -1.0)
            try:
                if list(edges) != [edge]:
                    api.vehicle.setRoute(vid, list(edges))
                api.vehicle.setStop(vid, edges[-1], pos, 0, LONG_STOP_S)
                self._commands[robot].route = tuple(edges)
                self.authority[robot] = (edges[-1], pos)
            except api.TraCIException:
                # at least hold it where it turned (its stop on the spot)
                api.vehicle.setStop(vid, edge, self.stand, 0, LONG_STOP_S)
                self.authority[robot] = (edge, self.stand)
        self._turns.clear()
