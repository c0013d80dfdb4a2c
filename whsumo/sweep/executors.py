"""Where sweep runs execute: in this process, in local worker processes, or on a Dask cluster.

Every backend has the same shape: `results(jobs)` yields `(job, answer)` as runs finish, where
`answer` is what `worker.execute_run` returns (files, or an error as data); `in_flight` lists the
jobs started and not yet answered (what an interruption cuts short); `close()` stops everything.

Local processes come from a ProcessPoolExecutor with the spawn context. A worker process that
dies (killed, out of memory, a crash in native code) breaks the whole pool, and every run in
flight fails alike; so those runs are queued again as suspects and rerun one at a time in a fresh
pool: the run that kills its worker a second time, alone, is recorded as failed, and the runs
that only stood next to it are not blamed.
"""

from __future__ import annotations

import multiprocessing
import os
from collections import deque
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from whsumo.errors import InputError
from whsumo.sweep.worker import error_line, execute_run, worker_init

Job = dict[str, Any]
WORKER_DIED = (
    "the worker process running this point died (killed, out of memory or crashed), "
    "also when rerun alone"
)


class SerialBackend:
    """Runs one job after the other in this process (`--workers 1`): simplest to debug."""

    def __init__(self) -> None:
        self.in_flight: list[Job] = []

    def results(self, jobs: list[Job]) -> Iterator[tuple[Job, dict[str, Any]]]:
        for job in jobs:
            self.in_flight = [job]
            answer = execute_run(job)
            self.in_flight = []
            yield job, answer

    def close(self) -> None:
        self.in_flight = []


class ProcessBackend:
    """Runs jobs in `workers` spawned processes, at most one job per worker at a time (so the
    jobs in flight when a worker dies are known)."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)
        self.pool: ProcessPoolExecutor | None = None
        self.running: dict[Future, tuple[Job, bool]] = {}

    @property
    def in_flight(self) -> list[Job]:
        return [job for job, _ in self.running.values()]

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers,
            initializer=worker_init,
            initargs=(os.getpid(),),
            mp_context=multiprocessing.get_context("spawn"),
        )

    def results(self, jobs: list[Job]) -> Iterator[tuple[Job, dict[str, Any]]]:
        queue: deque[tuple[Job, bool]] = deque((job, False) for job in jobs)
        order = {id(job): i for i, job in enumerate(jobs)}
        self.pool = self._new_pool()
        while queue or self.running:
            self._fill(queue)
            done, _ = wait(list(self.running), return_when=FIRST_COMPLETED)
            broken = False
            for future in sorted(done, key=lambda f: order[id(self.running[f][0])]):
                job, suspect = self.running.pop(future)
                try:
                    answer = future.result()
                except BrokenProcessPool:
                    broken = True
                    if suspect:
                        yield job, {"key": job["key"], "error": WORKER_DIED, "traceback": ""}
                    else:
                        queue.appendleft((job, True))
                except Exception as exc:  # e.g. a job that cannot be pickled
                    yield job, {"key": job["key"], "error": error_line(exc), "traceback": ""}
                else:
                    yield job, answer
            if broken:
                # Every other run in flight dies with the pool: queue them again as suspects.
                wait(list(self.running))
                for future, (job, suspect) in list(self.running.items()):
                    del self.running[future]
                    if future.exception() is None:
                        yield job, future.result()
                    elif suspect:
                        yield job, {"key": job["key"], "error": WORKER_DIED, "traceback": ""}
                    else:
                        queue.appendleft((job, True))
                self.pool.shutdown(wait=True, cancel_futures=True)
                self.pool = self._new_pool()
        self.pool.shutdown(wait=True)
        self.pool = None

    def _fill(self, queue: deque[tuple[Job, bool]]) -> None:
        # A suspect runs alone: wait for the others to finish, then start nothing beside it.
        while queue and len(self.running) < self.workers:
            if any(suspect for _, suspect in self.running.values()):
                return
            job, suspect = queue[0]
            if suspect and self.running:
                return
            if self.pool is None:
                raise RuntimeError("the sweep's process pool is closed")
            queue.popleft()
            self.running[self.pool.submit(execute_run, job)] = (job, suspect)

    def close(self) -> None:
        pool, self.pool = self.pool, None
        self.running.clear()
        if pool is None:
            return
        # The pool has no public way to stop a busy worker before Python 3.14
        # (terminate_workers); a sweep that is interrupted must not wait for its runs to end.
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


class DaskBackend:
    """Submits every job to a Dask distributed scheduler and gathers answers as they come."""

    def __init__(self, scheduler: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise InputError(
                "--executor",
                "dask",
                "needs the optional extra 'cluster': pip install 'whsumo[cluster]'",
            ) from None
        try:
            self.client = Client(scheduler, timeout="15s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(
                "--scheduler",
                "",
                f"cannot reach the Dask scheduler {scheduler!r}: {error_line(exc)}",
            ) from None
        self.futures: dict[Any, Job] = {}

    @property
    def in_flight(self) -> list[Job]:
        return [job for future, job in self.futures.items() if not future.done()]

    def results(self, jobs: list[Job]) -> Iterator[tuple[Job, dict[str, Any]]]:
        from distributed import as_completed

        for job in jobs:
            # The key names the run on the dashboard; a dead worker's task is retried there.
            future = self.client.submit(execute_run, job, key=f"whsumo-run-{job['key']}")
            self.futures[future] = job
        for future in as_completed(list(self.futures), loop=self.client.loop):
            job = self.futures.pop(future)
            try:
                answer = future.result()
            except Exception as exc:  # KilledWorker, a worker without whsumo, ...
                answer = {"key": job["key"], "error": error_line(exc), "traceback": ""}
            future.release()
            yield job, answer

    def close(self) -> None:
        if self.futures:
            self.client.cancel(list(self.futures))
            self.futures.clear()
        self.client.close()


def make_backend(executor: str, workers: int, scheduler: str | None):
    """The backend for `--executor` (local or dask) and `--workers`."""
    if executor == "dask":
        if not scheduler:
            raise InputError(
                "--scheduler",
                "",
                "--executor dask needs --scheduler ADDRESS (e.g. tcp://HOST:8786)",
            )
        return DaskBackend(scheduler)
    if executor != "local":
        raise InputError("--executor", "", f"unknown executor {executor!r} (known: local, dask)")
    return SerialBackend() if workers <= 1 else ProcessBackend(workers)
