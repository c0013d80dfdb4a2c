"""The export of a two-way floor: a passage network whose lanes lie on the cell centres, every
cell a place a robot can stand, robots starting on their cells, loadable by sumo."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from exporthelp import run_sumo
from twowayhelp import SMALL_ROWS, SMALL_STATIONS, cell_of, two_way_layout, two_way_scenario

from whsumo.errors import InputError
from whsumo.layout import start_stations
from whsumo.net import export_scenario
from whsumo.net.export import MANIFEST_FILE
from whsumo.net.twoway import parse_passage, passages, stand_passage, stand_pos


@pytest.fixture(scope="module")
def two_way_export(tmp_path_factory):
    layout = two_way_layout(SMALL_ROWS, stations=SMALL_STATIONS)
    scenario = two_way_scenario(3)
    result = export_scenario(scenario, tmp_path_factory.mktemp("twoway") / "out", layout=layout)
    return scenario, layout, result


@pytest.fixture(scope="module")
def two_way_net(two_way_export):
    import sumolib

    return sumolib.net.readNet(str(two_way_export[2].net_file))


@pytest.mark.sumo
def test_manifest_names_the_floor_and_the_net_has_a_passage_per_way_through_a_cell(
    two_way_export, two_way_net
):
    _, layout, result = two_way_export
    manifest = json.loads((result.directory / MANIFEST_FILE).read_text())
    assert manifest["floor"] == "two-way"
    assert result.netconvert_warnings == ()
    # a cell with d neighbours has d*(d-1) passages (a dead end 2): of the 38 cells, 2 have 4
    # neighbours, 6 have 3 and 30 have 2
    assert layout.n_cells == 38
    assert result.edges == len(passages(layout)) == 2 * 12 + 6 * 6 + 30 * 2
    assert {parse_passage(e.getID())[0] for e in two_way_net.getEdges()} == set(
        range(layout.n_cells)
    )


@pytest.mark.sumo
def test_every_passage_runs_side_centre_side_one_cell_long(two_way_export, two_way_net):
    from sumolib.geomhelper import distancePointToPolygon, polygonOffsetWithMinimumDistanceToPoint

    _, layout, _ = two_way_export
    for edge in two_way_net.getEdges():
        cell, entry, _ = parse_passage(edge.getID())
        lane = edge.getLane(0)
        assert lane.getLength() == pytest.approx(layout.cell_m)
        shape, centre = lane.getShape(), layout.centre_m(cell)
        # through the cell's centre, half a cell along: a robot stands there on any passage
        assert distancePointToPolygon(centre, shape) < 1e-3
        assert polygonOffsetWithMinimumDistanceToPoint(centre, shape) == pytest.approx(0.5)
        if entry >= 0:  # from the side shared with the cell it comes from
            ex, ey = layout.centre_m(entry)
            assert shape[0] == pytest.approx(((centre[0] + ex) / 2, (centre[1] + ey) / 2))


@pytest.mark.sumo
def test_passages_connect_only_into_the_neighbour_they_lead_to(two_way_net):
    for edge in two_way_net.getEdges():
        cell, _, exit_ = parse_passage(edge.getID())
        for out in edge.getOutgoing():
            nxt, entry, _ = parse_passage(out.getID())
            assert (nxt, entry) == (exit_, cell)


@pytest.mark.sumo
def test_robots_start_stopped_on_their_cells_centre(two_way_export):
    scenario, layout, result = two_way_export
    routes = ET.parse(result.directory / f"{scenario.name}.rou.xml").getroot()
    starts = start_stations(layout, scenario)
    vehicles = routes.findall("vehicle")
    assert len(vehicles) == scenario.fleet.robots
    for vehicle, station in zip(vehicles, starts, strict=True):
        stop = vehicle.find("stop")
        cell, _, _ = parse_passage(stop.get("lane").rsplit("_", 1)[0])
        assert cell == station.cell
        assert float(stop.get("endPos")) == pytest.approx(stand_pos(1.0, 0.8))


@pytest.mark.sumo
def test_sumo_loads_the_export_and_runs(two_way_export):
    done = run_sumo(two_way_export[2].sumocfg, "--end", "5")
    assert done.returncode == 0, done.stderr
    assert "Error" not in done.stderr


def test_stand_passage_prefers_the_straight_way_and_faces_where_asked():
    layout = two_way_layout(SMALL_ROWS)
    corner = cell_of(layout, 0, 0)  # neighbours: right (0:1) and below (1:0)
    right, below = cell_of(layout, 0, 1), cell_of(layout, 1, 0)
    assert stand_passage(layout, corner, right) == (below, right)
    middle = cell_of(layout, 0, 1)  # a straight aisle cell
    entry, exit_ = stand_passage(layout, middle, corner)
    assert exit_ == corner and entry == cell_of(layout, 0, 2)


def test_an_isolated_cell_is_refused_in_one_line(tmp_path):
    layout = two_way_layout(["..@.", "@@@@", "...."])
    with pytest.raises(InputError, match="have no neighbour"):
        export_scenario(two_way_scenario(1), tmp_path / "out", layout=layout)
    assert not (tmp_path / "out").exists()
