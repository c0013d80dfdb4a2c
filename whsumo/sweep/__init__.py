"""The experiment runner: parameter sweeps over the paper's indices, parallel and resumable.

`plan_runs(spec, out_dir)` expands a `SweepSpec` into one `RunPoint` per run (experiment,
frequency, level, trial, variant), each with a seed derived from the root seed, a key hashed from
its effective configuration and the `whsumo run` command that reproduces it; `run_sweep` runs
them in this process, in local worker processes or on a Dask cluster and writes DIR/results.csv.

`results` and `runner` are loaded on first use (PEP 562): they bring the whole API (SUMO,
numba, networkx), which `whsumo sweep --help` reading `whsumo.sweep.plan` does not need.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from whsumo.sweep.plan import RunPoint, SweepSpec, plan_runs, run_seed

if TYPE_CHECKING:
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

_LATER = {
    "INDEX_COLUMNS": "whsumo.sweep.results",
    "RESULT_COLUMNS": "whsumo.sweep.results",
    "TIMING_COLUMNS": "whsumo.sweep.results",
    "read_results": "whsumo.sweep.results",
    "SweepOutcome": "whsumo.sweep.runner",
    "run_sweep": "whsumo.sweep.runner",
}


def __getattr__(name: str) -> Any:
    """The names of `results` and `runner`, imported when first asked for."""
    if name in _LATER:
        value = getattr(importlib.import_module(_LATER[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'whsumo.sweep' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LATER))
