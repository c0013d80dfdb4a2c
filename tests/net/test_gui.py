"""The export in the real sumo-gui (under Xvfb): the view fits the floor, each station kind has
its colour where its bays are, robots are drawn at their real size, sector outlines show, and a
turning robot no longer shows sumo-gui's blinkers (the lab's "two yellow hexagons")."""

from __future__ import annotations

import shutil
import struct
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from whsumo.layout import build_layout, start_stations
from whsumo.net import export_scenario, sumo_binary
from whsumo.net.additional import SECTOR_COLOR, STATION_COLORS
from whsumo.net.sumocfg import fit_zoom, write_gui_settings

WINDOW = (1000, 800)
BLINKER = (255, 204, 0)  # sumo-gui's blinker lamp colour
needs_gui = pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed")


def _rgb(text: str) -> np.ndarray:
    return np.array([int(v) for v in text.split(",")])


def _snapshot(sumocfg: Path, settings: Path, picture: Path, end: float = 2) -> np.ndarray:
    done = subprocess.run(
        [
            "xvfb-run",
            "-a",
            "-s",
            "-screen 0 1280x900x24",
            str(sumo_binary("sumo-gui")),
            "-c",
            str(sumocfg),
            "--gui-settings-file",
            str(settings),
            "--start",
            "--quit-on-end",
            "--end",
            str(end),
            "--window-size",
            f"{WINDOW[0]},{WINDOW[1]}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    from PIL import Image

    return np.asarray(Image.open(picture).convert("RGB")).astype(int)


def _matches(image: np.ndarray, colour: np.ndarray, tol: int = 8) -> np.ndarray:
    return np.all(np.abs(image - colour) <= tol, axis=2)


@pytest.fixture(scope="module")
def lab_view(lab_scenario, tmp_path_factory):
    """The lab exported and photographed by sumo-gui at t = 1 s, with its layout."""
    folder = tmp_path_factory.mktemp("gui")
    result = export_scenario(lab_scenario, folder / "lab")
    layout = build_layout(lab_scenario)
    picture = folder / "lab.png"
    settings = folder / "snapshot.gui.xml"
    write_gui_settings(layout, settings, snapshot=(1.0, str(picture)))
    return result, layout, _snapshot(result.sumocfg, settings, picture), picture


def test_gui_settings_fit_the_floor_and_hide_signs_and_blinkers(lab_scenario, tmp_path):
    layout = build_layout(lab_scenario)
    path = tmp_path / "g.xml"
    write_gui_settings(layout, path)
    root = ET.parse(path).getroot()
    viewport = root.find("viewport")
    assert float(viewport.get("x")) == pytest.approx(2.7)
    assert float(viewport.get("zoom")) == pytest.approx(fit_zoom(layout), abs=0.1)
    assert fit_zoom(layout) > 200  # a 5.4 x 4.2 m floor needs far more than zoom 100
    scheme = root.find("scheme")
    assert scheme.find("vehicles").get("showBlinker") == "0"
    assert scheme.find("vehicles").get("vehicle_exaggeration") == "1"
    assert float(scheme.find("additionals").get("add_exaggeration")) <= 0.01


@pytest.mark.sumo
@needs_gui
def test_sumo_gui_writes_a_snapshot(lab_view):
    data = lab_view[3].read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 200 and height > 200


def _component(mask: np.ndarray, x: int, y: int) -> np.ndarray:
    """The 4-connected part of `mask` that holds pixel (x, y)."""
    assert mask[y, x], "no robot at that pixel"
    part = np.zeros_like(mask)
    part[y, x] = True
    while True:
        grown = part.copy()
        grown[1:] |= part[:-1]
        grown[:-1] |= part[1:]
        grown[:, 1:] |= part[:, :-1]
        grown[:, :-1] |= part[:, 1:]
        grown &= mask
        if np.array_equal(grown, part):
            return part
        part = grown


def _floor_box(image: np.ndarray) -> tuple[int, int, int, int]:
    """Pixel box (x0, y0, x1, y1) of the sector outlines: their union is the floor's edge."""
    ys, xs = np.nonzero(_matches(image, _rgb(SECTOR_COLOR), 20))
    assert xs.size, "no sector outline in the picture"
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())


@pytest.mark.sumo
@needs_gui
def test_the_view_fits_the_floor_with_visible_sector_outlines(lab_view):
    _, layout, image, _ = lab_view
    x0, y0, x1, y1 = _floor_box(image)
    height, width = image.shape[:2]
    assert 0 < x0 and x1 < width - 1 and 0 < y0 and y1 < height - 1  # all of it in view
    fill = max((x1 - x0) / width, (y1 - y0) / height)
    assert fill > 0.85  # and it fills the window's tighter side
    ratio = ((x1 - x0) / (y1 - y0)) / (layout.floor_m[0] / layout.floor_m[1])
    assert ratio == pytest.approx(1.0, abs=0.05)  # to scale


@pytest.mark.sumo
@needs_gui
def test_each_station_kind_has_its_colour_and_parked_robots_their_size(lab_view, lab_scenario):
    _, layout, image, _ = lab_view
    x0, y0, x1, y1 = _floor_box(image)
    width_m, height_m = layout.floor_m
    px_per_m = (x1 - x0) / width_m

    def pixel(x_m: float, y_m: float) -> tuple[int, int]:
        return (int(round(x0 + x_m * px_per_m)), int(round(y1 - y_m * (y1 - y0) / height_m)))

    parked = {s.cell for s in start_stations(layout, lab_scenario)}
    seen = {kind: 0 for kind in STATION_COLORS}
    robot = _rgb("200,30,120")
    for station in layout.stations:
        x, y = pixel(*layout.centre_m(station.cell))
        colour = image[y, x]
        if station.cell in parked:
            assert np.all(np.abs(colour - robot) <= 8), (station.name, colour)
        else:
            expected = _rgb(STATION_COLORS[station.kind])
            assert np.all(np.abs(colour - expected) <= 8), (station.name, colour)
            seen[station.kind] += 1
    assert all(seen.values()), seen
    # A parked robot's blob is its real body, 0.18 x 0.14 m, not a fixed-size marker.
    station = next(s for s in layout.stations if s.cell in parked)
    x, y = pixel(*layout.centre_m(station.cell))
    blob = _component(_matches(image, robot), x, y)
    ys, xs = np.nonzero(blob)
    extent = sorted([(xs.max() - xs.min() + 1) / px_per_m, (ys.max() - ys.min() + 1) / px_per_m])
    body = sorted([lab_scenario.robot.width_m, lab_scenario.robot.length_m])
    assert extent[0] == pytest.approx(body[0], rel=0.3)
    assert extent[1] == pytest.approx(body[1], rel=0.3)


@pytest.mark.sumo
@needs_gui
def test_a_turning_robot_shows_no_blinker_hexagons(lab_view, tmp_path):
    import sumolib

    result, _, _, _ = lab_view
    folder = tmp_path / "lab"
    shutil.copytree(result.directory, folder)
    net = sumolib.net.readNet(str(result.net_file))
    routes = next(folder.glob("*.rou.xml"))
    tree = ET.parse(routes)
    for vehicle in tree.getroot().iter("vehicle"):
        route = vehicle.find("route")
        edge = net.getEdge(route.get("edges"))
        turn = next(
            c for c in edge.getOutgoing().values() for c in c if c.getDirection() in ("r", "l")
        )
        route.set("edges", f"{edge.getID()} {turn.getTo().getID()}")
        vehicle.find("stop").set("until", "1")  # leave the bay at once and turn
    tree.write(routes)
    shipped = next(folder.glob("*.gui.xml"))
    pictures = {}
    for blinkers in ("0", "1"):
        settings = ET.parse(shipped)
        if blinkers == "1":  # the control: sumo-gui's default would draw them
            settings.getroot().find("scheme/vehicles").set("showBlinker", "1")
        picture = tmp_path / f"blink{blinkers}.png"
        ET.SubElement(settings.getroot(), "snapshot", time="2", file=str(picture))
        settings.write(tmp_path / f"blink{blinkers}.gui.xml")
        pictures[blinkers] = _snapshot(
            folder / result.sumocfg.name, tmp_path / f"blink{blinkers}.gui.xml", picture, end=3
        )
    assert _matches(pictures["1"], np.array(BLINKER), 20).sum() > 100
    assert _matches(pictures["0"], np.array(BLINKER), 20).sum() == 0


@pytest.mark.sumo
@pytest.mark.slow
@needs_gui
def test_a_two_way_floor_loads_in_sumo_gui_with_its_stations_and_sector(tmp_path):
    from twowayhelp import SMALL_ROWS, SMALL_STATIONS, two_way_layout, two_way_scenario

    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    result = export_scenario(two_way_scenario(3), tmp_path / "twoway", layout=layout)
    picture, settings = tmp_path / "twoway.png", tmp_path / "snapshot.gui.xml"
    write_gui_settings(layout, settings, snapshot=(1.0, str(picture)))
    image = _snapshot(result.sumocfg, settings, picture)
    x0, y0, x1, y1 = _floor_box(image)  # the one sector's outline is the floor's edge
    ratio = ((x1 - x0) / (y1 - y0)) / (layout.floor_m[0] / layout.floor_m[1])
    assert ratio == pytest.approx(1.0, abs=0.05)
    for kind in ("task", "working"):  # two stations each: two cells' squares of colour
        cell_px = (x1 - x0) / layout.width_cells
        assert _matches(image, _rgb(STATION_COLORS[kind]), 20).sum() > 0.5 * cell_px**2
