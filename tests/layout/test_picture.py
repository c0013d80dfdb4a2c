"""Floor pictures for generated and map floors: a PNG of the floor's size, with dropped cells."""

from __future__ import annotations

from pathlib import Path

from maphelp import KIVA, map_scenario, write_map

from whsumo.layout import build_layout
from whsumo.layout.picture import draw_floor


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_generated_floor_picture(tmp_path: Path, lab) -> None:
    path = draw_floor(lab[1], tmp_path / "lab.png")
    width, height = png_size(path)
    assert width > height > 200  # the lab is 18 x 14 cells


def test_map_floor_picture_marks_dropped_cells(tmp_path: Path) -> None:
    rows = KIVA.splitlines()
    rows[6] = rows[6][:6] + "." + rows[6][7:]
    rows[5] = rows[5][:6] + "." + rows[5][7:]
    scenario = map_scenario(write_map(tmp_path, "\n".join(rows) + "\n"), robots=4)
    layout = build_layout(scenario)
    assert layout.dropped
    path = draw_floor(layout, tmp_path / "pictures" / "kiva.png")
    assert png_size(path)[0] > 300
    assert layout.map_cells_xy(layout.dropped) == [(6, 11), (6, 10)]
