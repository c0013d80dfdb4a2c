"""The run's trajectory file, `trajectory.npz`: every robot's place, heading, life-cycle state and
flags at every control step, the per-sector heat, the task counters, the tasks and the floor.

`TrajectoryRecorder(layout, robots)` collects one frame per `add(...)` (frame 0 is the start,
before the first control step) and `save(path, tasks=...)` writes the file with
`numpy.savez_compressed`: plain arrays only, so `np.load(path)` reads it without pickle and
pandas takes any array through numpy. Positions are uint16 multiples of `xy_unit_m` (0.01 m up
to a 655 m floor), headings uint8 in 256ths of a turn, heat uint8 in 255ths of
`heat_full_scale`; docs/trajectory.md describes every key. `load_trajectory(path)` reads a file
back into a plain dict. It trusts nothing in the file: before it inflates an array it reads the
array's declared dtype and shape from its header and refuses a file whose arrays disagree with
their zip entries or together exceed `max_bytes` (a 1 MB file can declare gigabytes of zeros);
after loading it checks every shape and every index against the others, so a reader (the viewer)
never indexes out of range. A bad file is an `InputError` naming the file, the key and why.
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.atomic import atomic_open
from whsumo.errors import InputError
from whsumo.layout.floor import Layout

# 2: the counter `offline` became `disconnected` and the file gained `control_step_s`. Format 1
# files are still read (the counter renamed, the control step unknown).
FORMAT = 2
READS = (1, 2)
TRAJECTORY_FILE = "trajectory.npz"
STATE_NAMES = (
    "idle",
    "to_pickup",
    "picking",
    "to_working",
    "dropping",
    "returning",
    "errand",
    "dwelling",
    "waiting",
    "clearing",
)
STATION_KINDS = ("robot", "task", "working")
FLAG_HELD, FLAG_DELAYED, FLAG_DISCONNECTED = 1, 2, 4
COUNTERS = ("tasks_waiting", "tasks_in_progress", "tasks_finished", "delayed", "disconnected")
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
# What `load_trajectory` inflates at most by default: ~100x a 1008-robot, 3000-step run.
MAX_BYTES = 4 * 2**30


def xy_unit_for(floor_m: tuple[float, float]) -> float:
    """The position resolution (m) of a floor: 0.01 m while the floor fits in 65535 of them,
    otherwise the next whole number of centimetres that fits."""
    largest = max(floor_m)
    return max(1, math.ceil(largest / (0.01 * UINT16_MAX) - 1e-9)) * 0.01


# What `save` writes, by key: arrays and numpy scalars (np.savez stores both as arrays).
Arrays = dict[str, np.ndarray | np.generic]
# What `load_trajectory` gives, by key: arrays, numpy scalars for SCALARS, and None for the
# control_step_s a format-1 file lacks.
Loaded = dict[str, Any]


def floor_arrays(layout: Layout) -> Arrays:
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
        control_step_s: float = 1.0,
    ) -> None:
        self.layout = layout
        self.control_step_s = float(control_step_s)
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

    def arrays(self, tasks: Sequence[Any] | Mapping[str, Sequence[int]] = ()) -> Arrays:
        """Everything the file holds, as the arrays `save` writes."""
        t = len(self._steps)
        n = self.robots
        out: Arrays = {
            "format": np.int32(FORMAT),
            "name": np.str_(self.name),
            "steps": np.array(self._steps, dtype=np.int32),
            "xy_unit_m": np.float64(self.xy_unit_m),
            "state_names": np.array(STATE_NAMES, dtype=np.str_),
            "station_kinds": np.array(STATION_KINDS, dtype=np.str_),
            "heat_full_scale": np.float64(HEAT_FULL_SCALE),
            "robot_m": np.array(self.robot_m, dtype=np.float64),
            "control_step_s": np.float64(self.control_step_s),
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
            # numpy's stub checks a ** mapping against allow_pickle (a bool) too
            np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]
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


def load_trajectory(path: str | Path, max_bytes: int | None = MAX_BYTES) -> Loaded:
    """Read a trajectory file into a dict of arrays (scalars as numpy scalars), refusing with an
    `InputError` a file that is damaged, inconsistent or declares more than `max_bytes` of
    arrays (None: no bound). `control_step_s` is None in a format-1 file."""
    path = Path(path)
    declared = _declared_arrays(path)
    total = sum(nbytes for _, _, nbytes in declared.values())
    if max_bytes is not None and total > max_bytes:
        key = max(declared, key=lambda k: declared[k][2])
        shape, dtype, _ = declared[key]
        raise InputError(
            str(path),
            key,
            f"the arrays would take {total / 2**20:,.0f} MB in memory ({key} alone is "
            f"{dtype} {shape}), more than the {max_bytes / 2**20:,.0f} MB this reads",
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(str(path), "", f"cannot be read: {exc}") from None
    _check_arrays(path, out)
    return out


def _declared_arrays(path: Path) -> dict[str, tuple[tuple[int, ...], str, int]]:
    """key -> (shape, dtype, bytes) as each array's .npy header declares it, read without
    inflating the arrays; an entry whose size disagrees with its header is refused."""
    out: dict[str, tuple[tuple[int, ...], str, int]] = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                key = info.filename.removesuffix(".npy")
                if not info.filename.endswith(".npy"):
                    raise InputError(str(path), info.filename, "is not an array (.npy)")
                with archive.open(info) as member:
                    version = np.lib.format.read_magic(member)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
                    elif version == (2, 0):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
                    else:
                        raise ValueError(f"array format {version} is not numpy's 1.0 or 2.0")
                    header = member.tell()
                if dtype.hasobject:
                    raise InputError(str(path), key, "holds Python objects, not plain arrays")
                nbytes = math.prod(shape) * dtype.itemsize
                if header + nbytes != info.file_size:
                    raise InputError(
                        str(path),
                        key,
                        f"declares {dtype} {shape} ({nbytes:,} bytes) but its entry holds "
                        f"{info.file_size - header:,}: a damaged or forged file",
                    )
                out[key] = (tuple(shape), dtype.name, nbytes)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(str(path), "", f"cannot be read: {exc}") from None
    return out


FLOOR_KEYS = ("cell_m", "floor_m", "cell_xy", "cell_kind", "cell_sector", "moves")
STATION_KEYS = ("station_cell", "station_kind", "station_name")
SCALARS = ("format", "cell_m", "xy_unit_m", "heat_full_scale", "name")


def _check_arrays(path: Path, out: Loaded) -> None:
    """Shapes, dtypes and index ranges of a loaded file, in place: scalars unwrapped, a format-1
    file brought to format 2. Raises InputError naming the first key that is wrong."""
    check = _Checker(path, out)
    check.version()
    missing = [k for k in REQUIRED if k not in out]
    if missing:
        raise check.bad(missing[0], f"is missing ({len(missing)} keys missing in all)")
    check.scalars()
    check.shapes()
    for key in SCALARS:
        out[key] = out[key][()]
    if out["control_step_s"] is not None:
        out["control_step_s"] = out["control_step_s"][()]


REQUIRED = (
    "steps",
    "xy_unit_m",
    "state_names",
    "heat_full_scale",
    "name",
    "sector_heat",
    "sector_capacity",
    *PER_ROBOT,
    *COUNTERS,
    *FLOOR_KEYS,
    *STATION_KEYS,
    *TASK_KEYS,
)
_KIND_NAMES = {"iu": "integers", "f": "floats", "U": "text"}


class _Checker:
    """The checks of `_check_arrays` over one loaded file."""

    def __init__(self, path: Path, out: Loaded) -> None:
        self.path = path
        self.out = out

    def bad(self, key: str, reason: str) -> InputError:
        return InputError(str(self.path), key, reason)

    def version(self) -> None:
        out = self.out
        if "format" not in out or out["format"].shape != () or out["format"].dtype.kind not in "iu":
            raise self.bad("format", "is missing: not a whsumo trajectory file")
        version = int(out["format"])
        if version not in READS:
            raise self.bad("format", f"trajectory format {version}, this whsumo reads {FORMAT}")
        if version == 1:
            if "offline" in out:
                out["disconnected"] = out.pop("offline")
            out.setdefault("control_step_s", None)

    def shaped(self, key: str, shape: tuple[int | None, ...], kinds: str = "iu") -> tuple:
        """The array's shape, after checking it against `shape` (None: any) and its dtype."""
        value = self.out[key]
        fits = len(value.shape) == len(shape) and all(
            want is None or got == want for got, want in zip(value.shape, shape, strict=True)
        )
        if not fits:
            wanted = "(" + ", ".join("any" if d is None else str(d) for d in shape) + ")"
            raise self.bad(key, f"has shape {value.shape}, expected {wanted}")
        if value.dtype.kind not in kinds:
            raise self.bad(key, f"has dtype {value.dtype}, expected {_KIND_NAMES[kinds]}")
        return value.shape

    def within(self, key: str, low: int, high: int) -> None:
        value = self.out[key]
        if value.size and (value.min() < low or value.max() >= high):
            raise self.bad(key, f"has values outside {low}..{high - 1}")

    def scalars(self) -> None:
        keys = ["xy_unit_m", "heat_full_scale", "cell_m"]
        if self.out["control_step_s"] is not None:
            keys.append("control_step_s")
        for key in keys:
            self.shaped(key, (), "f")
            if not float(self.out[key]) > 0:
                raise self.bad(key, f"must be positive, got {self.out[key]}")
        self.shaped("name", (), "U")
        if "robot_m" in self.out:
            self.shaped("robot_m", (2,), "f")

    def shapes(self) -> None:
        (t,) = self.shaped("steps", (None,))
        t, n = self.shaped("x_cm", (t, None))
        for key in PER_ROBOT:
            self.shaped(key, (t, n))
        for key in COUNTERS:
            self.shaped(key, (t,))
        (states,) = self.shaped("state_names", (None,), "U")
        if states > len(STATE_NAMES):
            raise self.bad("state_names", f"has {states} names, whsumo knows {len(STATE_NAMES)}")
        self.within("state", 0, states)
        self.within("heading", 0, 256)
        self.within("x_cm", 0, UINT16_MAX + 1)
        self.within("y_cm", 0, UINT16_MAX + 1)
        (c,) = self.shaped("cell_kind", (None,))
        self.within("cell_kind", 0, 3)
        self.shaped("floor_m", (2,), "f")
        self.shaped("cell_xy", (c, 2))
        self.shaped("cell_sector", (c,))
        (s,) = self.shaped("sector_capacity", (None,))
        self.shaped("sector_heat", (t, s))
        self.within("cell_sector", -1, s)
        self.shaped("moves", (None, 2))
        self.within("moves", 0, c)
        (p,) = self.shaped("station_cell", (None,))
        self.shaped("station_kind", (p,))
        self.shaped("station_name", (p,), "U")
        self.within("station_cell", 0, c)
        self.within("station_kind", 0, len(STATION_KINDS))
        (k,) = self.shaped("task_pickup", (None,))
        for key in TASK_KEYS:
            self.shaped(key, (k,))
        self.within("task", -1, k)
        self.within("task_pickup", -1, p)
        self.within("task_working", -1, p)


def positions_m(trajectory: Mapping[str, np.ndarray], frame: int) -> np.ndarray:
    """(N, 2) robot centres in metres at `frame` (an index into `steps`)."""
    unit = float(trajectory["xy_unit_m"])
    return np.stack([trajectory["x_cm"][frame], trajectory["y_cm"][frame]], axis=1) * unit


def _quantise(value_m: np.ndarray, unit: float) -> np.ndarray:
    scaled = np.round(np.asarray(value_m, dtype=np.float64) / unit)
    return np.clip(scaled, 0, UINT16_MAX).astype(np.uint16)
