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
    """The conflict tables of every junction of `net_file` that has connections."""
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    out: dict[str, JunctionConflicts] = {}
    for node in net.getNodes():
        if node.getType() == "internal":
            continue
        links = sorted(
            (c for c in node.getConnections() if c.getJunctionIndex() >= 0),
            key=lambda c: c.getJunctionIndex(),
        )
        if not links:
            continue
        connections = tuple(
            Connection(
                c.getJunctionIndex(),
                c.getFrom().getID(),
                c.getTo().getID(),
                c.getViaLaneID(),
                c.getDirection(),
                round(net.getLane(c.getViaLaneID()).getLength(), 3) if c.getViaLaneID() else 0.0,
            )
            for c in links
        )
        n = len(links)
        foes = np.zeros((n, n), dtype=bool)
        yields = np.zeros((n, n), dtype=bool)
        for a in links:
            i = a.getJunctionIndex()
            for b in links:
                j = b.getJunctionIndex()
                foes[i, j] = node.areFoes(i, j)
                yields[i, j] = node.forbids(b, a)
        out[node.getID()] = JunctionConflicts(node.getID(), connections, foes, yields)
    return out
