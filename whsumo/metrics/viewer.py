"""`write_viewer(run_dir)`: the run's `view.html`, one self-contained page that animates
`trajectory.npz` on the floor drawn to scale (no server, no network: it opens from disk).

The page is the template, style and script of `viewer_assets/` with the run's arrays inlined as
one blob: an 8-byte prefix (uint32 header length, little-endian, then padding), a JSON header
naming every array's dtype, shape and byte offset, and the arrays, each 8-byte aligned, the
whole deflate-compressed (zlib format, which the browser's DecompressionStream("deflate")
reads) and base64-encoded. Per-robot series are stored robot-major (each robot's frames
contiguous) and positions as differences between frames, so a parked or cruising robot is a
run of equal bytes: that is what makes deflate shrink a 1008-robot, 3000-step run to a few MB.
"""

from __future__ import annotations

import base64
import html
import json
import zlib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.atomic import write_atomic
from whsumo.metrics.trajectory import COUNTERS, TASK_KEYS, TRAJECTORY_FILE, load_trajectory

VIEW_FILE = "view.html"
ASSETS = "viewer_assets"


def write_viewer(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write `run_dir/view.html` (or `out`) from `run_dir/trajectory.npz`; the title comes from
    `summary.json` when the folder has one. Returns the page's path."""
    run_dir = Path(run_dir)
    source = run_dir / TRAJECTORY_FILE
    if not source.is_file():
        raise FileNotFoundError(f"{source}: no trajectory file in this run folder")
    trajectory = load_trajectory(source)
    summary = _read_json(run_dir / "summary.json")
    page = render_page(
        trajectory,
        title=_title(trajectory, summary, run_dir),
        robot_m=_robot_m(trajectory, summary),
    )
    return write_atomic(Path(out) if out is not None else run_dir / VIEW_FILE, page)


def render_page(
    trajectory: dict[str, Any], title: str, robot_m: tuple[float, float] | None = None
) -> str:
    """The whole HTML page of a loaded trajectory (see `load_trajectory`)."""
    blob = base64.b64encode(zlib.compress(pack(trajectory, robot_m), 6)).decode("ascii")
    template = _asset("view.html")
    script = _asset("viewer.js")
    if "</script" in script.lower():
        raise ValueError("viewer.js must not contain a closing script tag")
    parts = {
        "{{TITLE}}": html.escape(title),
        "{{CSS}}": _asset("viewer.css"),
        "{{DATA}}": blob,
        "{{JS}}": script,
    }
    out = template
    for key, value in parts.items():
        out = out.replace(key, value)
    return out


def pack(trajectory: dict[str, Any], robot_m: tuple[float, float] | None = None) -> bytes:
    """The uncompressed blob the page decodes (layout in the module docstring)."""
    t, n = trajectory["x_cm"].shape
    if t == 0:
        raise ValueError("the trajectory has no frames")
    cell_m = float(trajectory["cell_m"])
    if robot_m is None:
        robot_m = tuple(trajectory.get("robot_m", (0.8 * cell_m, 0.6 * cell_m)))
    arrays: dict[str, tuple[np.ndarray, bool]] = {
        "steps": (trajectory["steps"].astype(np.int32), False),
        "x": (_delta(trajectory["x_cm"]), True),
        "y": (_delta(trajectory["y_cm"]), True),
        "heading": (np.ascontiguousarray(trajectory["heading"].T), False),
        "state": (np.ascontiguousarray(trajectory["state"].T), False),
        "flags": (np.ascontiguousarray(trajectory["flags"].T), False),
        "task": (np.ascontiguousarray(trajectory["task"].T.astype(np.int32)), False),
        "sector_heat": (trajectory["sector_heat"].astype(np.uint8), False),
        "counters": (np.stack([trajectory[k] for k in COUNTERS]).astype(np.int32), False),
        "cell_xy": (trajectory["cell_xy"].astype(np.int16), False),
        "cell_kind": (trajectory["cell_kind"].astype(np.uint8), False),
        "cell_sector": (trajectory["cell_sector"].astype(np.int32), False),
        "moves": (trajectory["moves"].astype(np.int32).reshape(-1, 2), False),
        "station_cell": (trajectory["station_cell"].astype(np.int32), False),
        "station_kind": (trajectory["station_kind"].astype(np.uint8), False),
    }
    for key in TASK_KEYS:
        arrays[key] = (trajectory[key].astype(np.int32), False)
    meta = {
        "frames": int(t),
        "robots": int(n),
        "xy_unit_m": float(trajectory["xy_unit_m"]),
        "cell_m": cell_m,
        "floor_m": [float(v) for v in trajectory["floor_m"]],
        "cells": int(len(trajectory["cell_kind"])),
        "sectors": int(trajectory["sector_heat"].shape[1]),
        "stations": int(len(trajectory["station_cell"])),
        "moves": int(len(arrays["moves"][0])),
        "station_names": [str(s) for s in trajectory["station_name"]],
        "state_names": [str(s) for s in trajectory["state_names"]],
        "counters": list(COUNTERS),
        "heat_full_scale": float(trajectory["heat_full_scale"]),
        "robot_m": [float(v) for v in robot_m],
    }
    specs: dict[str, dict[str, Any]] = {}
    # Offsets depend on the header's length and the header names the offsets: lay the arrays
    # out after a header padded to a generous fixed size, then write the real header into it.
    header_room = _align(
        len(
            json.dumps(
                {
                    "meta": meta,
                    "arrays": {
                        k: {
                            "dtype": "float64",
                            "shape": list(v.shape),
                            "offset": 10**12,
                            "delta": True,
                        }
                        for k, (v, _) in arrays.items()
                    },
                }
            ).encode()
        )
        + 64
    )
    offset = 8 + header_room
    for name, (array, delta) in arrays.items():
        specs[name] = {
            "dtype": array.dtype.name,
            "shape": list(array.shape),
            "offset": offset,
            "delta": delta,
        }
        offset = _align(offset + array.nbytes)
    header = json.dumps({"meta": meta, "arrays": specs}).encode()
    buffer = bytearray(offset)
    buffer[0:4] = len(header).to_bytes(4, "little")
    buffer[8 : 8 + len(header)] = header
    for name, (array, _) in arrays.items():
        start = specs[name]["offset"]
        buffer[start : start + array.nbytes] = array.tobytes()
    return bytes(buffer)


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
        return f"whsumo run: {name} " + ", ".join(b for b in bits if b)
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
