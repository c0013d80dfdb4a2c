"""The report's figures, drawn with matplotlib's Agg canvas straight to PNG files.

Each function takes plain data (numbers, arrays, a Layout) and writes one PNG atomically: index
panels against a swept parameter with a +/- one standard deviation band (the paper's Fig. 5 and
6), the floor to scale with sectors coloured by heat and stations marked by kind (Fig. 7 in
spirit), and a single run's time series (fault counts as a moving mean over the faint raw
counts, which jump every step; a second axis in seconds when the control step is known). Index
panels are titled as the caller names the indices (the report: as its tables do). No pyplot:
figures are `matplotlib.figure.Figure` objects, so nothing touches global backend state of the
process (notebooks, other threads).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from whsumo.atomic import atomic_open

STATION_STYLE = {
    "robot": ("s", "#1f4e9c", "robot station"),
    "task": ("o", "#555555", "task station"),
    "working": ("^", "#00a651", "working station"),
}
DPI = 100


@dataclass(frozen=True)
class Series:
    """One line of an index panel: x values, the mean and standard deviation per x."""

    label: str
    x: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    colour: str
    dashed: bool = False


def index_panels(
    path: Path,
    indices: Sequence[str],
    series: dict[str, list[Series]],
    x_label: str,
    title: str,
    titles: dict[str, str] | None = None,
) -> Path:
    """A grid of small panels, one per index, each with every series and its +/- 1 sd band.

    `series[index]` lists the lines of one panel; `titles[index]` names it (default: the index).
    """
    titles = titles or {}
    columns = 5 if len(indices) > 6 else min(3, len(indices))
    rows = -(-len(indices) // columns)
    fig = Figure(figsize=(3.2 * columns, 2.6 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, index in zip(axes, indices, strict=False):
        for line in series[index]:
            style = "--" if line.dashed else "-"
            ax.plot(
                line.x,
                line.mean,
                style,
                marker="o",
                markersize=3,
                color=line.colour,
                label=line.label,
            )
            ax.fill_between(
                line.x,
                line.mean - line.std,
                line.mean + line.std,
                color=line.colour,
                alpha=0.18,
                linewidth=0,
            )
        ticks = sorted({float(x) for line in series[index] for x in line.x})
        if 0 < len(ticks) <= 12:  # the swept values themselves, not 0.25 steps of a level
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.set_title(titles.get(index, index), fontsize=9)
        ax.set_xlabel(x_label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[len(indices) :]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    if len(labels) > 1:
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=min(6, len(labels)),
            fontsize=8,
            frameon=False,
        )
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def floor_heat(
    path: Path,
    layout,
    panels: Sequence[tuple[str, np.ndarray | None]],
    columns: int = 2,
    title: str = "",
) -> Path:
    """The floor to scale: each panel colours every cell by its sector's value (None: cell
    kinds in greys, no heat) and marks the stations by kind. Panels in one column share a
    colour scale, so a column compares like with like (e.g. mean heat of two variants)."""
    grid_of = _cell_grid(layout)
    width_m = layout.width_cells * layout.cell_m
    height_m = layout.height_cells * layout.cell_m
    columns = max(1, min(columns, len(panels)))
    rows = -(-len(panels) // columns)
    panel_w = 6.0
    panel_h = panel_w * height_m / width_m + 0.5
    fig = Figure(
        figsize=(panel_w * columns + 1.2 * columns, panel_h * rows + 0.9), layout="constrained"
    )
    axes = fig.subplots(rows, columns, squeeze=False)
    column_max = [
        max(
            [
                float(np.max(v))
                for i, (_, v) in enumerate(panels)
                if v is not None and i % columns == c and len(v)
            ]
            + [1e-9]
        )
        for c in range(columns)
    ]
    sector_of = np.asarray(layout.sector_of)
    for i, (label, values) in enumerate(panels):
        ax = axes[i // columns][i % columns]
        extent = (0.0, width_m, 0.0, height_m)
        if values is None:
            kinds = np.full(grid_of.shape, np.nan)
            inside = grid_of >= 0
            kinds[inside] = np.asarray(layout.kind)[grid_of[inside]]
            greys = ListedColormap(["#d9d9d9", "#a6a6a6", "#f2f2f2"])
            ax.imshow(
                kinds,
                origin="lower",
                extent=extent,
                cmap=greys,
                vmin=-0.5,
                vmax=2.5,
                interpolation="nearest",
            )
        else:
            heat = np.full(grid_of.shape, np.nan)
            inside = grid_of >= 0
            heat[inside] = np.asarray(values, dtype=float)[sector_of[grid_of[inside]]]
            image = ax.imshow(
                heat,
                origin="lower",
                extent=extent,
                cmap="YlOrRd",
                vmin=0.0,
                vmax=column_max[i % columns],
                interpolation="nearest",
            )
            fig.colorbar(image, ax=ax, shrink=0.85, label="heat (robots / capacity)")
        _mark_stations(ax, layout, panel_w)
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel("y (m)", fontsize=8)
        ax.set_xlim(0, width_m)
        ax.set_ylim(0, height_m)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for j in range(len(panels), rows * columns):
        axes[j // columns][j % columns].set_visible(False)
    handles = [
        Line2D(
            [],
            [],
            marker=marker,
            color=colour,
            markerfacecolor="none",
            linestyle="none",
            label=label,
        )
        for marker, colour, label in STATION_STYLE.values()
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    # At least ~5 pixels per cell, so a station stays visible on a large floor.
    dpi = int(min(200, max(DPI, 5 * layout.width_cells / panel_w)))
    return _save(fig, path, dpi)


def smoothing_window(steps: int) -> int:
    """Steps of the moving mean the time series draws fault counts with: ~1/30 of the run,
    1 to 50 (a 650-step run: 21; from 1500 steps on: 50)."""
    return max(1, min(50, steps // 30))


def moving_mean(values: np.ndarray, window: int) -> np.ndarray:
    """The centred mean over `window` steps; at the ends over the steps there are."""
    values = np.nan_to_num(np.asarray(values, dtype=float))
    if window <= 1 or len(values) < 2:
        return values
    kernel = np.ones(window)
    return np.convolve(values, kernel, "same") / np.convolve(np.ones(len(values)), kernel, "same")


def time_series(
    path: Path,
    step: np.ndarray,
    columns: dict[str, np.ndarray],
    title: str,
    control_step_s: float | None = None,
) -> Path:
    """A single run per control step: tasks (waiting, in progress, finished), heat (max,
    mean), robots delayed and disconnected (steps.csv's `lost`) as moving means."""
    groups = [
        (
            "tasks",
            (
                ("tasks_waiting", "tasks waiting"),
                ("tasks_in_progress", "tasks in progress"),
                ("tasks_finished", "tasks finished"),
            ),
        ),
        ("heat (robots/cell)", (("max_heat", "max heat"), ("mean_heat", "mean heat"))),
        ("robots", (("delayed", "delayed"), ("lost", "disconnected"))),
    ]
    window = smoothing_window(len(step))
    fig = Figure(figsize=(10, 7.5), layout="constrained")
    axes = fig.subplots(len(groups), 1, sharex=True)
    for ax, (ylabel, names) in zip(axes, groups, strict=True):
        for name, label in names:
            if name not in columns:
                continue
            if ylabel == "robots" and window > 1:  # per-step counts jump: show their trend
                (raw,) = ax.plot(step, columns[name], linewidth=0.5, alpha=0.3)
                ax.plot(
                    step,
                    moving_mean(columns[name], window),
                    linewidth=1.6,
                    color=raw.get_color(),
                    label=f"{label} (mean over {window} steps)",
                )
            else:
                ax.plot(step, columns[name], linewidth=1, label=label)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper right")
        ax.tick_params(labelsize=8)
    axes[-1].set_xlabel("control step", fontsize=9)
    if control_step_s:
        top = axes[0].secondary_xaxis(
            "top", functions=(lambda s: s * control_step_s, lambda t: t / control_step_s)
        )
        top.set_xlabel(f"simulated time (s; one step is {control_step_s:g} s)", fontsize=9)
        top.tick_params(labelsize=8)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def _cell_grid(layout) -> np.ndarray:
    """A (height, width) array of cell ids, -1 where the floor has no cell."""
    grid = np.full((layout.height_cells, layout.width_cells), -1, dtype=np.int64)
    grid[np.asarray(layout.y), np.asarray(layout.x)] = np.arange(layout.n_cells)
    return grid


def _mark_stations(ax, layout, panel_w: float) -> None:
    # Markers about half a cell wide; on a floor of small cells an outline would vanish, so
    # they are filled there (the sector colour still shows on the lanes between them).
    cell_pt = 72.0 * panel_w / max(layout.width_cells, 1)
    size = max(0.3, (0.55 * cell_pt) ** 2)
    hollow = cell_pt >= 8
    for kind, (marker, colour, _) in STATION_STYLE.items():
        cells = [s.cell for s in layout.stations if s.kind == kind]
        if not cells:
            continue
        x = (np.asarray(layout.x)[cells] + 0.5) * layout.cell_m
        y = (np.asarray(layout.y)[cells] + 0.5) * layout.cell_m
        if hollow:
            ax.scatter(
                x, y, s=size, marker=marker, facecolors="none", edgecolors=colour, linewidths=0.8
            )
        else:
            ax.scatter(x, y, s=size, marker=marker, color=colour, linewidths=0, alpha=0.8)


def _save(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    """Write the PNG under a temporary name, then rename: a half-drawn file never looks done."""
    path = Path(path)
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=dpi)
    return path
