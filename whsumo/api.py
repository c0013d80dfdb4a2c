"""The Python API the CLI wraps: load a scenario, export it to SUMO, run it."""

from __future__ import annotations

from pathlib import Path

from whsumo.config import Scenario, load_scenario

__all__ = ["Scenario", "export", "load_scenario"]


def export(scenario: Scenario, out_dir: str | Path):
    """Write the self-contained SUMO scenario of `scenario` into `out_dir` (see whsumo.net)."""
    from whsumo.net import export_scenario

    return export_scenario(scenario, Path(out_dir))
