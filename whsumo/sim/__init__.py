"""Layer 4, the libsumo adapter: the only code that imports libsumo.

`SumoSim(export_dir)` runs an exported scenario in-process, one control step at a time
(`step` -> `StepEvents`); `read_states` -> `RobotStates` reads the whole fleet; `drive`,
`park_at` and `hold` command robots through SUMO stops used as movement authorities;
`junction_conflicts` reads from the net which junction connections are foes, `lane_shapes`
its lanes' lengths and shapes; `CommandLog`
keeps every command a run gave, for `SumoSim.replay`; `TwoWaySim` runs a two-way floor's
export (its passage network).
"""

from __future__ import annotations

from whsumo.errors import SimError
from whsumo.sim.command_log import COMMANDS_FILE, CommandLog, read_commands
from whsumo.sim.junctions import Connection, JunctionConflicts, junction_conflicts
from whsumo.sim.lanes import lane_shapes
from whsumo.sim.places import ExportPlaces
from whsumo.sim.session import StepEvents, SumoSim, fit_picture, require_display
from whsumo.sim.state import RobotStates
from whsumo.sim.twoway import TwoWaySim, TwoWayStates

__all__ = [
    "COMMANDS_FILE",
    "CommandLog",
    "Connection",
    "ExportPlaces",
    "JunctionConflicts",
    "RobotStates",
    "SimError",
    "StepEvents",
    "SumoSim",
    "TwoWaySim",
    "TwoWayStates",
    "fit_picture",
    "junction_conflicts",
    "lane_shapes",
    "read_commands",
    "require_display",
]
