"""Floor pictures: every cell to scale, lanes with their direction arrows, junctions, stations
coloured by kind, sector outlines and, for floors read from a map, its blocked cells, the free
cells between open-floor lanes and the dropped cells (crossed out in red).

`draw_floor(layout, path_png)` works for generated and map floors alike (what `whsumo validate
--picture` and `whsumo import --picture` draw). On a two-way grid floor stations are road cells
(drawn in their kind's colour) and no arrows are drawn: every move goes both ways. matplotlib
with the Agg backend (no display).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from whsumo.atomic import atomic_open
from whsumo.layout.model import CellKind
from whsumo.layout.twoway import TwoWayLayout

COLOURS = {
    "empty": (1.0, 1.0, 1.0),
    "blocked": (0.30, 0.32, 0.36),
    "free": (0.97, 0.95, 0.88),
    "lane": (0.84, 0.84, 0.84),
    "junction": (0.62, 0.62, 0.66),
    "robot": (0.20, 0.45, 0.85),
    "task": (0.95, 0.60, 0.15),
    "working": (0.20, 0.65, 0.30),
}
SECTOR_COLOUR = (0.05, 0.25, 0.85)
DROPPED_COLOUR = (0.85, 0.05, 0.05)
MAX_PIXELS = 6000  # the longer side of the picture


def draw_floor(
    layout,
    path_png: str | Path,
    dropped: Iterable[tuple[int, int]] | None = None,
    title: str | None = None,
    window: tuple[int, int, int, int] | None = None,
) -> Path:
    """Draw `layout` into `path_png` (see the module docstring); returns the path.

    `dropped` are floor cell positions (x, y) to cross out; by default a map floor's dropped
    map cells. `window` (x0, y0, x1, y1 in floor cells) draws only that part, to scale.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Patch

    x0, y0, x1, y1 = window or (0, 0, layout.width_cells, layout.height_cells)
    width, height = x1 - x0, y1 - y0
    is_map = hasattr(layout, "map_cells_xy")
    image = _cells_image(layout, is_map)
    px = max(3.0, min(28.0, MAX_PIXELS / max(width, height)))
    dpi = 100
    fig_w, fig_h = max(4.0, width * px / dpi), max(3.0, height * px / dpi + 0.6)
    fig, ax = plt.subplots(figsize=(fig_w, fig_h), dpi=dpi)
    ax.imshow(image[y0:y1, x0:x1], origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest")
    ax.add_collection(
        LineCollection(_sector_edges(layout), colors=[SECTOR_COLOUR], linewidths=max(0.4, px / 12))
    )
    two_way = isinstance(layout, TwoWayLayout)
    if not two_way:
        _arrows(ax, layout, (x0, y0, x1, y1))
    if dropped is None and is_map:
        dropped = layout.map_cells_xy(layout.dropped)
    marks = list(dropped or ())
    if marks:
        xs = np.array([m[0] for m in marks]) + 0.5
        ys = np.array([m[1] for m in marks]) + 0.5
        ax.scatter(
            xs, ys, marker="x", s=(0.8 * px) ** 2, c=[DROPPED_COLOUR], linewidths=max(0.5, px / 10)
        )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    counts = {k: len(layout.stations_of_kind(k)) for k in ("robot", "task", "working")}
    legend = [Patch(color=COLOURS[k], label=f"{k} station ({counts[k]})") for k in counts]
    legend += [
        Patch(color=COLOURS["lane"], label="road (both ways)" if two_way else "lane"),
        Patch(color=COLOURS["junction"], label="branch cell" if two_way else "junction"),
        Patch(facecolor="none", edgecolor=SECTOR_COLOUR, label="sector"),
    ]
    if is_map:
        legend.append(Patch(color=COLOURS["blocked"], label="blocked"))
        if not two_way:
            legend.append(Patch(color=COLOURS["free"], label="free floor"))
    if marks:
        legend.append(Patch(color=DROPPED_COLOUR, label=f"dropped ({len(marks)})"))
    ax.legend(
        handles=legend,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.01),
        ncol=max(1, min(len(legend), int(fig_w / 1.7))),
        fontsize=8,
        frameon=False,
    )
    floor_w, floor_h = layout.floor_m
    ax.set_title(
        title
        or f"{layout.name}: {floor_w:g} m x {floor_h:g} m, {layout.n_cells} "
        f"cells, {len(layout.junctions)} junctions, {len(layout.sectors)} sectors",
        fontsize=9,
    )
    path = Path(path_png)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_open(path, "wb") as handle:  # a half-drawn file never looks done
            fig.savefig(handle, format="png", dpi=dpi, bbox_inches="tight", pad_inches=0.1)
    finally:
        plt.close(fig)
    return path


