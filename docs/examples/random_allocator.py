"""A policy of one's own: tasks go to a free robot drawn at random, not to the nearest one.

Run it (both worlds, the lab scenario):  python docs/examples/random_allocator.py
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

import whsumo
from whsumo.plan.floor_index import FloorIndex
from whsumo.plan.tasks import Task


class RandomFreeRobot:
    """An `Allocator` (whsumo.plan.policies): every task C3 allows now goes, in priority order,
    to a free robot drawn at random from its own seeded generator."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def allocate(
        self, offers: Iterable[tuple[Task, int]], free_at: dict[int, int], floor: FloorIndex
    ) -> Iterator[tuple[Task, int, int]]:
        for task, working in offers:
            if not free_at:
                return  # no free robot left: the other tasks wait for the next step
            cells = sorted(free_at)  # sorted: the same draw gives the same robot every run
            cell = cells[int(self.rng.integers(len(cells)))]
            yield task, working, free_at.pop(cell)


def compare(
    scenario_name: str = "lab", engines: tuple[str, ...] = ("discrete", "sumo")
) -> dict[str, dict[str, whsumo.Summary]]:
    """Nearest-free-robot vs random allocation on `scenario_name`, in each engine."""
    scenario = whsumo.load_scenario(scenario_name)
    out: dict[str, dict[str, whsumo.Summary]] = {}
    for engine in engines:
        nearest = whsumo.run(scenario, engine=engine).summary
        drawn = whsumo.run(scenario, engine=engine, allocator=RandomFreeRobot(seed=7)).summary
        out[engine] = {"nearest": nearest, "random": drawn}
    return out


def lines(compared: dict[str, dict[str, whsumo.Summary]]) -> list[str]:
    """One line per engine and allocator: outcome, tasks, makespan, waiting time, planner
    errors (commands the world refused as illegal on the floor)."""
    keys = ("outcome", "tasks_finished", "makespan", "ave_task_waiting_time", "planner_errors")
    return [
        f"{engine:9} {name:8} " + "  ".join(f"{k} {getattr(summary, k)}" for k in keys)
        for engine, runs in compared.items()
        for name, summary in runs.items()
    ]


if __name__ == "__main__":
    print("\n".join(lines(compare())))
