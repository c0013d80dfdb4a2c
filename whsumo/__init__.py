"""whsumo: robotic warehouses of a thousand robots and more, simulated on SUMO.

The layers are the subpackages and modules, each importing only the ones before it: errors,
atomic (and assets, children), config, layout, net, plan, sim, engine, metrics, api, sweep,
cli. Scripts and notebooks use the API re-exported here:
`load_scenario`, `run` (-> `RunResult`, whose `summary` is a typed `Summary`), `export`; the
policy protocols a controller can be given are in `whsumo.plan.policies`.
"""

from __future__ import annotations

from whsumo._version import __version__
from whsumo.api import RunResult, Summary, export, load_scenario, run

__all__ = ["RunResult", "Summary", "__version__", "export", "load_scenario", "run"]
