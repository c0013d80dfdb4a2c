"""The run's recorder: an observer of the loop that keeps what the indices are computed from.

`RunRecorder.on_step` is called by the loop after every control step with a `StepInfo`; it
keeps one `StepRecord` per step (the rows of steps.csv), the per-sector heat summed and peaked
over the run (sector_heat.csv), and every fault event the world reported (faults.csv: motion
delays with their durations, links lost and regained). The loop never sees this module.
"""

from __future__ import annotations

import numpy as np

from whsumo.engine.loop import StepInfo
from whsumo.metrics.records import StepRecord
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
        self.faults.extend(info.observation.events)
        self.faults.extend(info.outcome.events)
        self.steps.append(StepRecord(
            step=status.step, cal_time=info.cal_time, delayed=status.delayed, lost=status.lost,
            max_heat=float(heat.max()) if heat.size else 0.0,
            mean_heat=float(heat.mean()) if heat.size else 0.0,
            tasks_waiting=status.tasks_waiting, tasks_in_progress=status.tasks_in_progress,
            tasks_finished=status.tasks_finished, moving=status.moving,
            safety_stops=status.safety_stops))

    def sector_heat(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, peak) heat of every sector over the run."""
        return self.heat_sum / max(1, len(self.steps)), self.heat_peak
