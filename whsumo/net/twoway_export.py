"""The files of a two-way floor's export: its passage network, cell map, robots and views.

`export_scenario` (whsumo.net.export) calls `write_two_way_files` inside its temporary folder
when the floor is a two-way one (`is_two_way`), and keeps its atomic rename, manifest and
refusals. The network is `whsumo.net.twoway`'s; the stations are drivable cells, drawn as
coloured squares (no parkingAreas: nothing parks off the road); each robot departs stopped on
its start cell, its centre on the cell's centre, on the passage `stand_passage` chooses.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.config import Scenario
from whsumo.errors import InputError
from whsumo.layout.endpoints import start_cells
from whsumo.layout.floor import Layout
from whsumo.net.additional import write_additional
from whsumo.net.cellmap import CELLMAP_FILE
from whsumo.net.demand import VTYPE_ID, write_vtype
from whsumo.net.ids import vehicle_id
from whsumo.net.netconvert import build_net, write_netccfg
from whsumo.net.sumocfg import end_time_s, write_gui_settings, write_sumocfg
from whsumo.net.twoway import (
    PASSAGE_OPTIONS,
    passage_edge_id,
    stand_passage,
    stand_pos,
    write_passage_plain,
    write_two_way_cell_map,
)
from whsumo.net.xmlio import num, template, write_xml

FLOOR = "two-way"
CONNECTIONS_SUFFIX = ".con.xml"


def is_two_way(layout: Layout) -> bool:
    """A floor of the two-way kind: cells joined both ways and no street links (its corridors
    are found by `whsumo.net.twoway`); today's floors are made of links."""
    return not layout.links and layout.n_cells > 0


def write_two_way_files(
    scenario: Scenario, layout: Layout, work: Path, files
) -> tuple[list[str], dict[str, int]]:
    """Write the export of two-way `layout` into `work` (`files`: the export's file names);
    returns netconvert's warnings and the net's edge and junction counts."""
    connections = work / f"{files.name}{CONNECTIONS_SUFFIX}"
    try:
        write_passage_plain(
            layout,
            work / files.nodes,
            work / files.edges,
            connections,
            speed=scenario.robot.max_speed,
        )
        write_xml(template(files.types), work / files.types, "whsumo edge types")
        write_netccfg(
            work / files.netccfg,
            nodes=work / files.nodes,
            edges=work / files.edges,
            types=work / files.types,
            net=work / files.net,
            cell_m=layout.cell_m,
            connections=connections,
            options=PASSAGE_OPTIONS,
        )
    except OSError as exc:
        raise InputError(str(work), "", f"cannot write: {exc.strerror or exc}") from None
    warnings, sumo_net = build_net(work / files.netccfg, work / files.net)
    write_two_way_cell_map(layout, work / CELLMAP_FILE)
    write_additional(layout, None, work / files.additional, parking_areas=False)
    write_vtype(scenario, layout.cell_m, work / files.vtype)
    end = end_time_s(scenario)
    write_two_way_routes(layout, scenario, end + scenario.sim.control_step_s, work / files.routes)
    write_gui_settings(layout, work / files.gui)
    write_sumocfg(
        scenario,
        work / files.sumocfg,
        net=files.net,
        additionals=[files.vtype, files.additional],
        routes=files.routes,
        gui=files.gui,
    )
    return warnings, {"edges": len(sumo_net.getEdges()), "junctions": len(sumo_net.getNodes())}


def write_two_way_routes(layout: Layout, scenario: Scenario, until_s: float, path: Path) -> None:
    """One vehicle per robot, departing at t = 0 stopped on its start cell until `until_s`."""
    root = ET.Element("routes")
    until = num(until_s)
    pos = num(stand_pos(layout.cell_m, scenario.robot.length_m))
    for i, cell in enumerate(start_cells(layout, scenario)):
        edge = passage_edge_id(cell, *stand_passage(layout, cell))
        vehicle = ET.SubElement(
            root, "vehicle", id=vehicle_id(i), type=VTYPE_ID, depart="0", departPos="stop"
        )
        ET.SubElement(vehicle, "route", edges=edge)
        ET.SubElement(vehicle, "stop", lane=f"{edge}_0", endPos=pos, until=until)
    write_xml(
        root,
        path,
        f"whsumo {scenario.name}: {scenario.fleet.robots} robots stopped at their start cells",
    )
