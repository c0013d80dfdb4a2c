"""`write_viewer(run_dir)`: the run's `view.html`, one self-contained page that animates
`trajectory.npz` on the floor drawn to scale (no server, no network: it opens from disk).

The page is the template, style and script of `viewer_assets/` with the run's arrays inlined as
one blob: an 8-byte prefix (uint32 header length, little-endian, then padding), a JSON header
naming every array's dtype, shape and byte offset, and the arrays, each 8-byte aligned, the
whole deflate-compressed (zlib format, which the browser's DecompressionStream("deflate")
reads) and base64-encoded. Per-robot series are stored robot-major (each robot's frames
contiguous) and positions as differences between frames, so a parked or cruising robot is a
run of equal bytes: that is what makes deflate shrink a 1008-robot, 3000-step run to a few MB.

Every name on the page (scenario, stations, states) reaches it as data the script sets as text,
never as HTML. A trajectory larger than a browser tab can hold (`MAX_ROBOT_FRAMES`) is refused
before it is inflated; the blob is compressed array by array, so writing the page holds little
more than the trajectory itself.
"""

from __future__ import annotations

import base64
import html
import json
import re
import zlib
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.atomic import write_atomic
from whsumo.errors import InputError
from whsumo.metrics.trajectory import COUNTERS, TASK_KEYS, TRAJECTORY_FILE, load_trajectory

VIEW_FILE = "view.html"
ASSETS = "viewer_assets"
# What one page plays at most: robots x frames. At 11 bytes each in the browser (positions,
# heading, state, flags, task) 40 million take ~440 MB of a tab's memory: the paper's 1008
# robots over 40 000 steps, or 10 080 robots over 4 000.
MAX_ROBOT_FRAMES = 40_000_000
# What the file may declare in all before the check above can even be made.
MAX_FILE_BYTES = 1 << 30


def write_viewer(
    run_dir: str | Path,
    out: str | Path | None = None,
    trajectory: dict[str, Any] | None = None,
) -> Path:
    """Write `run_dir/view.html` (or `out`) from `run_dir/trajectory.npz` (or the already
    read `trajectory`); the title comes from `summary.json` when the folder has one. Returns
    the page's path."""
    run_dir = Path(run_dir)
    if trajectory is None:
        trajectory = read_for_viewer(run_dir / TRAJECTORY_FILE)
    summary = _read_json(run_dir / "summary.json")
    page = render_page(
        trajectory,
        title=_title(trajectory, summary, run_dir),
        robot_m=_robot_m(trajectory, summary),
    )
    return write_atomic(Path(out) if out is not None else run_dir / VIEW_FILE, page)


def read_for_viewer(source: Path) -> dict[str, Any]:
    """The trajectory at `source`, refused (InputError) when a page could not play it."""
    if not source.is_file():
        raise FileNotFoundError(f"{source}: no trajectory file in this run folder")
    trajectory = load_trajectory(source, max_bytes=MAX_FILE_BYTES)
    frames, robots = trajectory["x_cm"].shape
    if frames * robots > MAX_ROBOT_FRAMES:
        raise InputError(
            str(source),
            "x_cm",
            f"{robots} robots x {frames} frames is more than a page plays "
            f"({MAX_ROBOT_FRAMES:,} robot-frames); record fewer steps or robots",
        )
    return trajectory


def render_page(
    trajectory: dict[str, Any], title: str, robot_m: tuple[float, float] | None = None
) -> str:
    """The whole HTML page of a loaded trajectory (see `load_trajectory`)."""
    compressor = zlib.compressobj(6)
    packed = [compressor.compress(part) for part in blob_parts(trajectory, robot_m)]
    packed.append(compressor.flush())
    blob = base64.b64encode(b"".join(packed)).decode("ascii")
    script = _asset("viewer.js")
    if "</script" in script.lower():
        raise ValueError("viewer.js must not contain a closing script tag")
    parts = {
        "TITLE": html.escape(title),
        "CSS": _asset("viewer.css"),
        "DATA": blob,
        "JS": script,
    }
    # One pass over the template: a title that says "{{JS}}" stays text.
    return re.sub(r"\{\{([A-Z]+)\}\}", lambda m: parts[m.group(1)], _asset("view.html"))


def pack(trajectory: dict[str, Any], robot_m: tuple[float, float] | None = None) -> bytes:
    """The uncompressed blob the page decodes (layout in the module docstring)."""
    return b"".join(blob_parts(trajectory, robot_m))


