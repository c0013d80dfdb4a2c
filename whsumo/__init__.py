"""whsumo: robotic warehouses of a thousand robots and more, simulated on SUMO.

The layers are the subpackages and modules, each importing only the ones before it: errors,
atomic (and assets, children), config, layout, net, plan, sim, engine, metrics, api, sweep,
cli. Scripts and notebooks use the API re-exported here:
`load_scenario`, `run` (-> `RunResult`, whose `summary` is a typed `Summary`), `export`; the
policy protocols a controller can be given are in `whsumo.plan.policies`.

The API is loaded on first use (PEP 562), not by `import whsumo`: it brings SUMO, numba and
networkx with it, which `whsumo --help` and a script that only reads results do not need.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

from whsumo._version import __version__

if TYPE_CHECKING:
    from whsumo.api import RunResult, Summary, export, load_scenario, run

__all__ = ["RunResult", "Summary", "__version__", "export", "load_scenario", "run"]

_FROM_API = {"RunResult", "Summary", "export", "load_scenario", "run"}


def __getattr__(name: str) -> Any:
    """`whsumo.run` and the rest of the API, imported from `whsumo.api` when first asked for;
    a subpackage or module (`whsumo.api`, `whsumo.plan`, ...) likewise."""
    if name in _FROM_API:
        value = getattr(importlib.import_module("whsumo.api"), name)
        globals()[name] = value  # later lookups find it without coming here
        return value
    if not name.startswith("_") and importlib.util.find_spec(f"whsumo.{name}") is not None:
        return importlib.import_module(f"whsumo.{name}")  # the import binds it here too
    raise AttributeError(f"module 'whsumo' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _FROM_API)
