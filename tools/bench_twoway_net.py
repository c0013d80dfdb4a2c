"""Measure candidate SUMO networks of a two-way grid floor: build, load, step, memory, positions.

    python tools/bench_twoway_net.py MAP [--robots N] [--steps S] [--encoding a,b,c]

Encodings: (a) a junction per branch cell, two opposite one-lane edges per corridor, both lanes
on the cell centres (the export's); (b) a junction per cell, two opposite edges per pair of
adjacent cells (lanes on the centres); (c) as (a) but netconvert places the lanes itself
(spreadType "right": the two directions side by side, half a lane off the centres). Each
encoding runs in a child process of its own, so its peak memory is its own. Per encoding:
junctions and edges, netconvert wall and CPU, SUMO's load (net and N robots) wall and CPU, the
mean SUMO step with the robots driving (wall and CPU ms), peak memory, and the position error:
the distance between the centre of a robot stopped at a cell (front at the cell's end on its
lane, where an authority puts it) and the cell's centre, mean and max. Robots stand on N
distinct cells where a stop can lie (lane cells; in (b) the lane before each cell's junction)
and then drive a random walk of edges.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "net"))
sys.path.insert(0, str(ROOT / "tools"))

from twoway_candidates import corridors, write_two_way_plain  # noqa: E402
from twoway_turns import (  # noqa: E402
    PASSAGE_OPTIONS,
    passage_edge_id,
    passages,
    write_passage_plain,
)
from twowayhelp import two_way_layout  # noqa: E402

from whsumo.layout.gridmap import read_map  # noqa: E402
from whsumo.net.binaries import sumo_binary  # noqa: E402
from whsumo.net.netconvert import NETCONVERT_OPTIONS  # noqa: E402
from whsumo.net.twoway import PASSAGE_OPTIONS as STRAIGHT_OPTIONS  # noqa: E402
from whsumo.net.twoway import passage_edge_id as straight_id  # noqa: E402
from whsumo.net.twoway import stand_passage, stand_pos  # noqa: E402
from whsumo.net.twoway import write_passage_plain as write_straight_plain  # noqa: E402
from whsumo.net.xmlio import template, write_xml  # noqa: E402

STEP_S = 0.25
WALK_M = 60.0  # each robot's random walk: more than it drives in the measured steps
MAX_WALK_EDGES = 400
LENGTH, WIDTH = 0.8, 0.6


def _cpu_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _cpu_self() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measure(  # noqa: C901 - one measurement, step by step
    map_path: str, encoding: str, robots: int, steps: int, work: Path, walk_m: float = WALK_M
) -> dict:
    import libsumo
    import sumolib

    grid = read_map(map_path)
    layout = two_way_layout(grid.rows)
    nodes, edges, net_file = work / "n.nod.xml", work / "e.edg.xml", work / "w.net.xml"
    write_xml(template("whsumo.typ.xml"), work / "t.typ.xml", "types")
    if encoding in "de":
        writer = write_passage_plain if encoding == "d" else write_straight_plain
        writer(layout, nodes, edges, work / "c.con.xml", speed=1.0)
        chosen_options = PASSAGE_OPTIONS if encoding == "d" else STRAIGHT_OPTIONS
        options = [f"--{k}={v}" for k, v in chosen_options] + ["-x", "c.con.xml"]
    else:
        net = corridors(layout, every_cell_a_junction=encoding == "b")
        write_two_way_plain(layout, net, nodes, edges, speed=1.0, centre_line=encoding != "c")
        options = [f"--{k}={v}" for k, v in NETCONVERT_OPTIONS]
    options.append("--default.lanewidth=1")
    cpu0, wall0 = _cpu_children(), time.perf_counter()
    done = subprocess.run(
        [str(sumo_binary("netconvert")), "-n", nodes.name, "-e", edges.name, "-t", "t.typ.xml"]
        + ["-o", net_file.name, *options],
        cwd=work,
        capture_output=True,
        text=True,
    )
    netconvert_wall, netconvert_cpu = time.perf_counter() - wall0, _cpu_children() - cpu0
    if done.returncode:
        return {"encoding": encoding, "error": done.stderr.strip().splitlines()[-1]}
    sumo_net = sumolib.net.readNet(str(net_file))
    rng = np.random.default_rng(0)
    # where a robot at each cell stops: (cell, edge, lane position of its front)
    places = []
    if encoding == "e":
        for cell in range(layout.n_cells):
            edge = straight_id(cell, *stand_passage(layout, cell))
            places.append((cell, edge, stand_pos(1.0, LENGTH)))
    elif encoding == "d":
        by_cell: dict[int, list[tuple[int, int]]] = {}
        for cell, entry, exit_ in passages(layout):
            by_cell.setdefault(cell, []).append((entry, exit_))
        for cell, options_ in sorted(by_cell.items()):
            # the straight passage when there is one, else the first
            straight = [
                (p, q)
                for p, q in options_
                if p < 0 or q < 0 or (layout.x[p] == layout.x[q] or layout.y[p] == layout.y[q])
            ]
            entry, exit_ = (straight or options_)[0]
            edge = passage_edge_id(cell, entry, exit_)
            length = sumo_net.getEdge(edge).getLane(0).getLength()
            places.append((cell, edge, 0.5 * length + 0.5 * LENGTH))
    elif encoding == "b":
        into = {}
        for corridor in net.corridors:
            into.setdefault(corridor.end, corridor.forward_edge)
            into.setdefault(corridor.start, corridor.back_edge)
        for cell, edge in sorted(into.items()):
            lane = sumo_net.getEdge(edge).getLane(0)
            places.append((cell, edge, lane.getLength()))
    else:
        from sumolib.geomhelper import polygonOffsetAndDistanceToPoint

        for corridor in net.corridors:
            lane = sumo_net.getEdge(corridor.forward_edge).getLane(0)
            for cell in corridor.cells:
                pos, _ = polygonOffsetAndDistanceToPoint(layout.centre_m(cell), lane.getShape())
                places.append((cell, corridor.forward_edge, min(pos + 0.5, lane.getLength())))
    chosen = sorted(rng.choice(len(places), size=min(robots, len(places)), replace=False))
    routes = ET.Element("routes")
    ET.SubElement(
        routes,
        "vType",
        id="robot",
        length=str(LENGTH),
        width=str(WIDTH),
        maxSpeed="1",
        accel="1",
        decel="1.5",
        emergencyDecel="3",
        tau=str(STEP_S),
        minGap="0.05",
        sigma="0",
    )
    for k, i in enumerate(chosen):
        cell, edge, pos = places[i]
        walk, metres = [edge], 0.0
        # long enough to drive for the whole measurement; (b)'s lanes are cut to almost nothing
        while metres < walk_m and len(walk) < MAX_WALK_EDGES:
            out = sorted(e.getID() for e in sumo_net.getEdge(walk[-1]).getOutgoing())
            if not out:
                break
            walk.append(out[int(rng.integers(len(out)))])
            metres += sumo_net.getEdge(walk[-1]).getLength()
        vehicle = ET.SubElement(
            routes, "vehicle", id=f"r{k}", type="robot", depart="0", departPos="stop"
        )
        ET.SubElement(vehicle, "route", edges=" ".join(walk))
        ET.SubElement(vehicle, "stop", lane=f"{edge}_0", endPos=f"{pos:.3f}", duration="2")
        if len(walk) > 1:  # it stays at the end of its walk (straight passages: at a wall)
            end = sumo_net.getEdge(walk[-1]).getLength() - 0.05
            ET.SubElement(
                vehicle, "stop", lane=f"{walk[-1]}_0", endPos=f"{end:.3f}", duration="1e6"
            )
    ET.ElementTree(routes).write(work / "r.rou.xml")
    cpu0, wall0 = _cpu_self(), time.perf_counter()
    libsumo.start(
        [str(sumo_binary("sumo")), "-n", str(net_file), "-r", str(work / "r.rou.xml")]
        + ["--step-length", str(STEP_S), "--time-to-teleport", "-1", "--no-step-log", "true"]
        + ["--collision.check-junctions", "true", "--collision.action", "warn"]
        + ["--collision.mingap-factor", "0", "--no-warnings", "true"]
    )
    libsumo.simulationStep()  # inserted at their stops
    load_wall, load_cpu = time.perf_counter() - wall0, _cpu_self() - cpu0
    ids = libsumo.vehicle.getIDList()
    errors = []
    for vid in sorted(ids, key=lambda v: int(v[1:])):
        cell = places[chosen[int(vid[1:])]][0]
        fx, fy = libsumo.vehicle.getPosition(vid)
        angle = np.radians(libsumo.vehicle.getAngle(vid))  # SUMO: 0 = north, clockwise
        cx, cy = fx - 0.5 * LENGTH * np.sin(angle), fy - 0.5 * LENGTH * np.cos(angle)
        tx, ty = layout.centre_m(cell)
        errors.append(float(np.hypot(cx - tx, cy - ty)))
    cpu0, wall0 = _cpu_self(), time.perf_counter()
    collisions = 0
    for _ in range(steps):
        libsumo.simulationStep()
        collisions += libsumo.simulation.getCollidingVehiclesNumber()
    step_wall, step_cpu = time.perf_counter() - wall0, _cpu_self() - cpu0
    moving = sum(libsumo.vehicle.getSpeed(v) > 0.05 for v in libsumo.vehicle.getIDList())
    libsumo.close()
    return {
        "encoding": encoding,
        "cells": layout.n_cells,
        "stop_cells": len(places),
        "junctions": len(sumo_net.getNodes()),
        "edges": len(sumo_net.getEdges()),
        "robots": len(ids),
        "netconvert_s": round(netconvert_wall, 2),
        "netconvert_cpu_s": round(netconvert_cpu, 2),
        "load_s": round(load_wall, 2),
        "load_cpu_s": round(load_cpu, 2),
        "step_ms": round(1000 * step_wall / steps, 1),
        "step_cpu_ms": round(1000 * step_cpu / steps, 1),
        "peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "error_mean_m": round(float(np.mean(errors)), 3) if errors else None,
        "error_max_m": round(float(np.max(errors)), 3) if errors else None,
        "moving_at_end": moving,
        "collisions": collisions,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("map", help="a grid map file (MovingAI, RHCR or bare)")
    parser.add_argument("--robots", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=200, help="SUMO steps of 0.25 s to time")
    parser.add_argument("--encoding", default="e,d,a,b,c")
    parser.add_argument(
        "--walk-m", type=float, default=WALK_M, help="each robot's random walk, metres"
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        with tempfile.TemporaryDirectory() as tmp:
            row = measure(args.map, args.encoding, args.robots, args.steps, Path(tmp), args.walk_m)
        print(json.dumps(row))
        return 0
    for encoding in args.encoding.split(","):
        done = subprocess.run(
            [sys.executable, __file__, args.map, "--child", "--encoding", encoding]
            + ["--robots", str(args.robots), "--steps", str(args.steps)]
            + ["--walk-m", str(args.walk_m)],
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        failed = (done.stderr.strip().splitlines() or [""])[-1]
        shown = done.stdout.strip() or f"{encoding}: exit code {done.returncode} {failed}"
        print(shown, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
