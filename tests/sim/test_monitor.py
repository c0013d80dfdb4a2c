"""The independent collision monitor: pairs closer than a robot's length, counted once each.

The SUMO test drives two robots head-on along the two opposite edges of one corridor (centred
on the same line, as a corridor one robot wide is): SUMO's own collision check compares only
vehicles on one lane or foes at a junction, so it misses them; the monitor must not.
"""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.net.binaries import sumo_binary
from whsumo.sim.monitor import CollisionMonitor, close_pairs


def test_pairs_nearer_than_the_length_and_no_others():
    centres = np.array([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0], [3.0, 0.8], [10.0, 10.0]])
    # 0-1 at 0.5 m are in contact; 2-3 at exactly 0.8 m touch without overlapping
    assert close_pairs(centres, 0.8) == {(0, 1)}
    assert close_pairs(centres, 0.81) == {(0, 1), (2, 3)}
    assert close_pairs(centres[:1], 0.8) == set()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 20), st.floats(0, 20)), min_size=0, max_size=40))
def test_pairs_are_those_of_a_brute_force_comparison(points):
    centres = np.array(points, dtype=float).reshape(-1, 2)
    brute = {
        (i, j)
        for i in range(len(centres))
        for j in range(i + 1, len(centres))
        if np.hypot(*(centres[i] - centres[j])) < 0.8 * (1 - 1e-6)
    }
    assert close_pairs(centres, 0.8) == brute


def test_a_contact_is_counted_once_while_it_lasts_and_again_when_it_begins_again():
    monitor = CollisionMonitor(["a", "b"], length_m=0.8)
    apart, near = np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([[0.0, 0.0], [0.3, 0.0]])
    counts = [monitor.take(t, c) for t, c in enumerate([apart, near, near, apart, near])]
    assert counts == [0, 1, 0, 0, 1]
    assert monitor.count.contacts == 2 and monitor.count.samples == 5
    assert monitor.count.first == [(1, 0, 1, 0.3), (4, 0, 1, 0.3)]


def _corridor(folder):
    """A 30 m corridor as two opposite one-lane edges on one centre line, and two robots
    driving towards each other on them."""
    nodes = ET.Element("nodes")
    for node, x in (("w", 0), ("e", 30)):
        ET.SubElement(nodes, "node", id=node, x=str(x), y="0", type="priority")
    edges = ET.Element("edges")
    for edge, a, b, shape in (("we", "w", "e", "0,0 30,0"), ("ew", "e", "w", "30,0 0,0")):
        element = ET.SubElement(
            edges,
            "edge",
            id=edge,
            attrib={"from": a, "to": b},
            numLanes="1",
            width="1.0",
            spreadType="center",
            speed="1.0",
        )
        ET.SubElement(element, "lane", index="0", shape=shape)  # on the corridor's centre line
    ET.ElementTree(nodes).write(folder / "c.nod.xml")
    ET.ElementTree(edges).write(folder / "c.edg.xml")
    subprocess.run(
        [
            str(sumo_binary("netconvert")),
            "-n",
            "c.nod.xml",
            "-e",
            "c.edg.xml",
            "-o",
            "c.net.xml",
            "--no-turnarounds",
            "true",
        ],
        cwd=folder,
        check=True,
        capture_output=True,
    )
    routes = ET.Element("routes")
    ET.SubElement(
        routes,
        "vType",
        id="robot",
        length="0.8",
        width="0.6",
        maxSpeed="1.0",
        accel="1.0",
        decel="1.5",
        minGap="0.05",
        tau="0.25",
    )
    for vid, edge in (("r0", "we"), ("r1", "ew")):
        ET.SubElement(
            routes,
            "vehicle",
            id=vid,
            type="robot",
            depart="0",
            departPos="1",
            departSpeed="1.0",
            route=edge,
        )
    for rid in ("we", "ew"):
        ET.SubElement(routes, "route", id=rid, edges=rid)
    routes[:] = sorted(routes, key=lambda e: {"vType": 0, "route": 1}.get(e.tag, 2))
    ET.ElementTree(routes).write(folder / "c.rou.xml")


@pytest.mark.sumo
def test_two_robots_meeting_head_on_are_counted_where_sumo_sees_nothing(tmp_path):
    import libsumo

    _corridor(tmp_path)
    libsumo.start(
        [
            str(sumo_binary("sumo")),
            "-n",
            str(tmp_path / "c.net.xml"),
            "-r",
            str(tmp_path / "c.rou.xml"),
            "--step-length",
            "0.25",
            "--collision.action",
            "warn",
            "--no-step-log",
            "true",
            "--no-warnings",
            "true",
        ]
    )
    try:
        libsumo.simulationStep()
        monitor = CollisionMonitor(["r0", "r1"], length_m=0.8)
        sumo_collisions = 0
        for _ in range(120):  # 30 s: they meet after about 14 s
            libsumo.simulationStep()
            sumo_collisions += len(libsumo.simulation.getCollisions())
            monitor.sample(libsumo.simulation.getTime())
    finally:
        libsumo.close()
    assert sumo_collisions == 0
    assert monitor.count.contacts == 1
    time, a, b, gap = monitor.count.first[0]
    assert (a, b) == (0, 1) and 13.0 < time < 16.0 and gap < 0.8


def test_a_robot_without_a_position_is_in_no_contact():
    monitor = CollisionMonitor(["a", "b", "c"], length_m=0.8)
    centres = np.array([[0.0, 0.0], [np.nan, np.nan], [np.nan, np.nan]])
    assert monitor.take(0.0, centres) == 0
    centres[2] = (0.2, 0.0)
    assert monitor.take(1.0, centres) == 1 and monitor.count.first == [(1.0, 0, 2, 0.2)]
