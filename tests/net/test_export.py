"""The exported net matches the floor: one edge per link, one junction per layout junction,
exact lane geometry, every turn, stations at their access cells, sectors outlined."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from exporthelp import run_sumo, small_grid

from whsumo.layout import build_layout
from whsumo.layout.model import CellKind
from whsumo.net import (
    cell_map,
    edge_id,
    lane_id,
    node_id,
    read_cell_map,
    sector_poly_id,
    start_stations,
    vehicle_id,
)
from whsumo.net.additional import (
    SECTOR_LAYER,
    STATION_COLORS,
    STATION_LAYER,
    cell_outline,
    sector_line_m,
    station_poly_id,
)
from whsumo.net.export import MANIFEST_FILE
from whsumo.net.sumocfg import sumo_seed


def _additional(result):
    return ET.parse(result.sumocfg.with_suffix("").with_suffix(".add.xml")).getroot()


@pytest.mark.sumo
def test_one_edge_per_link_and_one_junction_per_layout_junction(exported, exported_net):
    _, layout, result = exported
    net = exported_net
    plain_edges = [e for e in net.getEdges() if e.getFunction() != "internal"]
    assert result.edges == len(layout.links) == len(plain_edges)
    assert result.junctions == len(layout.junctions) == len(net.getNodes())
    for link in layout.links:
        edge = net.getEdge(edge_id(link.id))
        assert edge.getFromNode().getID() == node_id(link.from_junction)
        assert edge.getToNode().getID() == node_id(link.to_junction)
        assert edge.getLaneNumber() == 1
        assert edge.getLane(0).getWidth() == pytest.approx(layout.cell_m)
    for junction in layout.junctions:
        assert net.getNode(node_id(junction.id)).getCoord() == pytest.approx(junction.centre)


@pytest.mark.sumo
def test_lanes_cover_exactly_their_cells(exported, exported_net):
    """netconvert cuts each lane at the junction's edge: the lane is its cells, end to end."""
    _, layout, _ = exported
    c = layout.cell_m
    for link in layout.links:
        lane = exported_net.getLane(lane_id(link.id))
        assert lane.getLength() == pytest.approx(len(link.cells) * c, abs=1e-3)
        first, last = layout.centre_m(link.cells[0]), layout.centre_m(link.cells[-1])
        start, end = lane.getShape()[0], lane.getShape()[-1]
        # The lane starts half a cell before its first cell centre, on the same row/column.
        direction = (
            (last[0] - first[0]) / max(len(link.cells) - 1, 1),
            (last[1] - first[1]) / max(len(link.cells) - 1, 1),
        )
        assert start[0] == pytest.approx(
            first[0] - direction[0] / 2 if len(link.cells) > 1 else start[0], abs=1e-3
        )
        assert abs(start[0] - first[0]) + abs(start[1] - first[1]) == pytest.approx(c / 2, abs=1e-3)
        assert abs(end[0] - last[0]) + abs(end[1] - last[1]) == pytest.approx(c / 2, abs=1e-3)


@pytest.mark.sumo
def test_junction_shape_is_its_two_by_two_cells(exported, exported_net):
    _, layout, _ = exported
    c = layout.cell_m
    for junction in layout.junctions:
        shape = exported_net.getNode(node_id(junction.id)).getShape()
        xs, ys = [p[0] for p in shape], [p[1] for p in shape]
        cx, cy = junction.centre
        assert (min(xs), max(xs)) == pytest.approx((cx - c, cx + c), abs=1e-3)
        assert (min(ys), max(ys)) == pytest.approx((cy - c, cy + c), abs=1e-3)


@pytest.mark.sumo
def test_every_turn_and_the_u_turn_exist(exported, exported_net):
    _, layout, _ = exported
    for link in layout.links:
        edge = exported_net.getEdge(edge_id(link.id))
        reachable = {e.getID() for e in edge.getOutgoing()}
        expected = {
            edge_id(other.id) for other in layout.links if other.from_junction == link.to_junction
        }
        assert reachable == expected
        assert any(
            e.getToNode().getID() == node_id(link.from_junction) for e in edge.getOutgoing()
        )  # the U-turn back along the street


@pytest.mark.sumo
def test_netconvert_reports_no_warnings(exported):
    assert exported[2].netconvert_warnings == ()


