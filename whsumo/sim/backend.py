"""Which SUMO client library the sim layer talks through: libsumo (in-process, the default and
the fast one) or traci (a socket to a separate sumo-gui, for watching a run).

Both expose the same API, so the sim modules call `api.vehicle...` and `select` decides, once per
session, which one answers. libsumo getters cost ~0.7 us, traci calls ~100 us: the GUI is for
looking, not for measuring.
"""

from __future__ import annotations

import types

import libsumo


class _Api:
    """Forwards every attribute to the selected client module."""

    module: types.ModuleType = libsumo

    def __getattr__(self, name: str):
        return getattr(self.module, name)


api = _Api()


def select(gui: bool) -> None:
    """Use traci (for sumo-gui) when `gui`, else libsumo."""
    if gui:
        import traci

        api.module = traci
    else:
        api.module = libsumo
