"""The run's recorder: an observer of the loop that keeps what the indices are computed from.

`RunRecorder.on_step` is called by the loop after every control step with a `StepInfo`; it
keeps one `StepRecord` per step (the rows of steps.csv), the per-sector heat summed and peaked
over the run (sector_heat.csv), and every fault event the world reported (faults.csv: motion
delays with their durations, links lost and regained). `TrajectoryObserver` keeps every
robot's place after every step (trajectory.npz, what the viewer plays). The loop never sees
this module.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from whsumo.engine.loop import StepInfo
from whsumo.layout.floor import Layout
from whsumo.metrics.records import StepRecord
from whsumo.metrics.trajectory import (
    COUNTERS,
    FLAG_DELAYED,
    FLAG_DISCONNECTED,
    FLAG_HELD,
    TRAJECTORY_FILE,
    TrajectoryRecorder,
)
from whsumo.plan.contract import FaultEvent


class RunRecorder:
    """Steps, sector heat and fault events of one run (see module doc)."""

    def __init__(self, sectors: int) -> None:
        self.steps: list[StepRecord] = []
        self.heat_sum = np.zeros(sectors)
        self.heat_peak = np.zeros(sectors)
        self.faults: list[FaultEvent] = []

    def on_step(self, info: StepInfo) -> None:
        status = info.status
        heat = status.heat
        self.heat_sum += heat
        np.maximum(self.heat_peak, heat, out=self.heat_peak)
        self.faults.extend(info.observation.sensed.faults)
        self.faults.extend(info.outcome.sensed.faults)
        self.steps.append(
            StepRecord(
                step=status.step,
                cal_time=info.cal_time,
                delayed=status.delayed,
                lost=status.lost,
                max_heat=float(heat.max()) if heat.size else 0.0,
                mean_heat=float(heat.mean()) if heat.size else 0.0,
                tasks_waiting=status.tasks_waiting,
                tasks_in_progress=status.tasks_in_progress,
                tasks_finished=status.tasks_finished,
                moving=status.moving,
                safety_stops=status.safety_stops,
            )
        )

    def sector_heat(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, peak) heat of every sector over the run."""
        return self.heat_sum / max(1, len(self.steps)), self.heat_peak


class TrajectoryObserver:
    """Every robot's place, heading, state, flags and task after every step, for
    trajectory.npz (`whsumo.metrics.trajectory`); frame 0 is the fleet before the first step."""

    def __init__(
        self,
        layout: Layout,
        robots: int,
        robot_m: tuple[float, float],
        control_step_s: float = 1.0,
    ) -> None:
        self.recorder = TrajectoryRecorder(
            layout, robots, robot_m=robot_m, control_step_s=control_step_s
        )
        self.robots = robots
        self.layout = layout

    def on_step(self, info: StepInfo) -> None:
        status, before, after = info.status, info.observation.sensed, info.outcome.sensed
        n = self.robots
        if not len(self.recorder):
            xy, headings = before.positions, before.headings
            self.recorder.add(
                0,
                xy[:, 0],
                xy[:, 1],
                headings,
                np.zeros(n, np.uint8),
                np.zeros(n, np.uint8),
                np.full(n, -1, np.int32),
                np.zeros(len(self.layout.sectors)),
                dict.fromkeys(COUNTERS, 0),
            )
        flags = np.zeros(n, dtype=np.uint8)
        held = [
            r for r, plan in info.commands.plans.items() if len(plan) > 1 and plan[1] == plan[0]
        ]
        flags[held] |= FLAG_HELD
        flags[after.delayed] |= FLAG_DELAYED
        flags[~np.asarray(after.connected, dtype=bool)] |= FLAG_DISCONNECTED
        counters = {
            "tasks_waiting": status.tasks_waiting,
            "tasks_in_progress": status.tasks_in_progress,
            "tasks_finished": status.tasks_finished,
            "delayed": status.delayed,
            "disconnected": status.lost,
        }
        xy, headings = after.positions, after.headings
        self.recorder.add(
            status.step,
            xy[:, 0],
            xy[:, 1],
            headings,
            status.states,
            flags,
            status.tasks,
            status.heat,
            counters,
        )

    def save(self, run_dir: Path, tasks: list) -> Path:
        return self.recorder.save(run_dir / TRAJECTORY_FILE, tasks=tasks)
