"""Helper processes that follow the process they help: planning or sweep workers.

`follow_parent(parent)` is a worker's initializer: Ctrl-C (SIGINT) is the parent's to handle
(it stops its workers, so a worker never dies half-way through an answer, and a terminal shows
one line, not a traceback per worker), and a worker whose parent is gone (killed, even with
SIGKILL) ends at once rather than waiting on a pipe nobody writes to (which also lets
multiprocessing's resource tracker end). Linux is asked to kill the worker with its parent
(prctl PR_SET_PDEATHSIG); elsewhere a thread watches the parent's id.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time

PR_SET_PDEATHSIG = 1


def follow_parent(parent: int | None = None) -> None:
    """Initialise a worker process (see module doc). `parent` is the parent's id, passed in:
    by the time this runs the parent may be gone already."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid() if parent is None else parent
    armed = _die_with_parent()
    if os.getppid() != parent:  # the parent died before this process could ask to follow it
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
