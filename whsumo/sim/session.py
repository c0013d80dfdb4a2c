"""`SumoSim`: one libsumo run of an exported scenario, stepped one control step at a time.

This is the only module that starts, steps and stops libsumo, and with `commands` and `state`
the only one that imports it. libsumo is a process-wide singleton, so at most one `SumoSim` is
open at a time (a second start is refused, not silently merged) and every exit path of the
`with` block, KeyboardInterrupt included, closes it. Starting steps SUMO until every robot of
the export is inserted and parked, so the first `read_states` sees the whole fleet at its
stations. `step` runs the substeps of one control step and returns what went wrong in it, each
event counted once: a collision is one (pair of robots, contact) however many substeps the
contact lasts, likewise an emergency stop per robot. After every SUMO step the independent
`CollisionMonitor` samples the fleet's positions: its contacts are counted beside SUMO's
collisions (SUMO cannot see two robots meeting on opposite edges).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np
from PIL import Image

from whsumo.atomic import atomic_open
from whsumo.errors import InputError, SimError
from whsumo.net.binaries import sumo_binary
from whsumo.net.ids import vehicle_id
from whsumo.net.sumocfg import sumo_seed
from whsumo.sim import backend, commands
from whsumo.sim.backend import api
from whsumo.sim.monitor import CollisionMonitor
from whsumo.sim.places import ExportPlaces
from whsumo.sim.state import RobotStates, read_states
from whsumo.sim.trips import TripLog

# Steps allowed for the fleet to be inserted and to park at start (it takes two).
_STARTUP_STEPS = 20

_active: SumoSim | None = None

SUMO_LOG = "sumo-messages.log"  # SUMO's warnings and errors, in the export folder
GUI_VIEW = "View #0"  # sumo-gui's main view
# sumo-gui's window around its view (menus, toolbars, status bar), in pixels, as measured
# under Xvfb: the window is made this much larger than the picture wanted.
GUI_CHROME = (10, 186)


@dataclass(frozen=True)
class StepEvents:
    """What happened during one control step: events counted once each, plus who was involved."""

    time: float
    collisions: int = 0
    contacts: int = 0  # the independent monitor's (`whsumo.sim.monitor`)
    teleports: int = 0
    emergency_stops: int = 0
    emergency_brakes: int = 0
    collision_pairs: tuple[tuple[str, str], ...] = ()
    emergency_robots: tuple[str, ...] = ()


@dataclass
class _RobotCommand:
    """The sim's memory of what it last told one robot (so unchanged commands cost nothing)."""

    route: tuple[str, ...] = ()
    authority: tuple[str, float] | None = None
    station: str = ""  # the parkingArea it is parked at or heading for
    bay: str = ""  # the parkingArea it is in or last was in (off-road robots are on no lane)
    service_s: float = 0.0  # service time of its park command
    parked_since: float | None = None  # SUMO time it parked (learnt by the state read)


@dataclass
class _Counters:
    colliding: set[tuple[str, str]] = field(default_factory=set)
    emergency: set[str] = field(default_factory=set)
    braking_until: dict[str, float] = field(default_factory=dict)  # robot -> last braking time
    totals: dict[str, int] = field(
        default_factory=lambda: dict.fromkeys(
            ("collisions", "contacts", "teleports", "emergency_stops", "emergency_brakes"), 0
        )
    )


# SUMO reports emergency braking (harder than the robot's decel) only as a warning.
_BRAKING = re.compile(r"Vehicle '([^']+)' performs emergency braking .*time=([0-9]+(?:\.[0-9]+)?)")


