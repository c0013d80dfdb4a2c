"""How large a floor this machine may build, checked before anything is built.

A floor's cells each cost a run about BYTES_PER_CELL (the floor model, the planner's tables,
the criteria checks and the SUMO export; about 1.3 kB for the model alone, measured on the
paper floors). `max_cells` allows half the machine's physical memory, or what the
WHSUMO_MAX_CELLS environment variable says; `check_cells` refuses a floor above it with one line
that names the limit and how to raise it.
"""

from __future__ import annotations

import os

from whsumo.errors import InputError

BYTES_PER_CELL = 4096
MAX_CELLS_ENV = "WHSUMO_MAX_CELLS"


def max_cells() -> tuple[int, str]:
    """(the largest floor this machine may build, in cells; why)."""
    given = os.environ.get(MAX_CELLS_ENV)
    if given:
        try:
            return int(given), f"{MAX_CELLS_ENV}={given}"
        except ValueError:
            raise InputError(
                MAX_CELLS_ENV, "", f"must be a whole number of cells, got {given!r}"
            ) from None
    memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    limit = memory // 2 // BYTES_PER_CELL
    return limit, (
        f"half of this machine's {memory / 2**30:.0f} GiB at about "
        f"{BYTES_PER_CELL} bytes per cell; set {MAX_CELLS_ENV} to raise it"
    )


def check_cells(cells: float, source: str, key: str, what: str, advice: str) -> None:
    """Refuse a floor of `cells` cells (`what` describes it) above `max_cells`."""
    limit, why = max_cells()
    if cells > limit:
        raise InputError(
            source,
            key,
            f"{what} ({cells:.3g} cells) is more than the limit of "
            f"{limit:,} cells ({why}); {advice}",
        )
