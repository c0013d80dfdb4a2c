"""Each criterion on hand-made floors: a small valid one, then one broken thing at a time.

The base floor is two junctions (2 cells each) joined by a two-way street of two cells per lane,
with bays above and below (y up):

    y=3        S1  S2            robot, robot
    y=2   J0b  W1  W2  J1b       westbound lane  W2 -> W1
    y=1   J0a  E1  E2  J1a       eastbound lane  E1 -> E2
    y=0        S3  S4            task, working

Sector 0 = J0, E1, W1 and their bays; sector 1 = J1, E2, W2 and theirs.
"""

from __future__ import annotations

import copy
from typing import Any

import pytest

from whsumo.config import parse_scenario
from whsumo.errors import CriterionError
from whsumo.layout import CRITERIA, CellKind, Junction, Layout, Station, validate_layout
from whsumo.layout.criteria import (
    check_all,
    check_c1,
    check_c2,
    check_entry_to_exit,
    check_one_intersection,
    check_single_entryway,
)

L, J, B = CellKind.LANE, CellKind.JUNCTION, CellKind.BAY

BASE: dict[str, Any] = {
    "cells": {
        "J0a": (0, 1, J),
        "J0b": (0, 2, J),
        "J1a": (3, 1, J),
        "J1b": (3, 2, J),
        "E1": (1, 1, L),
        "E2": (2, 1, L),
        "W1": (1, 2, L),
        "W2": (2, 2, L),
        "S1": (1, 3, B),
        "S2": (2, 3, B),
        "S3": (1, 0, B),
        "S4": (2, 0, B),
    },
    "moves": [
        ("J0a", "J0b"),
        ("J0b", "J0a"),
        ("J1a", "J1b"),
        ("J1b", "J1a"),
        ("J0a", "E1"),
        ("E1", "E2"),
        ("E2", "J1a"),
        ("J1b", "W2"),
        ("W2", "W1"),
        ("W1", "J0b"),
    ],
    # name: (kind, access cell); the bay cell has the station's name
    "stations": {
        "S1": ("robot", "W1"),
        "S2": ("robot", "W2"),
        "S3": ("task", "E1"),
        "S4": ("working", "E2"),
    },
    "junctions": [("J0a", "J0b"), ("J1a", "J1b")],
    "sector": {
        "J0a": 0,
        "J0b": 0,
        "E1": 0,
        "W1": 0,
        "S1": 0,
        "S3": 0,
        "J1a": 1,
        "J1b": 1,
        "E2": 1,
        "W2": 1,
        "S2": 1,
        "S4": 1,
    },
}


def spec() -> dict[str, Any]:
    return copy.deepcopy(BASE)


def make(floor: dict[str, Any]) -> Layout:
    """A Layout from named cells; bays get two-way moves to their access cell."""
    names = list(floor["cells"])
    index = {name: i for i, name in enumerate(names)}
    xy = [floor["cells"][n][:2] for n in names]
    kinds = [floor["cells"][n][2] for n in names]
    moves = [(index[a], index[b]) for a, b in floor["moves"]]
    stations = []
    counters: dict[str, int] = {}
    for name, (kind, access) in floor["stations"].items():
        moves += [(index[access], index[name]), (index[name], index[access])]
        stations.append(
            Station(name, kind, counters.get(kind, 0), name, index[name], index[access])
        )
        counters[kind] = counters.get(kind, 0) + 1
    junctions = []
    for i, cells in enumerate(floor["junctions"]):
        ids = tuple(index[c] for c in cells)
        centre = (
            sum(xy[c][0] + 0.5 for c in ids) / len(ids),
            sum(xy[c][1] + 0.5 for c in ids) / len(ids),
        )
        junctions.append(Junction(i, ids, centre))
    width = max(x for x, _ in xy) + 1
    height = max(y for _, y in xy) + 1
    return Layout(
        cell_m=1.0,
        size_cells=(width, height),
        xy=xy,
        kinds=kinds,
        moves=moves,
        stations=stations,
        junctions=junctions,
        links=[],
        sector_of=[floor["sector"][n] for n in names],
        name="hand",
    )


def failed(layout: Layout, robots: int = 2) -> dict[str, str]:
    return {c.name: c.reason for c in check_all(layout, robots) if not c.ok}


def test_base_floor_meets_every_criterion() -> None:
    layout = make(spec())
    assert failed(layout) == {}
    assert len(layout.sectors) == 2
    assert [len(s.entryways) for s in layout.sectors] == [1, 1]
    graph = layout.sector_graph()
    assert sorted(graph.edges) == [(0, 1), (1, 0)]
    assert graph[0][1]["distance"] == pytest.approx(3.0)


def test_c1_too_few_robot_stations() -> None:
    layout = make(spec())
    assert check_c1(layout, 2).ok
    check = check_c1(layout, 3)
    assert not check.ok
    assert check.reason == "3 robots (fleet.robots) but only 2 robot stations"
    assert set(failed(layout, robots=3)) == {"C1"}


def test_validate_layout_raises_the_first_failed_criterion() -> None:
    scenario = parse_scenario({"name": "hand", "fleet": {"robots": 3}}, source="hand.toml")
    with pytest.raises(CriterionError) as info:
        validate_layout(make(spec()), scenario)
    assert info.value.criterion == "C1"
    assert str(info.value).startswith("hand.toml: C1: 3 robots")
    ok = parse_scenario({"name": "hand", "fleet": {"robots": 2}})
    assert [c.name for c in validate_layout(make(spec()), ok)] == list(CRITERIA)


