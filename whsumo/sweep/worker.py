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

import ctypes
import os
import signal
import socket
import tempfile
import threading
import time
import traceback
from pathlib import Path
from typing import Any

from whsumo.api import run
from whsumo.atomic import remove_stale
from whsumo.config import parse_scenario
from whsumo.metrics.viewer import write_viewer

FAIL_ENV = "WHSUMO_SWEEP_FAIL"
RUN_TMP_PREFIX = "whsumo-run-"  # + the worker's pid: its private run folders in the temp dir
PR_SET_PDEATHSIG = 1


def execute_run(job: dict[str, Any]) -> dict[str, Any]:
    """Run one job {key, label, engine, config, keep}; returns {"files": {name: bytes}, ...}
    or {"error": one line, "traceback": text}. With "trajectories" in `keep` the run keeps its
    trajectory.npz and gets its view.html."""
    started = time.perf_counter()
    try:
        _injected_failure(job["label"], job["key"])
        scenario = parse_scenario(job["config"], source=f"sweep run {job['label']}")
        # A killed worker leaves its folder behind: the next run on this machine removes it.
        remove_stale(Path(tempfile.gettempdir()), rf"{RUN_TMP_PREFIX}(\d+)-.*")
        with tempfile.TemporaryDirectory(prefix=f"{RUN_TMP_PREFIX}{os.getpid()}-") as tmp:
            folder = Path(tmp) / "run"
            keep = job.get("keep", ())
            run(scenario, engine=job["engine"], out_dir=folder, trajectory="trajectories" in keep)
            if "trajectories" in keep:
                write_viewer(folder)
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
    """Worker-process initializer: Ctrl-C is the sweep process's to handle (it stops the
    workers), so a worker never dies half-way through writing its answer; and a worker whose
    sweep process is gone (killed, even with SIGKILL) ends itself at once rather than waiting
    on a pipe nobody writes to (which also lets multiprocessing's resource tracker end).
    `parent` is the sweep process's id, passed in: by the time this runs it may be gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid() if parent is None else parent
    armed = _die_with_parent()
    if os.getppid() != parent:  # the sweep died before this process could ask to follow it
        os._exit(70)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _die_with_parent() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies (prctl PR_SET_PDEATHSIG)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int) -> None:
    """Elsewhere: poll; a process whose parent died is adopted by another one."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(70)


def _injected_failure(label: str, key: str) -> None:
    for item in os.environ.get(FAIL_ENV, "").split(","):
        item = item.strip()
        kill = item.startswith("kill:")
        target = item.removeprefix("kill:")
        if target and target in (label, key):
            if kill:
                os._exit(70)
            raise RuntimeError(f"injected failure ({FAIL_ENV}={item})")