@pytest.mark.sumo
def test_every_station_is_an_off_road_parking_area_at_its_access_cell(exported, exported_net):
    from sumolib.geomhelper import polygonOffsetWithMinimumDistanceToPoint

    _, layout, result = exported
    areas = {a.get("id"): a for a in _additional(result).iter("parkingArea")}
    assert len(areas) == len(layout.stations) == result.stations
    for station in layout.stations:
        area = areas[station.sumo_id]
        assert station.sumo_id.startswith(f"{station.kind}_")
        assert area.get("name") == station.name
        assert area.get("onRoad") == "false" and area.get("roadsideCapacity") == "1"
        link = int(layout.link_of[station.access])
        assert area.get("lane") == lane_id(link)
        lane = exported_net.getLane(area.get("lane"))
        expected = polygonOffsetWithMinimumDistanceToPoint(
            layout.centre_m(station.access), lane.getShape()
        )
        centre = 0.5 * (float(area.get("startPos")) + float(area.get("endPos")))
        assert abs(centre - expected) <= layout.cell_m / 2


@pytest.mark.sumo
def test_sector_polygons_outline_their_cells(exported):
    _, layout, result = exported
    polys = {p.get("id"): p for p in _additional(result).iter("poly") if p.get("type") == "sector"}
    assert len(polys) == len(layout.sectors) == result.sectors
    for sector in layout.sectors:
        poly = polys[sector_poly_id(sector.id)]
        assert poly.get("type") == "sector" and poly.get("fill") == "false"
        assert int(poly.get("layer")) > 0  # above the roads: outlines show everywhere
        points = [tuple(map(float, p.split(","))) for p in poly.get("shape").split()]
        area = 0.5 * abs(
            sum(ax * by - bx * ay for (ax, ay), (bx, by) in zip(points, points[1:], strict=False))
        )
        assert area == pytest.approx(len(sector.cells) * layout.cell_m**2)


@pytest.mark.sumo
def test_every_bay_has_a_square_in_its_kinds_colour(exported):
    _, layout, result = exported
    polys = {p.get("id"): p for p in _additional(result).iter("poly")}
    assert len({STATION_COLORS[k] for k in STATION_COLORS}) == 3
    for station in layout.stations:
        poly = polys[station_poly_id(station.sumo_id)]
        assert poly.get("type") == f"station_{station.kind}" and poly.get("fill") == "true"
        assert poly.get("color") == STATION_COLORS[station.kind]
        points = [tuple(map(float, p.split(","))) for p in poly.get("shape").split()]
        xs, ys = zip(*points, strict=True)
        cx, cy = layout.centre_m(station.cell)
        assert (min(xs) + max(xs)) / 2 == pytest.approx(cx)
        assert (min(ys) + max(ys)) / 2 == pytest.approx(cy)
        assert layout.cell_m * 0.8 < max(xs) - min(xs) < layout.cell_m
    # bays over the parkingAreas (sumo-gui depth ~106), sector outlines over the roads, both
    # under the vehicles (depth 300 and more)
    assert 106 < int(SECTOR_LAYER) < int(STATION_LAYER) < 300


def test_sector_outlines_stay_visible_on_the_whole_paper_floor(paper_scenario):
    layout = build_layout(paper_scenario)
    pixels_per_m = 1000 / max(layout.floor_m)  # the floor across a 1000-pixel window
    assert sector_line_m(layout) * pixels_per_m >= 1.5
    assert sector_line_m(layout) <= 0.5 * layout.cell_m  # and still thinner than a lane


def test_cell_outline_of_an_l_shape():
    ring = cell_outline([(0, 0), (1, 0), (0, 1)])
    assert ring[0] == ring[-1]
    assert sorted(set(ring)) == sorted({(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)})


@pytest.mark.sumo
def test_cell_map_file_matches_the_function_and_lookups(exported, exported_net):
    _, layout, result = exported
    import sumolib

    plain_net = sumolib.net.readNet(str(result.net_file))
    cells = cell_map(layout, plain_net)
    assert read_cell_map(result.cellmap_file).places == cells.places
    assert len(cells) == layout.n_cells
    for cell in range(layout.n_cells):
        place = cells[cell]
        kind = CellKind(int(layout.kind[cell]))
        if kind == CellKind.LANE:
            assert place.lane == lane_id(int(layout.link_of[cell]))
            assert place.end - place.start == pytest.approx(layout.cell_m, abs=1e-3)
            assert cells.cell_at(place.lane, place.centre) == cell
        elif kind == CellKind.JUNCTION:
            assert place.junction.startswith("j")
        else:
            station = layout.station_at_cell[cell]
            assert place.parking_area == station.sumo_id
    for link in layout.links:
        assert cells.lane_cells(lane_id(link.id)) == list(link.cells)


