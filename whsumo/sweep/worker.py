"""One sweep run in a worker: rebuild the scenario, run it, hand back the run folder's files.

`execute_run(job)` runs wherever the executor puts it (this process, a spawned process, a Dask
worker on another machine). It writes the run folder into a private temporary folder and returns
its files as bytes, so the sweep process stores them under DIR/runs/<key>/ itself: a cluster needs
no shared filesystem, and a run folder only ever appears complete. It never raises for a failed
run: the error comes back as data (one line plus the traceback), which every transport can carry.

Failure injection for tests: the environment variable WHSUMO_SWEEP_FAIL holds comma-separated run
labels (e.g. `A-f5-l1-t1-heat`) or keys; a matching run raises RuntimeError, and with a `kill:`
prefix (`kill:A-f5-l1-t1-heat`) its process exits at once, as a killed worker would. Use `kill:`
only with worker processes; in-process (`--workers 1`) it ends the sweep itself.
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

from whsumo.api import run
from whsumo.atomic import remove_stale
from whsumo.children import follow_parent
from whsumo.config import parse_scenario
from whsumo.errors import InputError
from whsumo.metrics.viewer import write_viewer

FAIL_ENV = "WHSUMO_SWEEP_FAIL"
RUN_TMP_PREFIX = "whsumo-run-"  # + the worker's pid: its private run folders in the temp dir


def execute_run(job: dict[str, Any]) -> dict[str, Any]:
    """Run one job {key, label, engine, planner, config, keep}; returns {"files": {name:
    bytes}, ...} or {"error": one line, "traceback": text}. With "trajectories" in `keep` the
    run keeps its trajectory.npz and gets its view.html."""
    started = time.perf_counter()
    try:
        _injected_failure(job["label"], job["key"])
        scenario = parse_scenario(job["config"], source=f"sweep run {job['label']}")
        # A killed worker leaves its folder behind: the next run on this machine removes it.
        remove_stale(Path(tempfile.gettempdir()), rf"{RUN_TMP_PREFIX}(\d+)-.*")
        with tempfile.TemporaryDirectory(prefix=f"{RUN_TMP_PREFIX}{os.getpid()}-") as tmp:
            folder = Path(tmp) / "run"
            keep = job.get("keep", ())
            run(
                scenario,
                engine=job["engine"],
                planner=job.get("planner", "paper"),
                out_dir=folder,
                trajectory="trajectories" in keep,
            )
            if "trajectories" in keep:
                try:
                    write_viewer(folder)
                except InputError:  # too long for a page: the run and its trajectory stand,
                    pass  # and `whsumo view` on it says why there is no page
            files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}
    except Exception as exc:  # the sweep records it and goes on with the other runs
        return {
            "key": job["key"],
            "error": error_line(exc),
            "traceback": "".join(traceback.format_exception(exc)),
            "host": socket.gethostname(),
        }
    return {
        "key": job["key"],
        "files": files,
        "host": socket.gethostname(),
        "seconds": time.perf_counter() - started,
    }


def error_line(exc: BaseException) -> str:
    """`Type: message` on one line."""
    message = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__


def worker_init(parent: int | None = None) -> None:
    """Worker-process initializer: a helper process of the sweep (see
    `whsumo.children.follow_parent`: Ctrl-C is the sweep's to handle, and a worker whose sweep
    process is gone ends at once)."""
    follow_parent(parent)


def _injected_failure(label: str, key: str) -> None:
    for item in os.environ.get(FAIL_ENV, "").split(","):
        item = item.strip()
        kill = item.startswith("kill:")
        target = item.removeprefix("kill:")
        if target and target in (label, key):
            if kill:
                os._exit(70)
            raise RuntimeError(f"injected failure ({FAIL_ENV}={item})")
