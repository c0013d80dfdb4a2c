"""Floors read from grid maps: the floor model the planner and the export assume, the five
criteria, station rules (bays, ways through, free robot parking), lane directions drawn on the
map, the paper's generated floor written out and read back, and every broken map as one
`InputError` naming the file, the line and column or key, and the reason."""

from __future__ import annotations

from pathlib import Path

import pytest
from maphelp import DIRECTED, KIVA, SORTATION, THROUGH, assert_floor_model, map_scenario, write_map

from whsumo.config import load_scenario, parse_scenario, shipped_scenario
from whsumo.errors import CriterionError, InputError
from whsumo.layout import CRITERIA, CellKind, MapLayout, build_layout, validate_layout
from whsumo.layout.criteria import check_all
from whsumo.layout.mapgen import floor_map, kiva_map


def floor(tmp_path: Path, text: str, robots: int = 4, **layout) -> MapLayout:
    return build_layout(map_scenario(write_map(tmp_path, text), robots=robots, **layout))


def counts(layout) -> dict[str, int]:
    return {k: len(layout.stations_of_kind(k)) for k in ("robot", "task", "working")}


@pytest.mark.parametrize("lanes", [1, 2])
def test_kiva_style_floor(tmp_path: Path, lanes: int) -> None:
    layout = floor(tmp_path, KIVA, robots=12, lanes_per_cell=lanes)
    assert isinstance(layout, MapLayout)
    text = KIVA.splitlines()[4:]
    assert counts(layout) == {
        "robot": sum(r.count("r") for r in text),
        "task": sum(r.count("e") for r in text),
        "working": sum(r.count("w") for r in text),
    }
    assert_floor_model(layout)
    assert all(c.ok for c in check_all(layout, 12)), check_all(layout, 12)
    assert layout.dropped == ()
    # stations are named by their map position and sit in the area of their symbol
    station = layout.station_by_name["1:2"]
    assert (station.kind, station.area) == ("robot", "r")
    assert layout.map_position(station.cell) == (1, 2)
    if lanes == 1:
        assert all(len(j.cells) == 1 for j in layout.junctions)  # one-cell crossings
        assert layout.cell_m == 1.0 and layout.n_cells == sum(
            r.count(".") + r.count("r") + r.count("e") + r.count("w") for r in text
        )
    else:
        assert all(len(j.cells) == 4 for j in layout.junctions)  # 2 x 2 roundabouts
        assert layout.cell_m == 0.5


def test_one_way_floor_alternates_parallel_aisles(tmp_path: Path) -> None:
    layout = floor(tmp_path, KIVA, robots=12)
    heading = {}
    for link in layout.links:
        a, b = link.cells[0], link.cells[-1]
        row_a, row_b = layout.map_position(a)[0], layout.map_position(b)[0]
        if row_a == row_b and len(link.cells) > 2:
            heading.setdefault(row_a, set()).add(int(layout.x[b]) > int(layout.x[a]))
    inner = sorted(heading)[1:-1]  # the outer rows may be turned by the repair
    assert all(len(heading[r]) == 1 for r in inner)
    assert [heading[r] for r in inner] == [{True}, {False}] * (len(inner) // 2) + [{True}] * (
        len(inner) % 2
    ) or [heading[r] for r in inner] == [{False}, {True}] * (len(inner) // 2) + [{False}] * (
        len(inner) % 2
    )


@pytest.mark.parametrize("lanes", [1, 2])
def test_open_sortation_floor_with_free_parking(tmp_path: Path, lanes: int) -> None:
    layout = floor(tmp_path, SORTATION, robots=10, lanes_per_cell=lanes, robot_stations="free")
    found = counts(layout)
    assert found["task"] == SORTATION.count("S") and found["working"] == SORTATION.count("E")
    assert found["robot"] >= 10
    assert {s.area for s in layout.stations_of_kind("robot")} == {"free"}
    assert_floor_model(layout)
    assert all(c.ok for c in check_all(layout, 10)), check_all(layout, 10)
    assert layout.unused  # open floor between lanes


def test_free_parking_is_needed_without_robot_homes(tmp_path: Path) -> None:
    with pytest.raises(InputError) as info:
        floor(tmp_path, SORTATION)
    assert info.value.key == "layout.robot_stations"
    assert 'robot_stations = "free"' in info.value.reason


def test_lane_directions_drawn_on_the_map(tmp_path: Path) -> None:
    layout = floor(tmp_path, DIRECTED, robots=5)
    assert_floor_model(layout)
    assert all(c.ok for c in check_all(layout, 5))
    rows = DIRECTED.splitlines()
    steps = {">": (1, 0), "<": (-1, 0), "^": (0, 1), "v": (0, -1)}
    bays = layout.kind == CellKind.BAY
    for cell in range(layout.n_cells):
        r, c = layout.map_position(cell)
        if rows[r][c] in steps and not bays[cell]:
            (nxt,) = [v for v in layout.graph.successors(cell) if not bays[v]]
            assert (
                int(layout.x[nxt] - layout.x[cell]),
                int(layout.y[nxt] - layout.y[cell]),
            ) == steps[rows[r][c]]


