"""A synthetic run for tests and benchmarks of the trajectory file and the viewer: robots that
drive the lanes of a real floor one cell per step, without a planner.

Each robot starts on the access cell of its start station and walks the move graph (bays
excluded), taking a random successor at every cell; a robot whose chosen cell is occupied, or
chosen by a robot of lower id, stays and is flagged held, so no two robots ever share a cell.
Life-cycle states cycle idle -> to_pickup -> picking -> to_working -> dropping -> returning with
random durations, each cycle carrying one task; motion-delay and link-loss faults come and go at
small rates. The numbers are plausible, not a simulation: what matters is that positions,
headings, flags and counters have the shapes and the entropy of a real run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.metrics.trajectory import FLAG_DELAYED, FLAG_DISCONNECTED, FLAG_HELD, TrajectoryRecorder

# (state, low, high): how many steps each life-cycle phase lasts, drawn uniformly.
PHASES = ((0, 2, 20), (1, 10, 60), (2, 2, 4), (3, 10, 60), (4, 2, 4), (5, 10, 40))


@dataclass
class SyntheticTask:
    """The fields `TrajectoryRecorder.save` reads from a task."""

    id: int
    pickup: int
    working: int
    published: int
    assigned: int | None = None
    picked: int | None = None
    finished: int | None = None


def synthetic_run(
    layout: Layout,
    robots: int,
    steps: int,
    seed: int = 0,
    fault_rate: float = 0.003,
    jitter_m: float = 0.0,
) -> tuple[TrajectoryRecorder, list[SyntheticTask]]:
    """A recorder holding `steps` + 1 frames of `robots` robots, and the tasks they carried.

    `jitter_m` adds that much uniform noise to every recorded position: a co-simulated robot is
    seldom exactly on a cell centre, and noise is what makes positions hard to compress.
    """
    rng = np.random.default_rng(seed)
    succ = _successors(layout)
    cx = (layout.x.astype(np.float64) + 0.5) * layout.cell_m
    cy = (layout.y.astype(np.float64) + 0.5) * layout.cell_m
    road = np.flatnonzero(np.asarray(layout.kind) != CellKind.BAY)
    starts = sorted({s.access for s in layout.stations if s.kind == "robot"})
    pool = np.array(starts + [c for c in rng.permutation(road) if c not in set(starts)])
    if robots > len(pool):
        raise ValueError(f"{robots} robots do not fit on {len(pool)} road cells")
    cell = pool[:robots].copy()
    heading = np.zeros(robots)
    phase = rng.integers(0, len(PHASES), robots)
    left = rng.integers(1, 20, robots)
    task = np.full(robots, -1, dtype=np.int64)
    delayed = np.zeros(robots, dtype=bool)
    offline = np.zeros(robots, dtype=bool)
    held = np.zeros(robots, dtype=bool)
    stations = list(range(len(layout.stations)))
    task_st = [i for i in stations if layout.stations[i].kind == "task"] or stations
    work_st = [i for i in stations if layout.stations[i].kind == "working"] or stations
    tasks: list[SyntheticTask] = []
    capacity = np.array([max(1, s.capacity) for s in layout.sectors], dtype=np.float64)
    sector_of = np.asarray(layout.sector_of)
    recorder = TrajectoryRecorder(layout, robots, name=f"synthetic-{layout.name}")

    frames: list[tuple] = []

    def record(step: int) -> None:
        state = np.array([PHASES[p][0] for p in phase], dtype=np.uint8)
        flags = (held * FLAG_HELD) | (delayed * FLAG_DELAYED) | (offline * FLAG_DISCONNECTED)
        sectors = sector_of[cell]
        moving = state != 0
        heat = np.bincount(sectors[moving & (sectors >= 0)], minlength=len(capacity)) / capacity
        noise = rng.uniform(-jitter_m, jitter_m, (2, robots)) if jitter_m else np.zeros((2, 1))
        frames.append(
            (
                step,
                cx[cell] + noise[0],
                cy[cell] + noise[1],
                heading.copy(),
                state,
                flags.astype(np.uint8),
                task.copy(),
                heat,
                int(delayed.sum()),
                int(offline.sum()),
            )
        )

    record(0)
    for step in range(1, steps + 1):
        # Faults start and end at random; an offline robot keeps driving its last plan.
        delayed ^= rng.random(robots) < np.where(delayed, 0.1, fault_rate)
        offline ^= rng.random(robots) < np.where(offline, 0.2, fault_rate / 2)
        left -= 1
        done = left <= 0
        for r in np.flatnonzero(done):
            phase[r] = (phase[r] + 1) % len(PHASES)
            left[r] = rng.integers(PHASES[phase[r]][1], PHASES[phase[r]][2] + 1)
            _advance_task(int(phase[r]), int(r), step, task, tasks, rng, task_st, work_st)
        want = succ[cell, rng.integers(0, succ.shape[1], robots)]
        # A delayed robot moves every other step; a parked phase (idle, picking, dropping) stays.
        parked = np.isin(phase, (0, 2, 4))
        wants_move = ~parked & ~(delayed & (step % 2 == 1))
        target = np.where(wants_move, want, cell)
        occupied = np.zeros(layout.n_cells, dtype=bool)
        occupied[cell] = True
        first = np.zeros(robots, dtype=bool)
        _, index = np.unique(target, return_index=True)
        first[index] = True
        moves = wants_move & ~occupied[target] & first
        held = wants_move & ~moves
        dx, dy = cx[target] - cx[cell], cy[target] - cy[cell]
        heading = np.where(moves, np.arctan2(dy, dx) % (2 * math.pi), heading)
        cell = np.where(moves, target, cell)
        record(step)
    # The task counters need each task's whole life (a task is published before it is
    # assigned), so they are counted once the walk is over.
    counted = _task_counts(tasks, steps)
    for k, (step, x, y, h, state, flags, carried, heat, n_delayed, n_offline) in enumerate(frames):
        recorder.add(
            step,
            x,
            y,
            h,
            state,
            flags,
            carried,
            heat,
            {
                **{key: int(v[k]) for key, v in counted.items()},
                "delayed": n_delayed,
                "disconnected": n_offline,
            },
        )
    return recorder, tasks


def _task_counts(tasks: list[SyntheticTask], steps: int) -> dict[str, np.ndarray]:
    """tasks_waiting, tasks_in_progress, tasks_finished after every step 0..steps."""
    never = steps + 1

    def count(instants: list[int | None]) -> np.ndarray:
        at = np.array([never if i is None else i for i in instants] + [never], dtype=np.int64)
        return np.cumsum(np.bincount(at, minlength=never + 1))[:never]

    published = count([t.published for t in tasks])
    assigned = count([t.assigned for t in tasks])
    finished = count([t.finished for t in tasks])
    return {
        "tasks_waiting": published - assigned,
        "tasks_in_progress": assigned - finished,
        "tasks_finished": finished,
    }


def _advance_task(
    phase: int,
    r: int,
    step: int,
    task: np.ndarray,
    tasks: list[SyntheticTask],
    rng: np.random.Generator,
    task_st: list[int],
    work_st: list[int],
) -> None:
    state = PHASES[phase][0]
    if state == 1:  # to_pickup: a new task, published a little earlier
        published = max(0, step - int(rng.integers(0, 15)))
        new = SyntheticTask(
            len(tasks), int(rng.choice(task_st)), int(rng.choice(work_st)), published, assigned=step
        )
        tasks.append(new)
        task[r] = new.id
    elif state == 3 and task[r] >= 0:
        tasks[task[r]].picked = step
    elif state == 5 and task[r] >= 0:
        tasks[task[r]].finished = step
        task[r] = -1


def _successors(layout: Layout) -> np.ndarray:
    """(cells, k) table of next cells on the road (bays left out), padded by repeating one."""
    kind = np.asarray(layout.kind)
    nexts: list[list[int]] = [[] for _ in range(layout.n_cells)]
    for u, v in layout.graph.edges:
        if kind[u] != CellKind.BAY and kind[v] != CellKind.BAY:
            nexts[u].append(v)
    k = max(1, max(len(n) for n in nexts))
    table = np.empty((layout.n_cells, k), dtype=np.int64)
    for u, n in enumerate(nexts):
        n = n or [u]
        table[u] = [n[j % len(n)] for j in range(k)]
    return table