@dataclass(frozen=True)
class LaneGeometry:
    """Each lane's start point and unit direction (its first shape segment), by lane index:
    where a lane position lies on the floor. Straight lanes between junctions are exact; a
    robot inside a junction (curved internal lanes) is placed by SUMO itself."""

    start: np.ndarray  # (lanes, 2) metres
    direction: np.ndarray  # (lanes, 2) unit vectors

    @classmethod
    def read(cls, lanes: Sequence[str]) -> LaneGeometry:
        start = np.zeros((len(lanes), 2))
        direction = np.tile([1.0, 0.0], (len(lanes), 1))
        for i, lane in enumerate(lanes):
            shape = api.lane.getShape(lane)
            if len(shape) >= 2:
                (x0, y0), (x1, y1) = shape[0], shape[1]
                length = float(np.hypot(x1 - x0, y1 - y0))
                start[i] = (x0, y0)
                if length > 0:
                    direction[i] = ((x1 - x0) / length, (y1 - y0) / length)
        return cls(start, direction)


def require_display() -> None:
    """sumo-gui needs a display: `InputError` (bad input, exit 2) when there is none."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError(
            "--gui",
            "gui",
            "no display here (DISPLAY is not set): sumo-gui needs one (a desktop, or "
            "xvfb-run); there, whsumo replay --gui RUN_DIR watches a finished SUMO run (its "
            "sumo/*.sumocfg alone only parks the robots)",
        )


def fit_picture(path: str | Path, size: tuple[int, int]) -> None:
    """Crop or pad (white, centred) sumo-gui's picture at `path` to exactly `size` pixels:
    its view is the window less its chrome, which varies by a few pixels with how the
    toolbars wrap. The floor's scale is kept."""
    with Image.open(path) as shot:
        picture = shot.convert("RGB")
    if picture.size == tuple(size):
        return
    canvas = Image.new("RGB", (size[0], size[1]), "white")
    dx, dy = (size[0] - picture.size[0]) // 2, (size[1] - picture.size[1]) // 2
    canvas.paste(picture, (dx, dy))
    with atomic_open(path, "wb") as handle:
        canvas.save(handle, format="PNG")