def test_pick_faces_on_the_only_way_through_stay_drivable(tmp_path: Path) -> None:
    layout = floor(tmp_path, THROUGH, robots=4)
    assert_floor_model(layout)
    for col in range(2, 10):  # the S aisle: lane cells, each with its bay in a pod beside it
        station = layout.station_by_name[f"3:{col}"]
        assert layout.map_position(station.access) == (3, col)
        assert layout.map_position(station.cell)[1] == col
        assert layout.map_position(station.cell)[0] in (2, 4)
    assert all(c.ok for c in check_all(layout, 4))


@pytest.mark.slow
def test_paper_floor_written_as_a_map_reads_back_the_same(tmp_path: Path, paper) -> None:
    scenario, generated = paper
    path = write_map(tmp_path, floor_map(generated), "paper.map")
    again = build_layout(
        parse_scenario(
            {
                "layout": {"generator": "map", "map": str(path)},
                "fleet": {"robots": scenario.fleet.robots},
            }
        )
    )
    assert counts(again) == counts(generated)
    assert (again.n_cells, len(again.links), len(again.junctions), len(again.sectors)) == (
        generated.n_cells,
        len(generated.links),
        len(generated.junctions),
        len(generated.sectors),
    )
    assert sorted(map(tuple, again.graph.edges)) != [] and {
        (int(again.x[u]), int(again.y[u]), int(again.x[v]), int(again.y[v]))
        for u, v in again.graph.edges
    } == {
        (int(generated.x[u]), int(generated.y[u]), int(generated.x[v]), int(generated.y[v]))
        for u, v in generated.graph.edges
    }
    assert [c.ok for c in check_all(again, 1008)] == [c.ok for c in check_all(generated, 1008)]
    assert [c.name for c in validate_layout(again, scenario)] == list(CRITERIA)


def test_dead_end_is_dropped_with_a_warning(tmp_path: Path) -> None:
    # a cul-de-sac into a pod with no station at its end serves nobody
    rows = KIVA.splitlines()
    rows[6] = rows[6][:6] + "." + rows[6][7:]  # a one-cell pocket in the pod row 2 ...
    rows[5] = rows[5][:6] + "." + rows[5][7:]  # ... reached through a gap in the pick faces
    layout = floor(tmp_path, "\n".join(rows) + "\n", robots=12)
    assert (1, 6) in layout.dropped and (2, 6) in layout.dropped
    assert any("dropped" in w and "2:6" in w for w in layout.warnings)
    assert_floor_model(layout)


def test_criteria_failures_name_map_positions(tmp_path: Path) -> None:
    layout = floor(tmp_path, KIVA, robots=12)
    assert layout.describe_cell(layout.junctions[0].cells[0]).count(":") == 1
    scenario = map_scenario(write_map(tmp_path, KIVA), robots=1000)
    with pytest.raises(CriterionError) as info:
        validate_layout(build_layout(scenario), scenario)
    assert info.value.criterion == "C1"


def test_bench_sized_kiva_floor() -> None:
    text = kiva_map()
    rows = text.splitlines()
    assert rows[0] == "33,46" and len(rows) == 4 + 33 and {len(r) for r in rows[4:]} == {46}


BROKEN = [
    ("ragged", "@@@@\n@.e@\n@..\n@@@@\n", "line 3:col 4", "ragged row"),
    ("unknown-symbol", "@@@@@\n@.x.@\n@ewr@\n@@@@@\n", "line 2:col 3", "unknown symbol 'x'"),
    ("no-task", "@@@@@\n@...@\n@rwr@\n@@@@@\n", "layout.symbols", "no task station"),
    ("no-working", "@@@@@\n@...@\n@rer@\n@@@@@\n", "layout.symbols", "no working station"),
    (
        "falls-apart",
        "@@@@@@@@\n@..@@..@\n@..@@..@\n@re@@w.@\n@@@@@@@@\n",
        "line 4:col 6",
        "falls apart into 2 unconnected parts",
    ),
    (
        "dead-end-station",
        "@@@@@@@@@\n@.......@\n@.@@.@@.@\n@.@@.e@.@\n@.@@.@@.@\n"
        "@.@@@@@.@\n@.......@\n@rrwwwrr@\n@@@@@@@@@\n",
        None,
        None,
    ),
    (
        "arrows-head-on",
        "@@@@@@\n@.><.@\n@.er.@\n@.w..@\n@@@@@@\n",
        "line 2:col 3",
        "point at each other",
    ),
    (
        "arrows-both-ways",
        "@@@@@@@\n@.....@\n@.@@@.@\n@>>>>v@\n@rewv<@\n@@@@@@@\n",
        "line",
        "arrows both ways",
    ),
    (
        "arrows-trap",
        "@@@@@@@@@@\n@........@\n@.rrew@@.@\n@.@@@@@@.@\n@........@\n@v@@@@@v@@\n"
        "@>>>>>>v@@\n@^@@@@@v@@\n@^<<<<<<@@\n@@@@@@@@@@\n",
        "line",
        "cannot reach",
    ),
]


