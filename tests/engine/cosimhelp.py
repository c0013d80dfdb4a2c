"""Helpers of the SUMO engine tests (imported by name: tests/ is not a package): small 1 m-cell
floors with scripted tasks, an engine over a fresh export, scripted faults, and searches for
robots whose shortest paths meet at one junction or entryway at the same time."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import networkx as nx
import numpy as np
from hypothesis import strategies as st

from whsumo.api import Simulation, simulation
from whsumo.config import Scenario, parse_scenario
from whsumo.engine.faults import FaultInjector
from whsumo.layout.floor import Layout
from whsumo.layout.model import CellKind
from whsumo.plan.contract import DELAY, LINK_BACK, LINK_LOST, FaultEvent

# Random small warehouses for property tests (`@given(**SMALL_WAREHOUSES)`). One robot loses its
# link every step (the paper's model, made for 1008 robots): a fleet of a handful is then mostly
# offline, so small fleets are tried at the lower levels.
SMALL_WAREHOUSES = {
    "seed": st.integers(0, 10_000),
    "robots": st.integers(6, 12),
    "level": st.integers(0, 2),
    "face": st.integers(6, 9),
    "frequency": st.sampled_from([0.25, 0.5, 1.0, 2.0]),
}


def small(robots: int = 6, tasks: int = 20, level: int = 1, seed: int = 3, **layout):
    """A 30 m x 18 m grid floor with the default 1 m cells and 6-bay faces (engine tests)."""
    raw = {
        "name": "small",
        "seed": seed,
        "layout": {
            "floor_m": [30.0, 18.0],
            "face_cells": 6,
            "robot": {"blocks": 2, "block_size": 6},
            "task": {"blocks": 6, "block_size": 6},
            "working": {"blocks": 2, "block_size": 4},
            **layout,
        },
        "fleet": {"robots": robots},
        "tasks": {"count": tasks, "frequency": 0.5},
        "uncertainty": {"level": level},
        "planner": {"deadlock_steps": 150},
        "sim": {"max_steps": 3000},
    }
    return parse_scenario(raw, source="small.toml")


def strip_scenario(
    *,
    robots: int = 6,
    start: list[str] | None = None,
    fixed: list[dict] | None = None,
    tasks: int = 3,
    level: int = 0,
    seed: int = 3,
    **planner,
) -> Scenario:
    """A 30 m x 14 m grid floor of 1 m cells (12 m faces, 24 robot / 48 task / 4 working
    stations), robots 0.8 m long at 1 m/s."""
    raw = {
        "name": "strip",
        "seed": seed,
        "layout": {
            "floor_m": [30.0, 14.0],
            "cell_m": 1.0,
            "face_cells": 12,
            "robot": {"blocks": 2, "block_size": 12},
            "task": {"blocks": 4, "block_size": 12},
            "working": {"blocks": 2, "block_size": 2},
        },
        "fleet": {"robots": robots, **({"start": start} if start else {})},
        "tasks": {"count": tasks, "frequency": 0.5, **({"fixed": fixed} if fixed else {})},
        "uncertainty": {"level": level},
        "planner": planner,
        "sim": {"max_steps": 600},
    }
    return parse_scenario(raw, source="<strip>")


@contextmanager
def cosim(
    scenario: Scenario, out: Path, faults: FaultInjector | None = None, engine: str = "sumo"
) -> Iterator[Simulation]:
    """A run of `scenario` to step by hand, its SUMO export in `out`/sumo."""
    with simulation(scenario, engine, out_dir=out, faults=faults) as sim:
        yield sim


class ScriptedLinks:
    """A link-loss model that follows a script: `downs` / `ups` map a step to the robots that
    lose / regain their link before it."""

    def __init__(self) -> None:
        self.downs: dict[int, list[int]] = {}
        self.ups: dict[int, list[int]] = {}

    def draw(self, step: int, connected: list[bool]) -> list[FaultEvent]:
        events = []
        for robot in self.ups.get(step, ()):
            connected[robot] = True
            events.append(FaultEvent(step, robot, LINK_BACK))
        for robot in self.downs.get(step, ()):
            connected[robot] = False
            events.append(FaultEvent(step, robot, LINK_LOST))
        return events


class ScriptedDelays:
    """A delay model that follows a script: `delays` maps a step to the robots held in it."""

    def __init__(self) -> None:
        self.delays: dict[int, list[int]] = {}

    def draw(self, step: int, n: int) -> tuple[np.ndarray, list[FaultEvent]]:
        mask = np.zeros(n, dtype=bool)
        mask[self.delays.get(step, [])] = True
        return mask, [FaultEvent(step, r, DELAY, 1) for r in self.delays.get(step, [])]


def scripted_faults(robots: int) -> tuple[FaultInjector, ScriptedLinks, ScriptedDelays]:
    """Faults that strike only where a test says: (injector, its links, its delays)."""
    links, delays = ScriptedLinks(), ScriptedDelays()
    return FaultInjector(robots, delays, links), links, delays


def first_junction_entries(layout: Layout, path: list[int]) -> list[tuple[int, int, tuple]]:
    """(index of the first cell inside, junction id, heading (dx, dy)) of each junction a cell
    path enters."""
    junction_of = {c: j.id for j in layout.junctions for c in j.cells}
    out = []
    for i in range(2, len(path)):
        if path[i] in junction_of and path[i - 1] not in junction_of:
            a, b = path[i - 2], path[i - 1]
            heading = (int(layout.x[b] - layout.x[a]), int(layout.y[b] - layout.y[a]))
            out.append((i, junction_of[path[i]], heading))
    return out


def paths_from(layout: Layout, sources: list[int], goals: list[int]) -> dict:
    """Shortest cell paths (source, goal) -> path on the floor graph."""
    out = {}
    for source in sources:
        tree = nx.single_source_shortest_path(layout.graph, source)
        for goal in goals:
            if goal in tree:
                out[(source, goal)] = tree[goal]
    return out


def greedy_assignment(layout: Layout, robots: list[int], pickups: list[int]) -> list[int]:
    """The robot cell each pickup gets when tasks go in order to the nearest free robot
    (None when a tie makes the choice depend on tie-breaking)."""
    free = list(robots)
    chosen = []
    for pickup in pickups:
        lengths = sorted((nx.shortest_path_length(layout.graph, r, pickup), r) for r in free)
        if len(lengths) > 1 and lengths[0][0] == lengths[1][0]:
            return None
        chosen.append(lengths[0][1])
        free.remove(lengths[0][1])
    return chosen


def crossing_pair(layout: Layout):
    """Two (robot station, task station) trips that enter one junction from perpendicular
    directions at the same step, each the nearest robot of its pickup."""
    robots = [s.cell for s in layout.stations_of_kind("robot")]
    tasks = [s.cell for s in layout.stations_of_kind("task")]
    paths = paths_from(layout, robots, tasks)
    by_entry = defaultdict(list)
    for (robot, task), path in paths.items():
        for index, junction, heading in first_junction_entries(layout, path):
            by_entry[(junction, index)].append((robot, task, heading))
    for (junction, _), trips in sorted(by_entry.items()):
        for a in trips:
            for b in trips:
                if a[0] == b[0] or a[1] == b[1]:
                    continue
                if a[2][0] * b[2][0] + a[2][1] * b[2][1] != 0:
                    continue  # not perpendicular
                if greedy_assignment(layout, [a[0], b[0]], [a[1], b[1]]) == [a[0], b[0]]:
                    return junction, a[:2], b[:2]
    raise AssertionError("no crossing pair on this floor")


def entryway_trio(layout: Layout):
    """Three (robot station, task station) trips through one sector entryway whose shortest
    paths reach it within two steps of each other, each the nearest robot of its pickup."""
    entries = {e for s in layout.sectors for e in s.entryways}
    robots = [s.cell for s in layout.stations_of_kind("robot")]
    tasks = [s.cell for s in layout.stations_of_kind("task")]
    paths = paths_from(layout, robots, tasks)
    by_entry = defaultdict(list)
    for (robot, task), path in paths.items():
        for index, cell in enumerate(path):
            if cell in entries:
                by_entry[cell].append((index, robot, task))
                break
    for entry, trips in sorted(by_entry.items()):
        trips.sort()
        for i in range(len(trips)):
            chosen, used_r, used_t = [], set(), set()
            for index, robot, task in trips[i:]:
                if index - trips[i][0] > 2 or robot in used_r or task in used_t:
                    continue
                chosen.append((robot, task))
                used_r.add(robot)
                used_t.add(task)
                if len(chosen) == 3:
                    break
            if len(chosen) == 3 and greedy_assignment(
                layout, [r for r, _ in chosen], [t for _, t in chosen]
            ) == [r for r, _ in chosen]:
                return entry, chosen
    raise AssertionError("no entryway trio on this floor")


def station_name(layout: Layout, cell: int) -> str:
    return next(s.name for s in layout.stations if s.cell == cell)


def is_junction(layout: Layout, cell: int) -> bool:
    return layout.kind[cell] == CellKind.JUNCTION
