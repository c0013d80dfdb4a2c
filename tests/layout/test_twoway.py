"""The two-way grid floor (`[layout] floor = "two-way"`): its move graph on hand-made maps, the
LoRR location maps, stations on drivable cells, tile sectors, and its scenario key."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from whsumo.cli import main
from whsumo.config import DEFAULT_SYMBOLS, MapLayoutConfig, parse_scenario
from whsumo.errors import InputError
from whsumo.layout import TwoWayLayout, build_layout
from whsumo.layout.criteria import check_all
from whsumo.layout.gridmap import parse_map
from whsumo.layout.model import CellKind
from whsumo.layout.picture import COLOURS, _cells_image, draw_floor
from whsumo.layout.twoway import build_two_way_layout, two_way_layout

# 5 rows x 7 columns; a pod block in the middle, homes on the left, a working station right.
SMALL = """\
@@@@@@@
@r...E@
@.@@@.@
@.eee.@
@@@@@@@
"""


def layout_of(text: str, tile: int = 8, merge_thin: bool = False) -> TwoWayLayout:
    return two_way_layout(parse_map(text), dict(DEFAULT_SYMBOLS), tile=tile, merge_thin=merge_thin)


def test_every_free_cell_is_a_cell_joined_both_ways() -> None:
    layout = layout_of(SMALL)
    assert layout.n_cells == 12
    assert not (layout.kind == CellKind.BAY).any()
    degree = {}
    for cell in range(layout.n_cells):
        succ = set(layout.graph.successors(cell))
        assert succ == set(layout.graph.predecessors(cell))
        assert cell not in succ
        degree[layout.describe_cell(cell)] = len(succ)
    # corners have 2 neighbours, the rest of the ring 2 as well (a loop round the pods)
    assert set(degree.values()) == {2}
    assert layout.graph.number_of_edges() == 2 * 12
    for u, v in layout.graph.edges:
        (ru, cu), (rv, cv) = layout.map_position(u), layout.map_position(v)
        assert abs(ru - rv) + abs(cu - cv) == 1
        assert SMALL.splitlines()[rv][cv] != "@"


def test_degrees_of_an_open_block() -> None:
    layout = layout_of("....\n....\n....\n")
    degrees = sorted(dict(layout.graph.out_degree()).values())
    assert degrees == [2, 2, 2, 2, 3, 3, 3, 3, 3, 3, 4, 4]
    assert layout.graph.number_of_edges() == 2 * 17
    assert int((layout.kind == CellKind.JUNCTION).sum()) == 8


def test_positions_and_location_maps() -> None:
    layout = layout_of(SMALL)
    assert (layout.map_height, layout.map_width) == (5, 7)
    for cell in range(layout.n_cells):
        r, c = layout.map_position(cell)
        assert layout.location_of_cell[cell] == r * 7 + c
        assert layout.cell_of_location[r * 7 + c] == cell
        assert (layout.x[cell], layout.y[cell]) == (c, 5 - 1 - r)
    assert list(layout.location_of_cell) == sorted(layout.location_of_cell)
    assert 0 not in layout.cell_of_location  # a wall


def test_stations_are_drivable_cells() -> None:
    layout = layout_of(SMALL)
    names = {
        k: sorted(s.name for s in layout.stations_of_kind(k)) for k in ("robot", "task", "working")
    }
    assert names == {"robot": ["1:1"], "task": ["3:2", "3:3", "3:4"], "working": ["1:5"]}
    for s in layout.stations:
        assert s.cell == s.access
        assert layout.kind[s.cell] != CellKind.BAY
        assert layout.describe_cell(s.cell) == s.name
    assert [layout.describe_cell(c) for c in layout.goal_cells] == ["1:5", "3:2", "3:3", "3:4"]
    assert [layout.describe_cell(c) for c in layout.home_cells] == ["1:1"]


def test_thin_pieces_join_a_neighbour() -> None:
    # tile 3: the top-left tile holds rows 0-2, cols 0-2 of a ring; its piece is thin
    # (no 2 x 2 block) and joins a neighbour, the 2 x 2 open block at the right stays
    text = "......\n.@@...\n......\n"
    tiles = layout_of(text, tile=3, merge_thin=True)
    plain = layout_of(text, tile=3)
    assert len(plain.sectors) == 2 and len(tiles.sectors) == 1


def test_tiles_cover_every_cell_once_and_connect() -> None:
    layout = layout_of(SMALL, tile=3)
    assert (layout.sector_of >= 0).all()
    covered = sorted(c for s in layout.sectors for c in s.cells)
    assert covered == list(range(layout.n_cells))
    # a 3 x 3 tile of the ring may hold two pieces that only meet outside it
    for s in layout.sectors:
        assert nx.is_strongly_connected(layout.graph.subgraph(s.cells))
    assert nx.is_strongly_connected(layout.sector_graph())


def test_unreachable_cells_are_dropped_with_a_warning() -> None:
    layout = layout_of("...@.\n...@.\n")
    assert layout.n_cells == 6
    assert layout.dropped == ((0, 4), (1, 4))
    assert "2 free cells cannot be reached" in layout.warnings[0]


def test_a_walled_off_station_is_refused() -> None:
    with pytest.raises(InputError, match="line 1:col 5.*cannot be reached"):
        layout_of("...@e\n...@.\n")


def test_arrows_are_refused() -> None:
    with pytest.raises(InputError, match="layout.floor.*no lane directions"):
        layout_of("..>.\n....\n")


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 9).flatmap(
        lambda h: st.integers(2, 9).flatmap(
            lambda w: st.lists(st.booleans(), min_size=h * w, max_size=h * w).map(
                lambda bits: np.array(bits).reshape(h, w)
            )
        )
    ),
    st.integers(1, 5),
)
def test_random_masks(mask: np.ndarray, tile: int) -> None:
    labels, count = ndimage.label(mask)
    if count == 0:
        return
    keep = labels == 1 + int(np.argmax(np.bincount(labels.ravel())[1:]))
    text = "\n".join("".join("." if m else "@" for m in row) for row in mask) + "\n"
    layout = layout_of(text, tile=tile, merge_thin=True)
    assert layout.n_cells == int(keep.sum())
    expected = sum(
        int(keep[r, c] and keep[r + dr, c + dc])
        for r in range(mask.shape[0])
        for c in range(mask.shape[1])
        for dr, dc in ((0, 1), (1, 0))
        if r + dr < mask.shape[0] and c + dc < mask.shape[1]
    )
    assert layout.graph.number_of_edges() == 2 * expected
    assert nx.is_strongly_connected(layout.graph)
    tiles = layout_of(text, tile=tile)
    for floor in (layout, tiles):
        assert sorted(c for s in floor.sectors for c in s.cells) == list(range(floor.n_cells))
        for s in floor.sectors:
            assert s.cells and nx.is_weakly_connected(floor.graph.subgraph(s.cells))
        assert nx.is_strongly_connected(floor.sector_graph())
    for s in tiles.sectors:  # unmerged: each sector is a piece of one tile
        r0, c0 = tiles.map_position(s.cells[0])
        assert {(r // tile, c // tile) for r, c in map(tiles.map_position, s.cells)} == {
            (r0 // tile, c0 // tile)
        }
    # merged: unions of whole pieces
    pieces = {int(tiles.sector_of[c]) for c in range(tiles.n_cells)}
    merged = {p: {int(layout.sector_of[c]) for c in tiles.sectors[p].cells} for p in pieces}
    assert all(len(m) == 1 for m in merged.values())
    assert len(layout.sectors) <= len(tiles.sectors)


def scenario_raw(path: Path, **layout) -> dict:
    return {"layout": {"generator": "map", "map": str(path), **layout}}


def test_the_floor_key(tmp_path: Path) -> None:
    path = tmp_path / "small.map"
    path.write_text(SMALL, encoding="utf-8")
    one_way = parse_scenario(scenario_raw(path))
    assert isinstance(one_way.layout, MapLayoutConfig) and one_way.layout.floor == "one-way"
    scenario = parse_scenario(scenario_raw(path, floor="two-way"), source="s.toml")
    layout = build_layout(scenario)
    assert isinstance(layout, TwoWayLayout) and layout.n_cells == 12
    assert layout.n_cells == build_two_way_layout(scenario.layout).n_cells
    with pytest.raises(InputError, match="layout.floor"):
        parse_scenario(scenario_raw(path, floor="both"), source="s.toml")


@pytest.mark.parametrize(
    ("key", "value"), [("lanes_per_cell", 2), ("open_pitch", 5), ("robot_stations", "free")]
)
def test_one_way_keys_are_refused_on_two_way_floors(tmp_path: Path, key: str, value) -> None:
    path = tmp_path / "small.map"
    path.write_text(SMALL, encoding="utf-8")
    with pytest.raises(InputError, match=f"s.toml.*layout.{key}.*one-way floors only"):
        parse_scenario(scenario_raw(path, floor="two-way", **{key: value}), source="s.toml")


@pytest.mark.slow
def test_picture_and_criteria(tmp_path: Path) -> None:
    layout = layout_of(SMALL, tile=3)
    image = _cells_image(layout, True)
    for s in layout.stations:
        assert tuple(image[layout.y[s.cell], layout.x[s.cell]]) == COLOURS[s.kind]
    road = layout.cell_at[(1, 5 - 1 - 2)]  # map 2:1
    assert tuple(image[layout.y[road], layout.x[road]]) == COLOURS["lane"]
    assert tuple(image[0, 0]) == COLOURS["blocked"]
    png = draw_floor(layout, tmp_path / "floor.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    checks = {c.name: c for c in check_all(layout, robots=1)}
    assert checks["C2"].skipped and checks["sector_one_intersection"].skipped
    assert checks["C2"].mark == "skip" and checks["C1"].mark == "ok  "
    assert all(c.ok for c in checks.values())
    # one home cell: a second robot starts on an endpoint cell; more robots than cells cannot
    assert check_all(layout, robots=2)[0].ok
    assert not check_all(layout, robots=layout.n_cells + 1)[0].ok


def test_sectors_apart_fail_the_criterion() -> None:
    layout = layout_of(SMALL, tile=3)
    # the same floor with its sector graph cut in two: a layout whose moves lack the links
    cut = TwoWayLayout(
        grid=layout.grid,
        map_pos=layout.map_pos,
        goal_cells=layout.goal_cells,
        home_cells=layout.home_cells,
        cell_m=1.0,
        size_cells=(7, 5),
        xy=list(zip(layout.x.tolist(), layout.y.tolist(), strict=True)),
        kinds=[CellKind(k) for k in layout.kind.tolist()],
        moves=[(u, v) for u, v in layout.graph.edges if layout.x[u] < 3 and layout.x[v] < 3],
        stations=list(layout.stations),
        junctions=[],
        links=[],
        sector_of=layout.sector_of.tolist(),
    )
    check = check_all(cut, robots=1)[3]
    assert check.name == "sector_single_entryway" and not check.ok
    assert "cannot be reached from sector 0" in check.reason


def test_validate_command(tmp_path: Path, capsys) -> None:
    (tmp_path / "small.map").write_text(SMALL, encoding="utf-8")
    scenario = tmp_path / "small.toml"
    scenario.write_text(
        '[layout]\ngenerator = "map"\nmap = "small.map"\nfloor = "two-way"\n[fleet]\nrobots = 1\n',
        encoding="utf-8",
    )
    picture = tmp_path / "small.png"
    assert main(["validate", str(scenario), "--picture", str(picture)]) == 0
    out = capsys.readouterr().out
    assert "12 cells of 1 m" in out and "1 robot, 3 task, 1 working" in out
    assert "skip C2: stations are road cells" in out
    assert "ok   sector_entry_to_exit" in out and "FAIL" not in out
    assert picture.read_bytes()[:4] == b"\x89PNG"
    # Robots beyond the home cells start on endpoint cells; more robots than cells cannot start.
    text = scenario.read_text(encoding="utf-8")
    scenario.write_text(text.replace("robots = 1\n", "robots = 2\n"))
    assert main(["validate", str(scenario)]) == 0
    assert "ok   C1: 1 home cell for 2 robots: the other 1 start on endpoint cells" in (
        capsys.readouterr().out
    )
    scenario.write_text(text.replace("robots = 1\n", "robots = 13\n"))
    assert main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert "C1: 13 robots (fleet.robots) but only 12 cells" in err