@pytest.mark.parametrize(("case", "text", "key", "reason"), BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_maps(
    tmp_path: Path, case: str, text: str, key: str | None, reason: str | None
) -> None:
    path = write_map(tmp_path, text)
    if key is None:  # a station only a one-cell dead end reaches: fine with a lane each way
        with pytest.raises(InputError) as info:
            build_layout(map_scenario(path, robots=1))
        assert info.value.source == str(path) and info.value.key.startswith("line ")
        assert "lanes_per_cell = 2" in info.value.reason
        assert_floor_model(build_layout(map_scenario(path, robots=1, lanes_per_cell=2)))
        return
    with pytest.raises(InputError) as info:
        build_layout(map_scenario(path, robots=1))
    assert info.value.source == str(path)
    assert info.value.key.startswith(key)
    assert reason in info.value.reason
    assert "\n" not in str(info.value)


def test_map_too_large_for_memory(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("WHSUMO_MAX_CELLS", "100")
    with pytest.raises(InputError, match="more than the limit of 100 cells"):
        floor(tmp_path, KIVA, robots=1)


def test_more_robots_than_robot_stations(tmp_path: Path) -> None:
    scenario = map_scenario(write_map(tmp_path, KIVA), robots=500)
    layout = build_layout(scenario)
    check = check_all(layout, 500)[0]
    assert (check.name, check.ok) == ("C1", False)
    with pytest.raises(CriterionError, match="C1"):
        validate_layout(layout, scenario)


def test_arrows_need_one_lane_per_cell(tmp_path: Path) -> None:
    with pytest.raises(InputError) as info:
        floor(tmp_path, DIRECTED, lanes_per_cell=2)
    assert info.value.key == "layout.lanes_per_cell"


@pytest.mark.slow
def test_generated_floors_are_unchanged(paper, lab) -> None:
    # the map builder must not change what the grid generator makes (golden same-seed runs)
    for scenario, layout in (paper, lab):
        assert not isinstance(layout, MapLayout)
        assert [c.ok for c in check_all(layout, scenario.fleet.robots)] == [True] * 5


def test_task_file_on_a_map_floor(tmp_path: Path) -> None:
    path = write_map(tmp_path, KIVA)
    (tmp_path / "orders.csv").write_text(
        "publish,pickup,working\n1,1:5,2:0\n4,03:5,w\n", encoding="utf-8"
    )
    scenario_file = tmp_path / "s.toml"
    scenario_file.write_text(
        f'[layout]\ngenerator = "map"\nmap = "{path.name}"\n'
        '[fleet]\nrobots = 2\n[tasks]\nfile = "orders.csv"\n',
        encoding="utf-8",
    )
    scenario = load_scenario(scenario_file)
    layout = build_layout(scenario)
    assert [t.pickup for t in scenario.tasks.fixed] == ["1:5", "3:5"]
    assert layout.station_by_name["1:5"].kind == "task"
    bad = tmp_path / "bad.csv"
    bad.write_text("1,1:9,2:0\n", encoding="utf-8")
    scenario_file.write_text(scenario_file.read_text().replace("orders.csv", "bad.csv"))
    with pytest.raises(InputError, match="is not a task station"):
        build_layout(load_scenario(scenario_file))


def test_lab_as_fixed_task_file(tmp_path: Path) -> None:
    lab = load_scenario(shipped_scenario("lab"))
    lines = ["publish,pickup,working"] + [
        f"{t.publish},{t.pickup},{t.working}" for t in lab.tasks.fixed
    ]
    (tmp_path / "table1.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    again = lab.with_overrides(tasks={"fixed": []})
    raw_file = tmp_path / "lab.toml"
    raw_file.write_text(
        shipped_scenario("lab").read_text().split("[tasks]")[0] + '[tasks]\nfile = "table1.csv"\n',
        encoding="utf-8",
    )
    from_file = load_scenario(raw_file)
    assert from_file.tasks.fixed == lab.tasks.fixed and again.tasks.fixed == ()
    build_layout(from_file)
