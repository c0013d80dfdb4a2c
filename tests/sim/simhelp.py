"""Helpers of the SUMO co-simulation tests and experiments (imported by name: tests/ is not a
package): small 1 m-cell floors, and distances along a route of SUMO edges."""

from __future__ import annotations

from pathlib import Path

from whsumo.config import Scenario, parse_scenario
from whsumo.layout import build_layout
from whsumo.layout.floor import Layout
from whsumo.net import export_scenario


def grid_scenario(
    name: str = "tiny",
    *,
    face_cells: int = 12,
    robots: int = 6,
    floor_m: tuple[float, float] = (30.0, 14.0),
    **sim,
) -> Scenario:
    """A small grid floor of 1 m cells (robots 0.8 m, 1 m/s, the paper's drive)."""
    raw = {
        "name": name,
        "seed": 3,
        "layout": {
            "floor_m": list(floor_m),
            "cell_m": 1.0,
            "face_cells": face_cells,
            "robot": {"blocks": 2, "block_size": face_cells},
            "task": {"blocks": 4, "block_size": face_cells},
            "working": {"blocks": 2, "block_size": 2},
        },
        "fleet": {"robots": robots},
        "tasks": {"count": 3},
        "sim": {"max_steps": 400, **sim},
    }
    return parse_scenario(raw, source=f"<{name}>")


def export_grid(out: Path, **kwargs) -> tuple[Scenario, Layout, Path]:
    """Export `grid_scenario(**kwargs)` into `out`; (scenario, layout, export folder)."""
    scenario = grid_scenario(**kwargs)
    layout = build_layout(scenario)
    export_scenario(scenario, out, layout=layout)
    return scenario, layout, out


class RouteLine:
    """A route of SUMO edges as one line: the lanes driven (internal junction lanes included)
    with their start offsets, so that a distance along the route is a (lane, position)."""

    def __init__(self, net, edges: list[str]) -> None:
        self.edges = list(edges)
        self.lanes: list[tuple[str, float, float, bool]] = []  # lane, offset, length, internal
        offset = 0.0
        for k, edge in enumerate(self.edges):
            lane = net.getEdge(edge).getLane(0)
            self.lanes.append((lane.getID(), offset, lane.getLength(), False))
            offset += lane.getLength()
            if k + 1 < len(self.edges):
                nxt = net.getEdge(self.edges[k + 1])
                conns = [c for c in lane.getOutgoing() if c.getTo() == nxt]
                via = net.getLane(conns[0].getViaLaneID())
                self.lanes.append((via.getID(), offset, via.getLength(), True))
                offset += via.getLength()
        self.length = offset

    def distance(self, lane: str, pos: float) -> float:
        """The route distance of position `pos` on `lane`."""
        for lane_id, offset, _, _ in self.lanes:
            if lane_id == lane:
                return offset + pos
        raise KeyError(lane)

    def authority(self, distance: float) -> tuple[str, float]:
        """A stop place at `distance` along the route; one inside a junction moves to 1 m into
        the lane after it (a robot may not stop inside a junction)."""
        distance = min(distance, self.length)
        for lane_id, offset, length, internal in self.lanes:
            if distance <= offset + length + 1e-9:
                if not internal:
                    return lane_id, round(distance - offset, 6)
                break
        k = next(i for i, item in enumerate(self.lanes) if item[0] == lane_id)
        nxt = self.lanes[k + 1]
        return nxt[0], min(1.0, nxt[2])


def cell_route(layout: Layout, start_cell: int, goal_cell: int) -> list[int]:
    """The planner's shortest cell path from `start_cell` to `goal_cell`."""
    import networkx as nx

    return nx.shortest_path(layout.graph, start_cell, goal_cell)


def path_edges(layout: Layout, cells: list[int]) -> list[str]:
    """The SUMO edges a cell path drives along, in order."""
    from whsumo.net import edge_id

    edges: list[str] = []
    for cell in cells:
        link = int(layout.link_of[cell])
        if link >= 0 and (not edges or edges[-1] != edge_id(link)):
            edges.append(edge_id(link))
    return edges


def authority_cell(layout: Layout, path: list[int], index: int, ahead: int) -> int:
    """The cell `ahead` cells after path[index], moved past any junction cells it lands on
    (a robot may not stop inside a junction), capped at the path's last lane cell."""
    from whsumo.layout.model import CellKind

    k = min(index + ahead, len(path) - 1)
    while k < len(path) - 1 and layout.kind[path[k]] == CellKind.JUNCTION:
        k += 1
    while layout.kind[path[k]] == CellKind.BAY:
        k -= 1
    return path[k]
