"""Layer 2, the SUMO files: plain XML, netconvert, stations, sectors, vTypes, routes, .sumocfg.

`export_scenario(scenario, out_dir)` writes a self-contained SUMO scenario (see `export`);
`start_stations` says where each robot starts; `cell_map` / `read_cell_map` translate planner
cells to SUMO lanes and positions; `ids` names every SUMO object.
"""

from __future__ import annotations

from whsumo.layout import start_stations
from whsumo.net.binaries import sumo_binary
from whsumo.net.cellmap import CellMap, CellPlace, cell_map, read_cell_map
from whsumo.net.export import ExportResult, export_scenario, is_export_dir
from whsumo.net.ids import edge_id, lane_id, node_id, sector_poly_id, vehicle_id

__all__ = [
    "CellMap",
    "CellPlace",
    "ExportResult",
    "cell_map",
    "edge_id",
    "export_scenario",
    "is_export_dir",
    "lane_id",
    "node_id",
    "read_cell_map",
    "sector_poly_id",
    "start_stations",
    "sumo_binary",
    "vehicle_id",
]
