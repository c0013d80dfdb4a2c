"""whsumo: robotic warehouses of a thousand robots and more, simulated on SUMO.

The layers (DESIGN.md) are the subpackages: layout, net, plan, sim, engine, metrics; the CLI is
`whsumo.cli`. Scripts and notebooks use the API re-exported here.
"""

from __future__ import annotations

from whsumo.api import export, load_scenario

__version__ = "0.1.0"
__all__ = ["__version__", "export", "load_scenario"]