def test_c2_bay_behind_a_bay() -> None:
    floor = spec()
    floor["cells"]["S5"] = (1, 4, B)
    floor["stations"]["S5"] = ("task", "S1")  # reached only through S1
    floor["sector"]["S5"] = 0
    layout = make(floor)
    check = check_c2(layout)
    assert not check.ok
    assert "S5" in check.reason
    assert set(failed(layout)) == {"C2"}


def test_c2_lane_running_through_a_station() -> None:
    floor = spec()
    # E2 becomes a station on the through lane: S4 behind it and J1 beyond it are cut off.
    floor["stations"]["E2"] = ("task", "E1")
    floor["moves"].remove(("E1", "E2"))
    layout = make(floor)
    check = check_c2(layout)
    assert not check.ok
    assert "passing another station" in check.reason


def test_c2_disconnected_road() -> None:
    floor = spec()
    # A second, identical floor 10 cells to the right with its own two sectors and no road
    # between the two: every other criterion still holds.
    for name, (x, y, kind) in BASE["cells"].items():
        floor["cells"][name + "'"] = (x + 10, y, kind)
        floor["sector"][name + "'"] = BASE["sector"][name] + 2
    floor["moves"] += [(a + "'", b + "'") for a, b in BASE["moves"]]
    floor["stations"].update({n + "'": (k, a + "'") for n, (k, a) in BASE["stations"].items()})
    floor["junctions"] += [tuple(c + "'" for c in cells) for cells in BASE["junctions"]]
    layout = make(floor)
    check = check_c2(layout)
    assert not check.ok
    assert check.reason.startswith("no path from station")
    assert set(failed(layout, robots=4)) == {"C2"}


def test_c2_one_way_break_in_the_road() -> None:
    floor = spec()
    floor["moves"].remove(("W1", "J0b"))  # the westbound lane now dead-ends at W1
    check = check_c2(make(floor))
    assert not check.ok
    assert "no path from station" in check.reason


def test_one_sector_with_two_junctions() -> None:
    floor = spec()
    floor["sector"] = {name: 0 for name in floor["sector"]}
    layout = make(floor)
    check = check_one_intersection(layout)
    assert not check.ok
    assert check.reason == "sector 0 holds 2 intersections"
    assert set(failed(layout)) == {"sector_one_intersection"}


def test_sector_without_a_junction() -> None:
    floor = spec()
    for name in ("E2", "W2", "S2", "S4"):
        floor["sector"][name] = 2
    check = check_one_intersection(make(floor))
    assert not check.ok
    assert check.reason == "sector 2 holds 0 intersections"


def test_junction_split_across_sectors() -> None:
    floor = spec()
    floor["sector"]["J1b"] = 0
    check = check_one_intersection(make(floor))
    assert not check.ok
    assert "split across sectors [0, 1]" in check.reason


def test_two_entryways_from_one_sector_into_another() -> None:
    floor = spec()
    # A second eastbound lane on the bottom row, in place of the bays S3 and S4.
    for name in ("S3", "S4"):
        del floor["cells"][name], floor["stations"][name], floor["sector"][name]
    floor["cells"].update({"J0c": (0, 0, J), "J1c": (3, 0, J), "F1": (1, 0, L), "F2": (2, 0, L)})
    floor["sector"].update({"J0c": 0, "F1": 0, "J1c": 1, "F2": 1})
    floor["moves"] += [
        ("J0c", "J0a"),
        ("J0a", "J0c"),
        ("J1c", "J1a"),
        ("J1a", "J1c"),
        ("J0c", "F1"),
        ("F1", "F2"),
        ("F2", "J1c"),
    ]
    floor["junctions"] = [("J0a", "J0b", "J0c"), ("J1a", "J1b", "J1c")]
    layout = make(floor)
    check = check_single_entryway(layout)
    assert not check.ok
    assert check.reason == "2 entryways from sector 0 into sector 1"
    assert set(failed(layout)) == {"sector_single_entryway"}


def test_one_way_connection_between_sectors() -> None:
    floor = spec()
    # The westbound lane no longer crosses from sector 1 into sector 0: one way only.
    floor["moves"].remove(("W2", "W1"))
    check = check_single_entryway(make(floor))
    assert not check.ok
    assert check.reason == "sector 0 leads into sector 1 but no entryway leads back"


def test_entry_cannot_reach_exit_without_passing_a_bay() -> None:
    floor = spec()
    # Sector 1's junction is cut in two: its entry half (J1a) reaches its exit half (J1b) only
    # through a bay.
    floor["moves"].remove(("J1a", "J1b"))
    floor["moves"].remove(("J1b", "J1a"))
    floor["cells"]["S6"] = (4, 1, B)
    floor["stations"]["S6"] = ("robot", "J1a")
    floor["moves"].append(("S6", "J1b"))
    floor["sector"]["S6"] = 1
    layout = make(floor)
    check = check_entry_to_exit(layout)
    assert not check.ok
    assert check.reason.startswith("sector 1: entryway cell")
    assert "without passing a station" in check.reason


def test_entryway_that_is_a_bay() -> None:
    floor = spec()
    floor["sector"]["S3"] = 1  # S3's lane E1 is in sector 0, so the move into S3 crosses over
    layout = make(floor)
    assert layout.sector_of[layout.station_by_name["S3"].cell] == 1
    check = check_entry_to_exit(layout)
    assert not check.ok
    # Sector 1 now has a bay as entry- and exit-way; whichever is met first is reported.
    assert check.reason.startswith("sector 1: ")
    assert "station" in check.reason
