"""The parts of a floor: cell kinds, stations, junctions, links and sectors (plain data).

A floor (`whsumo.layout.floor.Layout`) is a grid of square cells of `cell_m` metres. Three kinds
of cell matter: LANE cells (one way each: a lane is a chain of cells), JUNCTION cells (the cells
of an intersection) and BAY cells (a station: a dead-end cell beside a lane, entered from and
left to its `access` lane cell, so a parked robot never blocks traffic). A `Link` is a directed
street segment between two junctions (what becomes one SUMO edge); a `Sector` owns one junction
and the cells around it. Pure Python: no SUMO here.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class CellKind(IntEnum):
    LANE = 0
    JUNCTION = 1
    BAY = 2


@dataclass(frozen=True)
class Station:
    """A place a robot parks: `kind` is robot/task/working, `index` counts within the kind."""

    name: str
    kind: str
    index: int
    area: str
    cell: int
    access: int

    @property
    def sumo_id(self) -> str:
        """The SUMO id: kind and index, e.g. robot_0007 (the human name goes in `name`)."""
        return f"{self.kind}_{self.index:04d}"


@dataclass(frozen=True)
class Junction:
    """An intersection: its cells and its centre in metres."""

    id: int
    cells: tuple[int, ...]
    centre: tuple[float, float]


@dataclass(frozen=True)
class Link:
    """A directed street segment: lane `cells` in travel order, from one junction to the next.

    `exit_cell` is the junction cell the lane is entered from, `entry_cell` the junction cell the
    lane's last cell moves into.
    """

    id: int
    from_junction: int
    to_junction: int
    cells: tuple[int, ...]
    exit_cell: int
    entry_cell: int


@dataclass(frozen=True)
class Sector:
    """One junction and the cells around it; entryways/exit-ways are its boundary cells."""

    id: int
    junction: int
    cells: tuple[int, ...]
    centre: tuple[float, float]
    entryways: tuple[int, ...]
    exitways: tuple[int, ...]

    @property
    def capacity(self) -> int:
        """Maximum robots the sector can hold: one per cell, so proportional to its area."""
        return len(self.cells)
