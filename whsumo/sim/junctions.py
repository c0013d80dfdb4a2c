"""Which junction connections conflict, read from the exported .net.xml (sumolib, no libsumo).

Every SUMO junction lists its connections (incoming lane -> outgoing lane, driven along one
internal lane `via`) in link-index order, and for each a `<request>` with two bit strings over
all link indices (rightmost character = link 0): `foes` (the two paths cross or merge, so they
may not be driven at the same time) and `response` (this link must yield to that one). A
coordinator that reserves connections rather than whole junctions may let non-foe connections
run together (e.g. all four right turns) and must serialise foes itself instead of leaving it to
SUMO's right-of-way, which brakes robots the planner expected to move.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Connection:
    """One way through a junction: link `index`, from edge -> to edge along internal lane `via`,
    `direction` as SUMO gives it (s straight, r right, l left, t turnaround)."""

    index: int
    from_edge: str
    to_edge: str
    via: str
    direction: str
    length: float
    # where a robot drives on it (x, y metres): the internal lane's shape, and the shapes of the
    # lanes it comes from and goes to (a robot's body reaches onto both while it crosses)
    shape: tuple[tuple[float, float], ...] = ()
    from_shape: tuple[tuple[float, float], ...] = ()
    to_shape: tuple[tuple[float, float], ...] = ()
    from_lane: str = ""


@dataclass(frozen=True)
class JunctionConflicts:
    """A junction's connections (by link index) and their conflict matrices.

    `foes[i, j]`: connections i and j may not be used at the same time; `yields[i, j]`: i must
    let j go first (SUMO's right of way).
    """

    junction: str
    connections: tuple[Connection, ...]
    foes: np.ndarray
    yields: np.ndarray

    def index(self, from_edge: str, to_edge: str) -> int:
        """The link index of the connection from_edge -> to_edge (KeyError if there is none)."""
        for connection in self.connections:
            if connection.from_edge == from_edge and connection.to_edge == to_edge:
                return connection.index
        raise KeyError(f"{self.junction}: no connection {from_edge} -> {to_edge}")

    def foes_of(self, from_edge: str, to_edge: str) -> tuple[Connection, ...]:
        """The connections that conflict with from_edge -> to_edge."""
        i = self.index(from_edge, to_edge)
        return tuple(c for c in self.connections if self.foes[i, c.index])

    def compatible(self, indices: list[int]) -> bool:
        """Whether the connections `indices` may all be used at the same time."""
        sub = self.foes[np.ix_(indices, indices)]
        return not sub.any()


def junction_conflicts(net_file: str | Path) -> dict[str, JunctionConflicts]:
    """The conflict tables of every junction of `net_file` that has connections.

    Read straight from the net's XML in one pass (a junction's `intLanes` are its internal
    lanes in link-index order, its `<request>`s the bit strings; `<connection via=...>` names
    each internal lane's from and to edge): sumolib's per-link lookups are linear in the
    junction's links and took minutes on a floor of 10,000 robots.
    """
    lengths: dict[str, float] = {}
    shapes: dict[str, tuple[tuple[float, float], ...]] = {}
    junctions: list[tuple[str, list[str], dict[int, tuple[str, str]]]] = []
    via: dict[str, tuple[str, str, str, str, str]] = {}
    for _, element in ET.iterparse(str(net_file), events=("end",)):
        tag = element.tag
        if tag == "lane":
            lane = element.get("id", "")
            shapes[lane] = _points(element.get("shape", ""))
            if lane.startswith(":"):  # an internal lane
                lengths[lane] = float(element.get("length"))
        elif tag == "edge":
            element.clear()
        elif tag == "junction":
            if element.get("type") != "internal":
                lanes = element.get("intLanes", "").split()
                requests = {
                    int(r.get("index")): (r.get("response"), r.get("foes"))
                    for r in element.iter("request")
                }
                junctions.append((element.get("id"), lanes, requests))
            element.clear()
        elif tag == "connection" and element.get("via"):
            via[element.get("via")] = (
                element.get("from"),
                element.get("to"),
                element.get("dir", ""),
                f"{element.get('from')}_{element.get('fromLane', '0')}",
                f"{element.get('to')}_{element.get('toLane', '0')}",
            )
    out: dict[str, JunctionConflicts] = {}
    for junction, lanes, requests in junctions:
        if not lanes:
            continue
        connections = []
        for index, lane in enumerate(lanes):
            from_edge, to_edge, direction, from_lane, to_lane = via[lane]
            connections.append(
                Connection(
                    index,
                    from_edge,
                    to_edge,
                    lane,
                    direction,
                    round(lengths.get(lane, 0.0), 3),
                    shape=shapes.get(lane, ()),
                    from_shape=shapes.get(from_lane, ()),
                    to_shape=shapes.get(to_lane, ()),
                    from_lane=from_lane,
                )
            )
        n = len(lanes)
        foes = np.zeros((n, n), dtype=bool)
        yields = np.zeros((n, n), dtype=bool)
        for i, (response, foe_bits) in requests.items():
            # the rightmost character is link 0
            foes[i] = [bit == "1" for bit in reversed(foe_bits)]
            yields[i] = [bit == "1" for bit in reversed(response)]
        out[junction] = JunctionConflicts(junction, tuple(connections), foes, yields)
    return out


def _points(shape: str) -> tuple[tuple[float, float], ...]:
    """A SUMO shape attribute ("x,y x,y ...") as points."""
    points = []
    for pair in shape.split():
        x, y = pair.split(",")[:2]
        points.append((float(x), float(y)))
    return tuple(points)
