"""Policies of one's own through the public API: the docs' worked example, in both worlds."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from docshelp import console_block

import whsumo
from whsumo.layout import build_layout
from whsumo.plan.policies import SectorRouter

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "random_allocator.py"


def _example():
    spec = importlib.util.spec_from_file_location("random_allocator", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.sumo
def test_the_docs_random_allocator_runs_in_both_worlds():
    example = _example()
    runs = example.compare("lab")
    assert set(runs) == {"discrete", "sumo"}
    for engine, pair in runs.items():
        for name, summary in pair.items():
            assert summary.outcome == "finished", (engine, name)
            assert summary.tasks_finished == 12 and summary.conflicts == 0, (engine, name)
    assert runs["sumo"]["random"].collisions == 0
    shown = console_block(EXAMPLE.parents[1] / "policies.md")
    assert shown == example.lines(runs)  # the docs show what the example prints today


def test_the_random_allocator_changes_who_gets_what_and_is_reproducible():
    example = _example()
    lab = whsumo.load_scenario("lab")
    nearest = whsumo.run(lab, engine="discrete")
    drawn = [
        whsumo.run(lab, engine="discrete", allocator=example.RandomFreeRobot(seed=7))
        for _ in range(2)
    ]
    assert drawn[0].tasks == drawn[1].tasks  # its own seeded generator: same draws
    assert [t["robot"] for t in drawn[0].tasks] != [t["robot"] for t in nearest.tasks]


def test_a_router_without_heat_is_the_shortest_path_baseline():
    lab = whsumo.load_scenario("lab").with_overrides(uncertainty={"level": 2})
    graph = build_layout(lab).sector_graph()
    mine = whsumo.run(lab, engine="discrete", router=SectorRouter(graph, kh=0.0, kl=0.0))
    shipped = whsumo.run(lab.with_overrides(planner={"kh": 0.0, "kl": 0.0}), engine="discrete")
    assert mine.tasks == shipped.tasks


def test_an_allocator_that_hands_out_a_busy_robot_is_refused():
    class Greedy:
        def allocate(self, offers, free_at, floor):
            for task, working in offers:
                yield task, working, 0  # robot 0, free or not

    with pytest.raises(RuntimeError, match="not free"):
        whsumo.run(whsumo.load_scenario("lab"), engine="discrete", allocator=Greedy())


def test_the_baseline_controller_has_no_router_to_replace():
    with pytest.raises(whsumo.errors.InputError, match="no router"):
        whsumo.run(whsumo.load_scenario("lab"), engine="sumo", controller="sumo", router=object())