class SumoSim:
    """A libsumo session over the export in `export_dir` (a context manager).

    `seed`, `step_length_s` and `control_step_s` default to the exported scenario's; `extra_args`
    go to sumo as they are (e.g. ["--log", "sumo.log"]); sumo runs in the export folder, so
    relative paths in them name files there. Robots are numbered as in the export (robot i is
    vehicle `robot<i>`). With `trips`, `trips` keeps every robot's trips (see `TripLog`; it
    needs `--device.tripinfo.probability 1` among `extra_args`). `window` (width, height) is
    the size of sumo-gui's view in pixels (its window is made larger by GUI_CHROME).
    """

    def __init__(
        self,
        export_dir: str | Path,
        *,
        seed: int | None = None,
        step_length_s: float | None = None,
        control_step_s: float | None = None,
        extra_args: Sequence[str] = (),
        gui: bool = False,
        log_file: str | Path | None = None,
        trips: bool = False,
        window: tuple[int, int] | None = None,
    ) -> None:
        self.gui = gui
        self.window = window
        self.places = ExportPlaces(export_dir)
        self.seed = sumo_seed(self.places.seed if seed is None else int(seed))
        self.step_length_s = step_length_s or self.places.step_length_s
        self.control_step_s = control_step_s or self.places.control_step_s
        self.extra_args = tuple(extra_args)
        # SUMO's warnings: the export's sumo-messages.log, or elsewhere (a replay keeps the
        # run's own log as it was)
        self.log_file = Path(log_file).absolute() if log_file else self.places.directory / SUMO_LOG
        self.robot_ids: tuple[str, ...] = tuple(vehicle_id(i) for i in range(self.places.robots))
        self.lanes: tuple[str, ...] = ()
        self.lane_index: dict[str, int] = {}
        self.lane_geometry: LaneGeometry | None = None
        self._commands = [_RobotCommand() for _ in self.robot_ids]
        self._counters = _Counters()
        self._held: set[int] = set()
        self._open = False
        self.trips: TripLog | None = TripLog() if trips else None
        # When a list, every command is appended to it as (control step, name, args): the
        # benchmark replays them into a fresh SUMO to time SUMO alone on the same motion.
        self.recording = None  # anything with append((step, name, args)): a list, a CommandLog
        self._settled: set[int] = set()  # parked, not commanded since (see `state`)
        self._log: TextIO | None = None  # SUMO's message log, read as it grows
        self._last_states: RobotStates | None = None
        self._last_stop: np.ndarray | None = None
        self.control_steps = 0
        # the independent collision monitor, sampled after every SUMO step (set at start)
        self.monitor: CollisionMonitor | None = None

    # -- life cycle -------------------------------------------------------------------------

    def __enter__(self) -> SumoSim:
        self.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def command_line(self) -> list[str]:
        """The sumo command line this session starts libsumo with (in the export folder: files
        there are named relative to it, as SUMO's output headers then name them too)."""
        binary = sumo_binary("sumo-gui" if self.gui else "sumo")
        gui_args = ["--start", "--quit-on-end"] if self.gui else []
        if self.gui and self.window is not None:
            size = (self.window[0] + GUI_CHROME[0], self.window[1] + GUI_CHROME[1])
            gui_args += ["--window-size", f"{size[0]},{size[1]}"]
        return [
            str(binary),
            *gui_args,
            "-c",
            self.places.sumocfg.name,
            "--seed",
            str(self.seed),
            "--time-to-teleport",
            "-1",
            "--collision.check-junctions",
            "true",
            "--collision.action",
            "warn",
            "--step-length",
            f"{self.step_length_s:g}",
            "--no-step-log",
            "true",
            # SUMO's warnings go to a file in the export, not over the progress bar
            "--no-warnings",
            "true",
            "--error-log",
            self._relative(self.log_file),
            *self.extra_args,
        ]

    def start(self) -> None:
        """Start libsumo and step until the whole fleet is parked at its start stations."""
        global _active
        if _active is not None or api.isLoaded():
            raise SimError(
                "a SUMO session is already running in this process (libsumo is a "
                "singleton): close it first"
            )
        if self.gui:
            require_display()
        backend.select(self.gui)
        _active = self
        try:
            log = self.log_file
            log.unlink(missing_ok=True)
            # SUMO opens every file it reads or writes at start: relative to the export
            with contextlib.chdir(self.places.directory):
                if self.gui:  # traci prints "Could not connect ... Retrying" while sumo-gui loads
                    with contextlib.redirect_stdout(io.StringIO()):
                        api.start(self.command_line(), stdout=subprocess.DEVNULL)
                else:
                    api.start(self.command_line())
            self._open = True
            self._log = log.open(encoding="utf-8", errors="replace") if log.exists() else None
            self.lanes = tuple(sorted(api.lane.getIDList()))
            self.lane_index = {lane: i for i, lane in enumerate(self.lanes)}
            self.lane_geometry = LaneGeometry.read(self.lanes)
            self._wait_for_fleet()
            self.monitor = CollisionMonitor(
                self.robot_ids, self.places.robot_length, in_bay=self._bay_centre
            )
            self.monitor.sample(self.time)
        except BaseException:
            self.close()
            raise

    def _after_first_substep(self) -> None:
        """What a session does once SUMO has made the first substep of a control step (the
        two-way session gives robots turned on the spot their routes); nothing here."""

    def _bay_centre(self, robot: int) -> tuple[float, float]:
        """The centre of the bay a robot off the lane is in: the station it parked at, or the
        one it is leaving (as the state read places it)."""
        command = self._commands[robot]
        x, y = self.places.cell_centres[self.places.bay_of_station[command.station or command.bay]]
        return float(x), float(y)

    def _relative(self, path: Path) -> str:
        """`path` relative to the export folder when inside it, else absolute."""
        try:
            return str(path.absolute().relative_to(self.places.directory))
        except ValueError:
            return str(path.absolute())

    def _wait_for_fleet(self) -> None:
        for _ in range(_STARTUP_STEPS):
            api.simulationStep()
            present = set(api.vehicle.getIDList())
            if present.issuperset(self.robot_ids) and all(
                api.vehicle.isStoppedParking(v) for v in self.robot_ids
            ):
                break
        else:
            missing = [v for v in self.robot_ids if v not in set(api.vehicle.getIDList())]
            raise SimError(
                f"{len(missing)} robots (first {missing[:1]}) were not inserted and "
                f"parked within {_STARTUP_STEPS} SUMO steps"
            )
        for command, vid in zip(self._commands, self.robot_ids, strict=True):
            stop = api.vehicle.getStops(vid, 1)[0]
            command.station = command.bay = stop.stoppingPlaceID
            command.route = tuple(api.vehicle.getRoute(vid))
            command.parked_since = stop.arrival

    def close(self) -> None:
        """Close libsumo (idempotent; safe after a failed start)."""
        global _active
        try:
            if self._open and self.trips is not None:
                self.trips.finish(self.robot_ids)
            if self._open or (_active is self and api.isLoaded()):
                api.close()
            self._scan_log()
        finally:
            if self._log is not None:
                self._log.close()
                self._log = None
            self._open = False
            if _active is self:
                _active = None
                backend.select(False)

    @property
    def is_open(self) -> bool:
        return self._open

    @property
    def time(self) -> float:
        """SUMO's clock, in seconds."""
        return api.simulation.getTime()

    # -- stepping ---------------------------------------------------------------------------

    def step(
        self, control_step_s: float | None = None, between: Callable[[], None] | None = None
    ) -> StepEvents:
        """Advance SUMO by one control step (several substeps); release robots held for it;
        return the collisions, teleports and emergency stops that began during it. `between`,
        if given, is called after every substep but the last (a world that commands robots
        within the step)."""
        self._require_open()
        duration = control_step_s or self.control_step_s
        substeps = max(1, round(duration / self.step_length_s))
        collisions: list[tuple[str, str]] = []
        emergencies: list[str] = []
        teleports = contacts = 0
        counters = self._counters
        monitor = self.monitor
        assert monitor is not None, "the monitor is made when the session starts"
        for substep in range(substeps):
            api.simulationStep()
            if substep == 0:
                self._after_first_substep()
            # robots parked and not commanded since their last sample cannot have moved
            contacts += monitor.sample(api.simulation.getTime(), self._settled)
            now = set()
            for collision in api.simulation.getCollisions():
                pair = tuple(sorted((collision.collider, collision.victim)))
                now.add(pair)
                if pair not in counters.colliding:
                    collisions.append(pair)
            counters.colliding = now
            stopping = set(api.simulation.getEmergencyStoppingVehiclesIDList())
            emergencies.extend(sorted(stopping - counters.emergency))
            counters.emergency = stopping
            teleports += api.simulation.getStartingTeleportNumber()
            if between is not None and substep + 1 < substeps:
                between()
        commands.release_held(self)
        self.control_steps += 1
        braking = self._scan_log()
        totals = counters.totals
        totals["collisions"] += len(collisions)
        totals["contacts"] += contacts
        totals["teleports"] += teleports
        totals["emergency_stops"] += len(emergencies)
        return StepEvents(
            time=self.time,
            collisions=len(collisions),
            contacts=contacts,
            teleports=teleports,
            emergency_stops=len(emergencies),
            emergency_brakes=braking,
            collision_pairs=tuple(collisions),
            emergency_robots=tuple(emergencies),
        )

    def _scan_log(self) -> int:
        """New emergency braking events in SUMO's message log (one per robot per episode of
        consecutive braking steps); added to the totals."""
        if self._log is None:
            return 0
        found = 0
        last = self._counters.braking_until
        for vid, when in _BRAKING.findall(self._log.read()):
            when = float(when)
            if when - last.get(vid, -1e9) > self.step_length_s + 1e-6:
                found += 1
            last[vid] = when
        self._counters.totals["emergency_brakes"] += found
        return found

    @property
    def totals(self) -> dict[str, int]:
        """Events counted so far: SUMO's collisions, the monitor's contacts, teleports,
        emergency stops and brakes (the last complete once the session is closed: SUMO writes
        its log with a delay)."""
        return dict(self._counters.totals)

    def read_states(self) -> RobotStates:
        """Every robot's lane, position, speed, parked flag and cell (see `state`)."""
        self._require_open()
        return read_states(self)

    # -- commands (see `commands`) ----------------------------------------------------------

    def drive(
        self, robot: int, edges: Sequence[str], authority_lane: str, authority_pos: float
    ) -> None:
        """Give `robot` the route `edges` (from its current edge on) and a movement authority at
        (`authority_lane`, `authority_pos`) it may not pass; a parked robot leaves its bay.

        `SimError` when SUMO refuses the authority (behind the robot, or nearer than its braking
        distance: an authority cannot be taken back); the previous authority then stays."""
        self._require_open()
        self._settled.discard(robot)
        self._record("drive", robot, tuple(edges), authority_lane, authority_pos)
        commands.drive(self, robot, edges, authority_lane, authority_pos)

    def park_at(
        self, robot: int, station: str, edges: Sequence[str] | None = None, service_s: float = 0.0
    ) -> None:
        """Send `robot` into parkingArea `station` (on its route, or on `edges`) for a service
        of `service_s` (see `RobotStates.service_done`); it then waits there until `drive`."""
        self._require_open()
        self._settled.discard(robot)
        self._record("park_at", robot, station, None if edges is None else tuple(edges), service_s)
        commands.park_at(self, robot, station, edges, service_s)

    def hold(self, robot: int) -> None:
        """Keep `robot` where it is for the next control step (a motion delay)."""
        self._require_open()
        self._settled.discard(robot)
        self._record("hold", robot)
        commands.hold(self, robot)

    def front(self, robot: int) -> tuple[str, float]:
        """Where `robot`'s front is now: its lane ("" when off the lanes) and position on it."""
        vid = self.robot_ids[robot]
        lane = api.vehicle.getLaneID(vid)
        return lane, api.vehicle.getLanePosition(vid) if lane else 0.0

    def route(self, robot: int) -> tuple[str, ...]:
        """The edges `robot` still has to drive, its current edge first."""
        vid = self.robot_ids[robot]
        return tuple(api.vehicle.getRoute(vid)[api.vehicle.getRouteIndex(vid) :])

    def route_to(self, robot: int, station: str) -> list[str]:
        """SUMO's own fastest route from `robot`'s edge to parkingArea `station` (for the
        `--controller sumo` baseline); it loops round when the station lies behind the robot."""
        self._require_open()
        return commands.route_to(self, robot, station)

    def station_of(self, robot: int) -> str:
        """The parkingArea `robot` is parked at or heading for ("" when driving elsewhere)."""
        return self._commands[robot].station

    def _record(self, name: str, *args) -> None:
        if self.recording is not None:
            self.recording.append((self.control_steps, name, args))

    def replay(
        self,
        recording: Iterable[tuple[int, str, tuple]],
        steps: int,
        on_step: Callable[[int], None] | None = None,
        reads: bool = False,
    ) -> None:
        """Run `steps` control steps issuing `recording`'s commands (in step order) at the
        steps they were first given (commands SUMO refused then are refused again, silently);
        `on_step(step)` is called before each step's commands.

        With `reads`, the fleet is also read before the first step and after every step, as a
        run reads it: SUMO's getters are not always free of effects on what it does next (a
        10,080-robot run's commands replayed without the reads ended elsewhere, with them at
        every step where the run was), so a replay that must be the run reads like it."""
        self._require_open()
        commands_in = iter(recording)
        pending = next(commands_in, None)
        if reads:
            self.read_states()
        for step in range(steps):
            if on_step is not None:
                on_step(step)
            while pending is not None and pending[0] == step:
                _, name, args = pending
                pending = next(commands_in, None)
                try:
                    getattr(self, name)(*args)  # what the run called (its bookkeeping too)
                except SimError:
                    pass
            self.step()
            if reads:
                self.read_states()

    # -- watching (sumo-gui only) ---------------------------------------------------------

    def screenshot(self, path: str | Path) -> None:
        """sumo-gui saves its view as a picture (PNG) after the next step."""
        if self.gui:
            api.gui.screenshot(GUI_VIEW, str(Path(path).absolute()))

    def _require_open(self) -> None:
        if not self._open:
            raise SimError("the SUMO session is not running (use `with SumoSim(...)`)")
