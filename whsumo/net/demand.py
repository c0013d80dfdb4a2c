"""The robots: their vType (from the sumo_net/ template and scenario.robot), where each starts,
and the route file that parks every robot at its start station at t = 0.

Where robot i starts is decided in one place, `whsumo.layout.endpoints.start_cells`.
A robot departs at its station's stop position (`departPos="stop"`) and parks in the off-road
parkingArea until the end of the run, so an idle fleet blocks no lane; a controller moves it on by
replacing that stop.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from whsumo.config import Scenario
from whsumo.errors import InputError
from whsumo.layout.endpoints import cell_label, start_cells
from whsumo.layout.floor import Layout
from whsumo.net.ids import edge_id, vehicle_id
from whsumo.net.xmlio import num, template, write_xml

VTYPE_ID = "robot"
VTYPE_TEMPLATE = "robot.vtype.xml"
MIN_GAP_CELLS = 0.05  # standstill gap between robots, as a fraction of a cell


def robot_vtype(scenario: Scenario, cell_m: float) -> ET.Element:
    """The robots' <vType>: the shipped template with the scenario's body, drive and step."""
    root = template(VTYPE_TEMPLATE)
    vtype = root.find("vType")
    if vtype is None:
        raise FileNotFoundError(f"{VTYPE_TEMPLATE} has no <vType>")
    robot = scenario.robot
    vtype.set("id", VTYPE_ID)
    vtype.set("length", num(robot.length_m))
    vtype.set("width", num(robot.width_m))
    vtype.set("maxSpeed", num(robot.max_speed))
    vtype.set("accel", num(robot.accel))
    vtype.set("decel", num(robot.decel))
    vtype.set("apparentDecel", num(robot.decel))
    vtype.set("emergencyDecel", num(2.0 * robot.decel))
    # SUMO warns (and may collide) when the headway tau is shorter than a step.
    vtype.set("tau", num(scenario.sim.step_length_s))
    vtype.set("minGap", num(MIN_GAP_CELLS * cell_m))
    return vtype


def write_vtype(scenario: Scenario, cell_m: float, path: Path) -> None:
    """The vType file (an additional file holding the one robot vType)."""
    root = ET.Element("additional")
    root.append(robot_vtype(scenario, cell_m))
    write_xml(root, path, f"whsumo {scenario.name}: robot vType")


def write_routes(layout: Layout, scenario: Scenario, until_s: float, path: Path) -> None:
    """One vehicle per robot, departing at t = 0 parked at its start station until `until_s`."""
    root = ET.Element("routes")
    until = num(until_s)
    for i, cell in enumerate(start_cells(layout, scenario)):
        station = layout.station_at_cell.get(cell)
        if station is None:  # a start file's location off every station of a one-way floor
            raise InputError(
                scenario.fleet.start_file or scenario.source,
                f"robot {i}",
                f"starts at {cell_label(layout, cell)}, which is no station: on a one-way floor "
                'robots start parked at stations (use [layout] floor = "two-way")',
            )
        vehicle = ET.SubElement(
            root, "vehicle", id=vehicle_id(i), type=VTYPE_ID, depart="0", departPos="stop"
        )
        link = int(layout.link_of[station.access])
        ET.SubElement(vehicle, "route", edges=edge_id(link))
        ET.SubElement(vehicle, "stop", parkingArea=station.sumo_id, until=until)
    write_xml(
        root,
        path,
        f"whsumo {scenario.name}: {scenario.fleet.robots} robots parked at their start stations",
    )
