"""The floor coloured by SUMO's laneData: occupancy and mean speed of every lane over a run.

A run made with `--sumo-output` holds SUMO's laneData (sumo/lanedata.xml: per lane and
interval, occupancy, mean speed, vehicles entered and left, waiting time). `lane_traffic` sums
it over the run: occupancy as the time-weighted mean over every interval (an interval SUMO left
out because nothing drove on the lane counts as 0 %), mean speed weighted by the seconds robots
spent on the lane (lanes nobody drove on have none). `floor_traffic` draws the lanes of the
run's network, to scale in floor metres (the export's network has no offset), in two panels
beside the report's sector heat maps; junctions are drawn as plain outlines (laneData measures
the lanes between them).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

from whsumo.atomic import atomic_open
from whsumo.errors import InputError

LANEDATA_FILE = "lanedata.xml"  # as whsumo.net.outputs names it, in the run's sumo/
CAPTION = (
    "SUMO's own measurement (laneData, sumo/lanedata.xml): every lane of the floor coloured "
    "by its occupancy (share of the run's time its length was covered by robots) and by the "
    "mean speed of the robots on it (grey: no robot drove there)."
)


@dataclass(frozen=True)
class LaneTraffic:
    """Per lane id: mean occupancy (%), mean speed (m/s, nan where nobody drove), robot
    seconds on it; and the time the data covers (s)."""

    occupancy: dict[str, float]
    speed: dict[str, float]
    sampled_s: dict[str, float]
    seconds: float


def lane_traffic(path: Path) -> LaneTraffic:
    """Sum SUMO's laneData file `path` over all its intervals (see module doc)."""
    occupied: dict[str, float] = {}
    moved: dict[str, float] = {}
    sampled: dict[str, float] = {}
    begin, end = np.inf, -np.inf
    try:
        for _, element in ET.iterparse(path):
            if element.tag != "interval":
                continue
            start = float(_attribute(element, "begin"))
            stop = float(_attribute(element, "end"))
            begin, end = min(begin, start), max(end, stop)
            for lane in element.iter("lane"):
                lane_id = _attribute(lane, "id")
                seconds = float(lane.get("sampledSeconds", 0))
                occupied[lane_id] = occupied.get(lane_id, 0.0) + float(lane.get("occupancy", 0)) * (
                    stop - start
                )
                moved[lane_id] = moved.get(lane_id, 0.0) + float(lane.get("speed", 0)) * seconds
                sampled[lane_id] = sampled.get(lane_id, 0.0) + seconds
            element.clear()
    except (OSError, ET.ParseError, TypeError, ValueError) as exc:
        raise InputError(str(path), "", f"is not SUMO laneData: {exc}") from None
    span = end - begin if end > begin else 0.0
    return LaneTraffic(
        occupancy={k: v / span if span else 0.0 for k, v in occupied.items()},
        speed={k: moved[k] / s if s > 0 else float("nan") for k, s in sampled.items()},
        sampled_s=sampled,
        seconds=span,
    )


def _attribute(element: ET.Element, key: str) -> str:
    """An attribute SUMO always writes: a file without it is not SUMO's."""
    value = element.get(key)
    if value is None:
        raise ValueError(f"a <{element.tag}> without {key}")
    return value


def lane_shapes(net_file: Path) -> tuple[dict[str, np.ndarray], list[np.ndarray], float]:
    """A SUMO network's lane shapes (points in metres; lanes between junctions, by id), its
    junctions' outlines, and the lanes' median width (m)."""
    shapes: dict[str, np.ndarray] = {}
    junctions: list[np.ndarray] = []
    widths: list[float] = []
    try:
        for _, element in ET.iterparse(net_file):
            if element.tag == "junction" and element.get("type") != "internal":
                points = [p.split(",") for p in element.get("shape", "").split()]
                if len(points) >= 3:
                    junctions.append(np.array(points, dtype=float)[:, :2])
            elif element.tag == "lane" and not element.get("id", "").startswith(":"):
                points = [p.split(",") for p in element.get("shape", "").split()]
                shapes[_attribute(element, "id")] = np.array(points, dtype=float)[:, :2]
                widths.append(float(element.get("width", 3.2)))
            elif element.tag == "edge":
                element.clear()
    except (OSError, ET.ParseError, ValueError, IndexError) as exc:
        raise InputError(str(net_file), "", f"is not a SUMO network: {exc}") from None
    return shapes, junctions, float(np.median(widths)) if widths else 1.0


def floor_traffic(path: Path, sumo_dir: Path, floor_m: tuple[float, float], title: str):
    """fig PNG `path` of the run whose SUMO folder is `sumo_dir` (two panels: occupancy and
    mean speed per lane), or None when the run kept no laneData (no --sumo-output)."""
    data_file = sumo_dir / LANEDATA_FILE
    nets = sorted(sumo_dir.glob("*.net.xml"))
    if not data_file.is_file() or not nets:
        return None
    traffic = lane_traffic(data_file)
    shapes, junctions, lane_w = lane_shapes(nets[0])
    width_m, height_m = floor_m
    panel_w = 6.0
    fig = Figure(figsize=(2 * panel_w + 2.4, panel_w * height_m / width_m + 1.0))
    fig.set_layout_engine("constrained")
    axes = fig.subplots(1, 2)
    # lanes drawn about a lane's width wide, in points at this figure's scale
    points = max(0.8, 0.8 * lane_w * 72 * panel_w / width_m)
    speeds = [v for v in traffic.speed.values() if np.isfinite(v)]
    panels = (
        ("occupancy per lane (%)", traffic.occupancy, "Reds", 0.0, None),
        ("mean speed per lane (m/s)", traffic.speed, "viridis", 0.0, max(speeds or [1.0])),
    )
    for ax, (label, values, cmap, low, high) in zip(axes, panels, strict=True):
        ids = sorted(shapes)
        ax.add_collection(PolyCollection(junctions, facecolors="#eeeeee", edgecolors="none"))
        base = LineCollection(
            [shapes[i] for i in ids], colors="#d9d9d9", linewidths=points, capstyle="butt"
        )
        ax.add_collection(base)
        measured = [i for i in ids if np.isfinite(values.get(i, np.nan))]
        lines = LineCollection(
            [shapes[i] for i in measured],
            array=np.array([values[i] for i in measured]),
            cmap=cmap,
            linewidths=points,
            capstyle="butt",
        )
        top = high if high is not None else max([values[i] for i in measured] + [1e-9])
        lines.set_clim(low, top)
        ax.add_collection(lines)
        fig.colorbar(lines, ax=ax, shrink=0.85, label=label)
        ax.set_title(label, fontsize=10)
        ax.set_xlim(0, width_m)
        ax.set_ylim(0, height_m)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel("y (m)", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{title}: SUMO's laneData over {traffic.seconds:g} s", fontsize=11)
    # at least ~5 pixels per lane width, so a lane stays visible on a large floor
    dpi = int(min(200, max(100, 5 * width_m / lane_w / panel_w)))
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=dpi)
    return path
