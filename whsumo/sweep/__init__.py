"""The experiment runner: parameter sweeps over the paper's indices, parallel and resumable.

`plan_runs(spec, out_dir)` expands a `SweepSpec` into one `RunPoint` per run (experiment,
frequency, level, trial, variant), each with a seed derived from the root seed, a key hashed from
its effective configuration and the `whsumo run` command that reproduces it; `run_sweep` runs
them in this process, in local worker processes or on a Dask cluster and writes DIR/results.csv.
"""

from __future__ import annotations

from whsumo.sweep.plan import RunPoint, SweepSpec, plan_runs, run_seed
from whsumo.sweep.results import INDEX_COLUMNS, RESULT_COLUMNS, TIMING_COLUMNS, read_results
from whsumo.sweep.runner import SweepOutcome, run_sweep

__all__ = [
    "INDEX_COLUMNS",
    "RESULT_COLUMNS",
    "TIMING_COLUMNS",
    "RunPoint",
    "SweepOutcome",
    "SweepSpec",
    "plan_runs",
    "read_results",
    "run_seed",
    "run_sweep",
]
