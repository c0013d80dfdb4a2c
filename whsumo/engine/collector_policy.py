"""Python's cyclic garbage collector during a run: out of the way of the step loop.

A control step allocates tens of thousands of short-lived containers (plans, agents, keys of
the reservation tables); reference counting frees nearly all of them, and the step loop makes
no reference cycles of its own. With Python's default settings the cyclic collector still
runs whenever 700 new containers are alive at once, which a step at 10,080 robots does about
29 times, and its older generations walk everything the run has built: the floor index, the
distance tables, the routes. Measured in the discrete engine over steps 100-400 of the scaled
paper scenario: 0.7 ms of an 18 ms step at 1008 robots and 32 ms of a 288 ms step at 10,080
(43 times as much for 10 times the fleet), the collector alone growing with the square of it.

`quiet_collector` moves what exists once the run is set up (floor, SUMO network, controller
parts) out of the collector's sight (`gc.freeze`) and lets young collections wait for 50,000
new containers: 0.2 ms per step at 10,080 robots. On leaving, Python's settings come back and
the frozen objects are handed back to the collector. Nothing is decided differently: the
collector only ever frees memory nobody can reach.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

YOUNG_THRESHOLD = 50_000


@contextmanager
def quiet_collector() -> Iterator[None]:
    """Within the block: the objects alive now frozen, young collections every 50,000."""
    before = gc.get_threshold()
    gc.freeze()
    gc.set_threshold(YOUNG_THRESHOLD, *before[1:])
    try:
        yield
    finally:
        gc.set_threshold(*before)
        gc.unfreeze()
