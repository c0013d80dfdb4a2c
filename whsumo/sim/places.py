"""What the sim layer knows of an export without SUMO running: its files, cells and stations.

`ExportPlaces` reads an export folder once (the manifest, `cellmap.csv`) and answers the
questions a per-step state read asks: which cell covers a lane position, which junction an
internal lane belongs to and which of its cells is nearest a point, which bay a parkingArea is,
and where an authority for a cell lies (the end of the cell: the robot's front may reach it, so
its 0.8-cell body stands inside the cell). Pure Python: no libsumo here.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from whsumo.errors import InputError
from whsumo.net.cellmap import CELLMAP_FILE, CellMap, read_cell_map
from whsumo.net.export import MANIFEST_FILE

# A front exactly on a cell boundary belongs to the cell behind it: a robot stopped at the end of
# cell c (its authority) stands in c, not in the next cell.
BOUNDARY_EPS_M = 1e-3


@dataclass(frozen=True)
class JunctionCells:
    """The cells of one SUMO junction and their centres (metres), for nearest-cell lookups."""

    cells: tuple[int, ...]
    centres: np.ndarray  # shape (len(cells), 2)

    def nearest(self, x: float, y: float) -> int:
        """The junction cell whose centre is nearest (x, y)."""
        d2 = (self.centres[:, 0] - x) ** 2 + (self.centres[:, 1] - y) ** 2
        return self.cells[int(np.argmin(d2))]


class ExportPlaces:
    """An export folder's manifest, cell map, junction cells and bay cells (see module doc)."""

    def __init__(self, export_dir: str | Path) -> None:
        self.directory = Path(export_dir).absolute()
        manifest_path = self.directory / MANIFEST_FILE
        try:
            self.manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(str(manifest_path), "", f"not a whsumo export: {exc}") from None
        config = self.manifest["config"]
        self.name: str = self.manifest["scenario"]
        self.sumocfg = self.directory / self.manifest["sumocfg"]
        self.net_file = self.directory / self.manifest["net"]
        # a whsumo cell: a map floor with two lanes per map cell has cells of half its size
        self.cell_m = float(config["layout"]["cell_m"]) / int(
            config["layout"].get("lanes_per_cell", 1)
        )
        self.seed = int(config["seed"])
        self.robots = int(config["fleet"]["robots"])
        self.step_length_s = float(config["sim"]["step_length_s"])
        self.control_step_s = float(config["sim"]["control_step_s"])
        self.service_s = float(config["sim"]["service_s"])
        self.robot_length = float(config["robot"]["length_m"])
        self.cells: CellMap = read_cell_map(self.directory / CELLMAP_FILE)
        self.bay_of_station = {p.parking_area: p.cell for p in self.cells.places if p.kind == "bay"}
        self.junctions = self._junction_cells()
        # every cell's centre in floor metres (a parked robot is drawn in its bay)
        self.cell_centres = (
            np.array([(p.x, p.y) for p in self.cells.places], dtype=float) + 0.5
        ) * self.cell_m

    def _junction_cells(self) -> dict[str, JunctionCells]:
        grouped: dict[str, list[tuple[int, float, float]]] = {}
        for place in self.cells.places:
            if place.kind == "junction":
                grouped.setdefault(place.junction, []).append(
                    (place.cell, (place.x + 0.5) * self.cell_m, (place.y + 0.5) * self.cell_m)
                )
        return {
            junction: JunctionCells(
                tuple(c for c, _, _ in items), np.array([(x, y) for _, x, y in items], dtype=float)
            )
            for junction, items in grouped.items()
        }

    def lane_cell(self, lane: str, front_pos: float) -> int:
        """The LANE cell holding a robot whose front is at `front_pos` on `lane`, or -1."""
        return self.cells.front_cell(lane, front_pos, BOUNDARY_EPS_M)

    def authority_of(self, cell: int) -> tuple[str, float]:
        """The (lane, position) of an authority that lets a robot fill `cell` and no more: the
        cell's end. LANE cells only (a stop cannot lie inside a junction); a BAY gives its access
        cell's end, where its parkingArea ends."""
        place = self.cells[cell]
        if place.kind == "junction":
            raise ValueError(f"cell {cell} is a junction cell: an authority must lie on a lane")
        return place.lane, place.end


def junction_of_internal_lane(lane: str) -> str:
    """The junction id of an internal lane (":j5_12_0" -> "j5"); "" for a normal lane."""
    if not lane.startswith(":"):
        return ""
    return lane[1:].rsplit("_", 2)[0]


@functools.cache
def edge_of_lane(lane: str) -> str:
    """The edge id of a lane id ("e12_0" -> "e12"); cached (asked ~10 times per robot and
    step when commands are built, and a floor has a bounded set of lanes)."""
    return lane.rsplit("_", 1)[0]
