"""The .sumocfg that ties an export together, and the sumo-gui settings file.

The configuration keeps the method's rules: teleporting off, collisions checked at junctions too
and only reported (a collision is a result, never hidden by removing vehicles), only physical
contact counts as a collision, the scenario's step length and seed, and a finite end.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from whsumo.config import Scenario
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.net.xmlio import num, template, write_xml

GUI_TEMPLATE = "gui-settings.xml"
# At zoom 100 sumo-gui shows the network's boundary grown by about 4 m on every side (each
# junction's box is grown by 2 m, and the view adds its own margin): measured on floors of 5, 10
# and 30 m. On a 5 m lab floor that margin is most of the window, hence a computed zoom.
GUI_MARGIN_M = 4.0
FIT_PADDING = 1.04  # the floor fills 1/1.04 of the window's tighter side
# sumo-gui fits its view box into the window, whose shape the export cannot know: the zoom is
# chosen for a landscape drawing area of this width / height (wider ones show all the floor
# too; on narrower ones a wide floor's sides are cut).
WINDOW_ASPECT = 1.5


def sumo_seed(seed: int) -> int:
    """SUMO's --seed for a scenario seed: derived, not copied (SUMO takes a 32-bit signed int;
    sweep seeds go up to 2**32 and scenario seeds to 2**63), the same for the same seed."""
    return int(np.random.SeedSequence(seed).generate_state(1)[0]) & 0x7FFFFFFF


def end_time_s(scenario: Scenario) -> float:
    """The end of a run: the scenario's step budget in seconds."""
    return scenario.sim.max_steps * scenario.sim.control_step_s


def write_sumocfg(
    scenario: Scenario, path: Path, *, net: str, additionals: list[str], routes: str, gui: str
) -> None:
    """`<name>.sumocfg` naming the other files (relative, so the folder can move)."""
    root = ET.Element("configuration")
    sections = {
        "input": [
            ("net-file", net),
            ("additional-files", ",".join(additionals)),
            ("route-files", routes),
        ],
        "time": [
            ("begin", "0"),
            ("end", num(end_time_s(scenario))),
            ("step-length", num(scenario.sim.step_length_s)),
        ],
        "processing": [
            ("time-to-teleport", "-1"),
            ("collision.check-junctions", "true"),
            ("collision.action", "warn"),
            ("collision.mingap-factor", "0"),
        ],
        "random_number": [("seed", str(sumo_seed(scenario.seed)))],
        "report": [("no-step-log", "true")],
        "gui_only": [("gui-settings-file", gui)],
    }
    for name, options in sections.items():
        section = ET.SubElement(root, name)
        for option, value in options:
            ET.SubElement(section, option, value=value)
    write_xml(
        root,
        path,
        f"whsumo {scenario.name}: sumo-gui -c {path.name} shows the floor and the fleet parked "
        "at its start stations; whsumo replay RUN_DIR plays a run in sumo-gui",
    )


def fit_zoom(layout: Layout) -> float:
    """sumo-gui's zoom (percent) that fits the floor in a window of WINDOW_ASPECT or wider.

    Zoom 100 shows the road network's bounding box grown by GUI_MARGIN_M, fitted into the
    window; zoom z shrinks that box by z / 100. In a window of aspect A a box (w, h) shows a
    height of max(h, w / A), so z is that height at zoom 100 over the height the padded floor
    needs.
    """
    road = np.flatnonzero(np.asarray(layout.kind) != CellKind.BAY)
    if road.size == 0:
        return 100.0
    xs, ys = layout.x[road], layout.y[road]
    road_w = float(xs.max() - xs.min() + 1) * layout.cell_m
    road_h = float(ys.max() - ys.min() + 1) * layout.cell_m
    width, height = layout.floor_m
    shown = max(road_h + 2 * GUI_MARGIN_M, (road_w + 2 * GUI_MARGIN_M) / WINDOW_ASPECT)
    needed = FIT_PADDING * max(height, width / WINDOW_ASPECT)
    return 100.0 * shown / needed


def write_gui_settings(
    layout: Layout, path: Path, snapshot: tuple[float, str] | None = None
) -> None:
    """sumo-gui settings: the template with the viewport fitted to the floor; `snapshot`
    (time, png file) makes sumo-gui save a picture, for tests and figures."""
    root = template(GUI_TEMPLATE)
    width, height = layout.floor_m
    viewport = root.find("viewport")
    if viewport is None:
        viewport = ET.SubElement(root, "viewport")
    viewport.set("x", num(width / 2))
    viewport.set("y", num(height / 2))
    viewport.set("zoom", num(round(fit_zoom(layout), 1)))
    if snapshot is not None:
        ET.SubElement(root, "snapshot", time=num(snapshot[0]), file=snapshot[1])
    write_xml(root, path, f"whsumo {layout.name}: sumo-gui view settings")
