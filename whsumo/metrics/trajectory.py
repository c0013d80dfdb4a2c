"""The run's trajectory file, `trajectory.npz`: every robot's place, heading, life-cycle state and
flags at every control step, the per-sector heat, the task counters, the tasks and the floor.

`TrajectoryRecorder(layout, robots)` collects one frame per `add(...)` (frame 0 is the start,
before the first control step) and `save(path, tasks=...)` writes the file with
`numpy.savez_compressed`: plain arrays only, so `np.load(path)` reads it without pickle and
pandas takes any array through numpy. Positions are uint16 multiples of `xy_unit_m` (0.01 m up
to a 655 m floor), headings uint8 in 256ths of a turn, heat uint8 in 255ths of
`heat_full_scale`; docs/trajectory.md describes every key. `load_trajectory(path)` reads a file
back into a plain dict, checking the format number and the shapes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.atomic import atomic_open
from whsumo.layout.floor import Layout

FORMAT = 1
TRAJECTORY_FILE = "trajectory.npz"
STATE_NAMES = ("idle", "to_pickup", "picking", "to_working", "dropping", "returning")
STATION_KINDS = ("robot", "task", "working")
FLAG_HELD, FLAG_DELAYED, FLAG_OFFLINE = 1, 2, 4
COUNTERS = ("tasks_waiting", "tasks_in_progress", "tasks_finished", "delayed", "offline")
TASK_KEYS = (
    "task_pickup",
    "task_working",
    "task_published",
    "task_assigned",
    "task_picked",
    "task_finished",
)
HEAT_FULL_SCALE = 1.0  # heat is robots / capacity (one robot per cell): 1.0 is a full sector
PER_ROBOT = ("x_cm", "y_cm", "heading", "state", "flags", "task")
UINT16_MAX = 65535


def xy_unit_for(floor_m: tuple[float, float]) -> float:
    """The position resolution (m) of a floor: 0.01 m while the floor fits in 65535 of them,
    otherwise the next whole number of centimetres that fits."""
    largest = max(floor_m)
    return max(1, math.ceil(largest / (0.01 * UINT16_MAX) - 1e-9)) * 0.01


def floor_arrays(layout: Layout) -> dict[str, np.ndarray]:
    """The floor as plain arrays: cells, moves, sectors and stations (keys of the file)."""
    moves = np.array(sorted(layout.graph.edges), dtype=np.int32).reshape(-1, 2)
    stations = layout.stations
    return {
        "cell_m": np.float64(layout.cell_m),
        "floor_m": np.array(layout.floor_m, dtype=np.float64),
        "cell_xy": np.stack([layout.x, layout.y], axis=1).astype(np.int16),
        "cell_kind": np.asarray(layout.kind, dtype=np.uint8),
        "cell_sector": np.asarray(layout.sector_of, dtype=np.int32),
        "moves": moves,
        "station_cell": np.array([s.cell for s in stations], dtype=np.int32),
        "station_kind": np.array([STATION_KINDS.index(s.kind) for s in stations], dtype=np.uint8),
        "station_name": np.array([s.name for s in stations], dtype=np.str_),
        "sector_capacity": np.array([s.capacity for s in layout.sectors], dtype=np.int32),
    }


class TrajectoryRecorder:
    """Collects one frame per control step and writes `trajectory.npz` (see module doc).

    Frames are packed to the file's integer types as they come, so a 1008-robot, 3000-step run
    holds ~35 MB in memory, not the ~100 MB of float arrays.
    """

    def __init__(
        self,
        layout: Layout,
        robots: int,
        *,
        name: str = "",
        robot_m: tuple[float, float] | None = None,
    ) -> None:
        self.layout = layout
        self.robots = int(robots)
        self.name = name or layout.name
        # The body (length, width) in metres, for a viewer drawing robots to scale; without one,
        # the export's default body of 0.8 x 0.6 cells.
        self.robot_m = robot_m or (0.8 * layout.cell_m, 0.6 * layout.cell_m)
        self.n_sectors = len(layout.sectors)
        self.xy_unit_m = xy_unit_for(layout.floor_m)
        self._steps: list[int] = []
        self._frames: dict[str, list[np.ndarray]] = {k: [] for k in PER_ROBOT}
        self._heat: list[np.ndarray] = []
        self._counters: dict[str, list[int]] = {k: [] for k in COUNTERS}

    def __len__(self) -> int:
        return len(self._steps)

    def add(
        self,
        step: int,
        x_m: np.ndarray,
        y_m: np.ndarray,
        heading_rad: np.ndarray,
        state: np.ndarray,
        flags: np.ndarray,
        task: np.ndarray,
        sector_heat: np.ndarray,
        counters: Mapping[str, int],
    ) -> None:
        """The world after control step `step` (step 0: the start). Arrays have one entry per
        robot (`sector_heat` one per sector); `counters` has every name of COUNTERS."""
        if self._steps and step <= self._steps[-1]:
            raise ValueError(f"step {step} after step {self._steps[-1]}: steps must increase")
        n = self.robots
        arrays = {
            "x_m": x_m,
            "y_m": y_m,
            "heading_rad": heading_rad,
            "state": state,
            "flags": flags,
            "task": task,
        }
        for key, value in arrays.items():
            if np.shape(value) != (n,):
                raise ValueError(f"{key} has shape {np.shape(value)}, expected ({n},)")
        if np.shape(sector_heat) != (self.n_sectors,):
            raise ValueError(
                f"sector_heat has shape {np.shape(sector_heat)}, expected ({self.n_sectors},)"
            )
        missing = [k for k in COUNTERS if k not in counters]
        if missing:
            raise ValueError(f"counters lack {', '.join(missing)}")
        unit = self.xy_unit_m
        self._steps.append(int(step))
        self._frames["x_cm"].append(_quantise(x_m, unit))
        self._frames["y_cm"].append(_quantise(y_m, unit))
        turns = np.asarray(heading_rad, dtype=np.float64) / (2 * math.pi)
        self._frames["heading"].append(
            (np.round(turns * 256).astype(np.int64) % 256).astype(np.uint8)
        )
        self._frames["state"].append(np.asarray(state).astype(np.uint8))
        self._frames["flags"].append(np.asarray(flags).astype(np.uint8))
        self._frames["task"].append(np.asarray(task).astype(np.int32))
        heat = np.asarray(sector_heat, dtype=np.float64) / HEAT_FULL_SCALE
        self._heat.append(np.round(np.clip(heat, 0.0, 1.0) * 255).astype(np.uint8))
        for key in COUNTERS:
            self._counters[key].append(int(counters[key]))

    def arrays(
        self, tasks: Sequence[Any] | Mapping[str, Sequence[int]] = ()
    ) -> dict[str, np.ndarray]:
        """Everything the file holds, as the arrays `save` writes."""
        t = len(self._steps)
        n = self.robots
        out: dict[str, np.ndarray] = {
            "format": np.int32(FORMAT),
            "name": np.str_(self.name),
            "steps": np.array(self._steps, dtype=np.int32),
            "xy_unit_m": np.float64(self.xy_unit_m),
            "state_names": np.array(STATE_NAMES, dtype=np.str_),
            "station_kinds": np.array(STATION_KINDS, dtype=np.str_),
            "heat_full_scale": np.float64(HEAT_FULL_SCALE),
            "robot_m": np.array(self.robot_m, dtype=np.float64),
        }
        dtypes = {
            "x_cm": np.uint16,
            "y_cm": np.uint16,
            "heading": np.uint8,
            "state": np.uint8,
            "flags": np.uint8,
            "task": np.int32,
        }
        for key, frames in self._frames.items():
            out[key] = (np.stack(frames) if frames else np.zeros((0, n))).astype(dtypes[key])
        out["sector_heat"] = (
            np.stack(self._heat) if self._heat else np.zeros((0, self.n_sectors))
        ).astype(np.uint8)
        for key, values in self._counters.items():
            out[key] = np.array(values, dtype=np.int32).reshape(t)
        out.update(floor_arrays(self.layout))
        out.update(task_arrays(tasks))
        return out

    def save(
        self, path: str | Path, tasks: Sequence[Any] | Mapping[str, Sequence[int]] = ()
    ) -> Path:
        """Write the file (atomically: a temporary name, then a rename). `tasks` is the run's
        task list (objects with id, pickup, working, published, assigned, picked, finished;
        None where unknown or not happened) or a mapping of the TASK_KEYS arrays."""
        path = Path(path)
        arrays = self.arrays(tasks)
        with atomic_open(path, "wb") as handle:
            np.savez_compressed(handle, **arrays)
        return path


def task_arrays(tasks: Sequence[Any] | Mapping[str, Sequence[int]]) -> dict[str, np.ndarray]:
    """The TASK_KEYS arrays of a task list (ordered by task id) or of such a mapping."""
    if isinstance(tasks, Mapping):
        out = {k: np.asarray(tasks[k], dtype=np.int32) for k in TASK_KEYS}
        if len({len(v) for v in out.values()}) > 1:
            raise ValueError("task arrays differ in length")
        return out
    ordered = sorted(tasks, key=lambda t: t.id)
    fields = {
        "task_pickup": "pickup",
        "task_working": "working",
        "task_published": "published",
        "task_assigned": "assigned",
        "task_picked": "picked",
        "task_finished": "finished",
    }
    return {
        key: np.array(
            [-1 if getattr(t, attr) is None else int(getattr(t, attr)) for t in ordered],
            dtype=np.int32,
        )
        for key, attr in fields.items()
    }


def load_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Read a trajectory file into a dict of arrays (scalars as numpy scalars)."""
    path = Path(path)
    with np.load(path, allow_pickle=False) as data:
        out = {key: data[key] for key in data.files}
    version = int(out.get("format", -1))
    if version != FORMAT:
        raise ValueError(f"{path}: trajectory format {version}, this whsumo reads {FORMAT}")
    t = len(out["steps"])
    n = out["x_cm"].shape[1] if out["x_cm"].ndim == 2 else 0
    for key in PER_ROBOT:
        if out[key].shape != (t, n):
            raise ValueError(f"{path}: {key} has shape {out[key].shape}, expected {(t, n)}")
    for key in ("format", "cell_m", "xy_unit_m", "heat_full_scale", "name"):
        out[key] = out[key][()]
    return out


def positions_m(trajectory: Mapping[str, np.ndarray], frame: int) -> np.ndarray:
    """(N, 2) robot centres in metres at `frame` (an index into `steps`)."""
    unit = float(trajectory["xy_unit_m"])
    return np.stack([trajectory["x_cm"][frame], trajectory["y_cm"][frame]], axis=1) * unit


def _quantise(value_m: np.ndarray, unit: float) -> np.ndarray:
    scaled = np.round(np.asarray(value_m, dtype=np.float64) / unit)
    return np.clip(scaled, 0, UINT16_MAX).astype(np.uint16)