def test_start_stations_spread_and_named(lab_scenario):
    from whsumo.layout import build_layout

    layout = build_layout(lab_scenario)
    named = start_stations(layout, lab_scenario)
    assert [s.name for s in named] == list(lab_scenario.fleet.start)
    spread = small_grid().with_overrides(fleet={"robots": 3, "start": "spread"})
    layout = build_layout(spread)
    pool = sorted(layout.stations_of_kind("robot"), key=lambda s: s.index)
    assert [s.index for s in start_stations(layout, spread)] == [
        (i * len(pool)) // 3 for i in range(3)
    ]


@pytest.mark.sumo
def test_routes_park_one_vehicle_per_robot(exported):
    scenario, layout, result = exported
    routes = ET.parse(result.sumocfg.with_suffix("").with_suffix(".rou.xml")).getroot()
    vehicles = routes.findall("vehicle")
    starts = start_stations(layout, scenario)
    assert [v.get("id") for v in vehicles] == [vehicle_id(i) for i in range(len(starts))]
    for vehicle, station in zip(vehicles, starts, strict=True):
        assert vehicle.get("depart") == "0"
        stop = vehicle.find("stop")
        assert stop.get("parkingArea") == station.sumo_id
        assert float(stop.get("until")) > scenario.sim.max_steps * scenario.sim.control_step_s


@pytest.mark.sumo
def test_sumocfg_keeps_the_rules(exported):
    scenario, _, result = exported
    root = ET.parse(result.sumocfg).getroot()
    options = {el.tag: el.get("value") for section in root for el in section}
    assert options["time-to-teleport"] == "-1"
    assert options["collision.check-junctions"] == "true"
    assert float(options["step-length"]) == scenario.sim.step_length_s
    assert options["seed"] == str(sumo_seed(scenario.seed))  # SUMO's seed: a 31-bit int
    assert float(options["end"]) == scenario.sim.max_steps * scenario.sim.control_step_s
    for name in (
        options["net-file"],
        options["route-files"],
        options["gui-settings-file"],
        *options["additional-files"].split(","),
    ):
        assert (result.directory / name).is_file()
    manifest = json.loads((result.directory / MANIFEST_FILE).read_text())
    assert manifest["edges"] == result.edges and manifest["scenario"] == scenario.name


@pytest.mark.sumo
def test_vtype_follows_the_scenario(exported):
    scenario, layout, result = exported
    vtype = ET.parse(result.sumocfg.with_suffix("").with_suffix(".vtype.xml")).find("vType")
    assert float(vtype.get("maxSpeed")) == scenario.robot.max_speed
    assert float(vtype.get("decel")) == scenario.robot.decel
    assert float(vtype.get("tau")) >= scenario.sim.step_length_s
    assert vtype.get("sigma") == "0" and vtype.get("speedDev") == "0"
    assert float(vtype.get("minGap")) + scenario.robot.length_m < layout.cell_m


@pytest.mark.sumo
def test_sumo_runs_to_the_end_with_robots_parked_in_their_bays(exported, tmp_path):
    scenario, layout, result = exported
    fcd = tmp_path / "fcd.xml"
    done = run_sumo(result.sumocfg, "--end", "20", "--fcd-output", str(fcd))
    assert done.returncode == 0, done.stderr
    assert "Warning" not in done.stderr and "Error" not in done.stderr, done.stderr
    last = ET.parse(fcd).getroot().findall("timestep")[-1]
    assert float(last.get("time")) == pytest.approx(20 - scenario.sim.step_length_s)
    positions = {v.get("id"): (float(v.get("x")), float(v.get("y"))) for v in last}
    starts = start_stations(layout, scenario)
    assert len(positions) == len(starts)
    for i, station in enumerate(starts):
        x, y = positions[vehicle_id(i)]
        bx, by = layout.centre_m(station.cell)
        # Parked off the lane: the robot stands in its bay cell, not on the access lane.
        assert (
            abs(x - bx) <= layout.cell_m
            and abs(y - by) <= layout.cell_m / 2 + 1e-6
            or abs(y - by) <= layout.cell_m
            and abs(x - bx) <= layout.cell_m / 2 + 1e-6
        )