def _cells_image(layout, is_map: bool) -> np.ndarray:
    """One RGB pixel per floor cell: stations by kind, bays, junctions, lanes; on a map floor
    its blocked, drivable and free cells underneath."""
    image = np.ones((layout.height_cells, layout.width_cells, 3))
    if is_map:
        image[:] = COLOURS["blocked"]
        for x, y in layout.map_cells_xy(_drivable(layout)):
            image[y, x] = COLOURS["empty"]
        for x, y in layout.map_cells_xy(layout.unused):
            image[y, x] = COLOURS["free"]
    kind_of = {s.cell: s.kind for s in layout.stations}
    for cell in range(layout.n_cells):
        x, y = int(layout.x[cell]), int(layout.y[cell])
        if cell in kind_of:
            image[y, x] = COLOURS[kind_of[cell]]
        elif layout.kind[cell] == CellKind.BAY:
            image[y, x] = COLOURS["robot"]  # a bay without a station (hand-made floors)
        elif layout.kind[cell] == CellKind.JUNCTION:
            image[y, x] = COLOURS["junction"]
        else:
            image[y, x] = COLOURS["lane"]
    return image


def _drivable(layout) -> list[tuple[int, int]]:
    """Map cells that are not blocked (drawn white unless something is on them)."""
    if isinstance(layout, TwoWayLayout):
        return sorted([*layout.map_pos, *layout.dropped])
    return sorted(layout.streets.meaning)


def _sector_edges(layout) -> list[list[tuple[int, int]]]:
    """Unit segments between cells of different sectors (and around the floor's cells)."""
    sector_at = {
        (int(layout.x[c]), int(layout.y[c])): int(layout.sector_of[c])
        for c in range(layout.n_cells)
    }
    segments = []
    for (x, y), s in sector_at.items():
        for (dx, dy), seg in (
            ((1, 0), ((x + 1, y), (x + 1, y + 1))),
            ((-1, 0), ((x, y), (x, y + 1))),
            ((0, 1), ((x, y + 1), (x + 1, y + 1))),
            ((0, -1), ((x, y), (x + 1, y))),
        ):
            other = sector_at.get((x + dx, y + dy))
            if other != s and (other is None or (dx, dy) in ((1, 0), (0, 1))):
                segments.append(list(seg))
    return segments


def _arrows(ax, layout, window: tuple[int, int, int, int]) -> None:
    """An arrow per move out of a lane cell and per move inside a junction (a junction's exits
    show as the arrows of the lanes they lead into), for cells inside `window`."""
    bays = layout.kind == CellKind.BAY
    junction = layout.kind == CellKind.JUNCTION
    x0, y0, x1, y1 = window
    starts, steps = [], []
    for u, v in layout.graph.edges:
        if bays[u] or bays[v] or (junction[u] and not junction[v]):
            continue
        if not (x0 <= layout.x[u] < x1 and y0 <= layout.y[u] < y1):
            continue
        starts.append((layout.x[u] + 0.5, layout.y[u] + 0.5))
        steps.append((layout.x[v] - layout.x[u], layout.y[v] - layout.y[u]))
    if not starts:
        return
    start = np.array(starts, dtype=float)
    step = np.array(steps, dtype=float)
    ax.quiver(
        start[:, 0] - 0.25 * step[:, 0],
        start[:, 1] - 0.25 * step[:, 1],
        0.5 * step[:, 0],
        0.5 * step[:, 1],
        angles="xy",
        scale_units="xy",
        scale=1,
        width=max(0.0008, 0.12 / max(x1 - x0, y1 - y0)),
        headwidth=4,
        headlength=4,
        headaxislength=3.5,
        color=(0.15, 0.15, 0.15),
    )