def blob_parts(
    trajectory: dict[str, Any], robot_m: tuple[float, float] | None = None
) -> Iterator[bytes | memoryview]:
    """The blob in pieces (prefix and header, then each array and its padding), made one
    array at a time so only one robot-major copy exists at once."""
    t, n = trajectory["x_cm"].shape
    if t == 0:
        raise ValueError("the trajectory has no frames")
    cell_m = float(trajectory["cell_m"])
    step_s = trajectory.get("control_step_s")
    if robot_m is None:
        robot_m = tuple(trajectory.get("robot_m", (0.8 * cell_m, 0.6 * cell_m)))

    def robot_major(key: str, dtype) -> Callable[[], np.ndarray]:
        return lambda: np.ascontiguousarray(trajectory[key].T.astype(dtype, copy=False))

    def plain(key: str, dtype) -> Callable[[], np.ndarray]:
        return lambda: np.ascontiguousarray(trajectory[key].astype(dtype, copy=False))

    # name -> (dtype, shape, made on demand, difference-coded)
    arrays: dict[str, tuple[str, tuple[int, ...], Callable[[], np.ndarray], bool]] = {
        "steps": ("int32", (t,), plain("steps", np.int32), False),
        "x": ("uint16", (n, t), lambda: _delta(trajectory["x_cm"]), True),
        "y": ("uint16", (n, t), lambda: _delta(trajectory["y_cm"]), True),
        "heading": ("uint8", (n, t), robot_major("heading", np.uint8), False),
        "state": ("uint8", (n, t), robot_major("state", np.uint8), False),
        "flags": ("uint8", (n, t), robot_major("flags", np.uint8), False),
        "task": ("int32", (n, t), robot_major("task", np.int32), False),
        "sector_heat": (
            "uint8",
            trajectory["sector_heat"].shape,
            plain("sector_heat", np.uint8),
            False,
        ),
        "counters": (
            "int32",
            (len(COUNTERS), t),
            lambda: np.stack([trajectory[k] for k in COUNTERS]).astype(np.int32),
            False,
        ),
    }
    floor = {
        "cell_xy": "int16",
        "cell_kind": "uint8",
        "cell_sector": "int32",
        "moves": "int32",
        "station_cell": "int32",
        "station_kind": "uint8",
        **dict.fromkeys(TASK_KEYS, "int32"),
    }
    for key, dtype in floor.items():
        arrays[key] = (dtype, trajectory[key].shape, plain(key, np.dtype(dtype)), False)
    meta = {
        "frames": int(t),
        "robots": int(n),
        "xy_unit_m": float(trajectory["xy_unit_m"]),
        "cell_m": cell_m,
        "floor_m": [float(v) for v in trajectory["floor_m"]],
        "cells": int(len(trajectory["cell_kind"])),
        "sectors": int(trajectory["sector_heat"].shape[1]),
        "stations": int(len(trajectory["station_cell"])),
        "moves": int(len(trajectory["moves"])),
        "station_names": [str(s) for s in trajectory["station_name"]],
        "state_names": [str(s) for s in trajectory["state_names"]],
        "counters": list(COUNTERS),
        "heat_full_scale": float(trajectory["heat_full_scale"]),
        "robot_m": [float(v) for v in robot_m],
        "control_step_s": None if step_s is None else float(step_s),
        "start_frame": start_frame(trajectory),
    }
    specs: dict[str, dict[str, Any]] = {}
    offset = 8
    for name, (dtype, shape, _, delta) in arrays.items():
        specs[name] = {"dtype": dtype, "shape": list(shape), "offset": offset, "delta": delta}
        offset += np.dtype(dtype).itemsize * int(np.prod(shape))
        offset = _align(offset)
    # Offsets count from the blob's start, so they move by the header's length: reserve room
    # for a header with every offset at its widest, then shift the offsets past that room.
    widest = {k: {**v, "offset": 10**12} for k, v in specs.items()}
    room = _align(len(json.dumps({"meta": meta, "arrays": widest}).encode()))
    for spec in specs.values():
        spec["offset"] += room
    header = json.dumps({"meta": meta, "arrays": specs}).encode()
    yield len(header).to_bytes(4, "little") + bytes(4) + header.ljust(room, b"\0")
    written = 8 + room
    for _, _, make, _ in arrays.values():
        # C-contiguous: its bytes without a copy. numpy's stubs declare ndarray's buffer
        # protocol for Python >= 3.12 only (the package supports 3.11).
        data = memoryview(make()).cast("B")  # type: ignore[arg-type]
        yield data
        written += len(data)
        padding = _align(written) - written
        if padding:
            yield bytes(padding)
            written += padding


def start_frame(trajectory: dict[str, Any]) -> int:
    """The frame the page opens on: the first at which at least half as many robots move as
    at the busiest frame (step 0 is the fleet parked, where nothing moves); 0 if none moves."""
    x, y = trajectory["x_cm"], trajectory["y_cm"]
    if len(x) < 2:
        return 0
    moving = ((x[1:] != x[:-1]) | (y[1:] != y[:-1])).sum(axis=1)
    peak = int(moving.max())
    if peak == 0:
        return 0
    return int(np.argmax(moving >= max(1, peak / 2))) + 1


def _delta(series: np.ndarray) -> np.ndarray:
    """(T, N) uint16 -> (N, T) robot-major differences between frames, mod 2**16 (the page adds
    them back up in a Uint16Array, which wraps the same way)."""
    robot_major = np.ascontiguousarray(series.T.astype(np.uint16))
    out = robot_major.copy()
    out[:, 1:] = robot_major[:, 1:] - robot_major[:, :-1]  # uint16 arithmetic wraps
    return out


def _align(value: int, to: int = 8) -> int:
    return -(-value // to) * to


def _asset(name: str) -> str:
    return resources.files("whsumo.metrics").joinpath(ASSETS, name).read_text(encoding="utf-8")


def _title(trajectory: dict[str, Any], summary: dict[str, Any], run_dir: Path) -> str:
    name = summary.get("config", {}).get("name") or str(trajectory.get("name") or run_dir.name)
    if summary:
        bits = [
            f"on {summary['engine']}" if summary.get("engine") else "",
            f"seed {summary['seed']}" if summary.get("seed") is not None else "",
        ]
        return f"whsumo run: {name} {', '.join(b for b in bits if b)}".rstrip()
    return f"whsumo run: {name}"


def _robot_m(trajectory: dict[str, Any], summary: dict[str, Any]) -> tuple[float, float] | None:
    robot = summary.get("config", {}).get("robot", {})
    if "length_m" in robot and "width_m" in robot:
        return float(robot["length_m"]), float(robot["width_m"])
    if "robot_m" in trajectory:
        return float(trajectory["robot_m"][0]), float(trajectory["robot_m"][1])
    return None


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
