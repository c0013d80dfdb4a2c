"""Sector partitioning: one sector per junction, street segments split halfway between junctions.

Each junction's cells seed a sector; the cells of every link go to the junction they are nearer
along the link (the first half to the junction the link leaves, the rest to the one it enters),
and a bay goes to the sector of its access cell. On a floor of two-way streets with one lane per
direction this gives exactly one entryway each way between neighbouring sectors; the criteria
module checks that rather than assuming it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from whsumo.layout.model import Sector

if TYPE_CHECKING:  # the floor model calls this module while it is being built
    from whsumo.layout.floor import Layout


def partition_sectors(
    layout: Layout, sector_of: list[int] | None = None
) -> tuple[tuple[Sector, ...], np.ndarray]:
    """The sectors of `layout` and the sector id of every cell (-1 = none).

    With `sector_of` given (a hand-made layout), that assignment is used as it is; a sector's
    junction is then the first junction whose cells lie in it (-1 when it has none).
    """
    owner = _owners(layout) if sector_of is None else np.asarray(sector_of, dtype=np.int32)
    n_sectors = int(owner.max()) + 1 if owner.size and owner.max() >= 0 else 0
    members: list[list[int]] = [[] for _ in range(n_sectors)]
    for cell in range(layout.n_cells):
        if owner[cell] >= 0:
            members[owner[cell]].append(cell)
    entry: list[set[int]] = [set() for _ in range(n_sectors)]
    exit_: list[set[int]] = [set() for _ in range(n_sectors)]
    for u, v in layout.graph.edges:
        if owner[u] != owner[v] and owner[u] >= 0 and owner[v] >= 0:
            exit_[owner[u]].add(u)
            entry[owner[v]].add(v)
    junction_of = [-1] * n_sectors
    for junction in layout.junctions:
        s = int(owner[junction.cells[0]])
        if s >= 0 and junction_of[s] < 0:
            junction_of[s] = junction.id
    sectors = []
    for s in range(n_sectors):
        if junction_of[s] >= 0:
            centre = layout.junctions[junction_of[s]].centre
        else:
            cells = members[s] or [0]
            centre = (
                float(np.mean([layout.centre_m(c)[0] for c in cells])),
                float(np.mean([layout.centre_m(c)[1] for c in cells])),
            )
        sectors.append(_sector(s, junction_of[s], members[s], centre, entry[s], exit_[s]))
    return tuple(sectors), owner


def _owners(layout: Layout) -> np.ndarray:
    """Each cell's sector: its junction's, the nearer end's along its link, its access cell's."""
    owner = np.full(layout.n_cells, -1, dtype=np.int32)
    for junction in layout.junctions:
        owner[list(junction.cells)] = junction.id
    for link in layout.links:
        n = len(link.cells)
        for k, cell in enumerate(link.cells):
            owner[cell] = link.from_junction if k < (n + 1) // 2 else link.to_junction
    for station in layout.stations:
        owner[station.cell] = owner[station.access]
    return owner


def _sector(
    sid: int,
    junction: int,
    cells: list[int],
    centre: tuple[float, float],
    entry: set[int],
    exit_: set[int],
) -> Sector:
    return Sector(
        id=sid,
        junction=junction,
        cells=tuple(cells),
        centre=centre,
        entryways=tuple(sorted(entry)),
        exitways=tuple(sorted(exit_)),
    )
