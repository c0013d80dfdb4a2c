"""The export of a two-way floor: straight passages whose lanes lie on the cell centres, every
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
from whsumo.net.twoway import (
    DEAD_END,
    parse_passage,
    passages,
    stand_passage,
    stand_pos,
    straight_on,
)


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
@pytest.mark.slow
def test_manifest_names_the_floor_and_the_net_has_a_passage_per_way_through_a_cell(
    two_way_export, two_way_net
):
    _, layout, result = two_way_export
    manifest = json.loads((result.directory / MANIFEST_FILE).read_text())
    assert manifest["floor"] == "two-way"
    assert result.netconvert_warnings == ()
    # a passage per direction with a neighbour behind or ahead: 4 in each of the 12 corners,
    # T and cross cells, 2 in each of the 26 cells of a straight aisle
    assert layout.n_cells == 38
    assert result.edges == len(passages(layout)) == 12 * 4 + 26 * 2
    assert {parse_passage(e.getID())[0] for e in two_way_net.getEdges()} == set(
        range(layout.n_cells)
    )


@pytest.mark.sumo
@pytest.mark.slow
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
@pytest.mark.slow
def test_a_passage_leads_straight_on_into_the_neighbour_ahead(two_way_export, two_way_net):
    _, layout, _ = two_way_export
    for edge in two_way_net.getEdges():
        cell, entry, exit_ = parse_passage(edge.getID())
        outgoing = list(edge.getOutgoing())
        if exit_ < 0:  # a wall ahead: a robot stops and turns there
            assert outgoing == []
            continue
        (out,) = outgoing
        nxt, from_cell, further = parse_passage(out.getID())
        assert (nxt, from_cell) == (exit_, cell)
        if further >= 0:  # in a straight line: the three cells share a row or a column
            xs = {int(layout.x[c]) for c in (cell, nxt, further)}
            ys = {int(layout.y[c]) for c in (cell, nxt, further)}
            assert len(xs) == 1 or len(ys) == 1


@pytest.mark.sumo
@pytest.mark.slow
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
@pytest.mark.slow
def test_sumo_loads_the_export_and_runs(two_way_export):
    done = run_sumo(two_way_export[2].sumocfg, "--end", "5")
    assert done.returncode == 0, done.stderr
    assert "Error" not in done.stderr


def test_a_standing_robot_faces_its_next_cell_and_drives_straight_on():
    layout = two_way_layout(SMALL_ROWS)
    corner = cell_of(layout, 0, 0)  # neighbours: right (0:1) and below (1:0); walls left, up
    right, below = cell_of(layout, 0, 1), cell_of(layout, 1, 0)
    assert stand_passage(layout, corner, right) == (DEAD_END, right)
    assert stand_passage(layout, corner, below) == (DEAD_END, below)
    assert straight_on(layout, corner, right) == (right, DEAD_END)  # coming in from the right
    middle = cell_of(layout, 0, 1)
    assert straight_on(layout, middle, corner) == (corner, cell_of(layout, 0, 2))


def test_an_isolated_cell_is_refused_in_one_line(tmp_path):
    layout = two_way_layout(["..@.", "@@@@", "...."])
    with pytest.raises(InputError, match="has no neighbour"):
        export_scenario(two_way_scenario(1), tmp_path / "out", layout=layout)
    assert not (tmp_path / "out").exists()
