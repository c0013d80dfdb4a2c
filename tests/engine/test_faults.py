"""Fault models: each draws from its own stream, emits its events, and keeps its rates."""

from __future__ import annotations

import numpy as np
import pytest

from whsumo.config import UncertaintyConfig, parse_scenario
from whsumo.engine.faults import (
    EventDelays,
    PaperDelays,
    PaperLinkLoss,
    PerRobotLinkLoss,
    fault_injector,
)
from whsumo.errors import InputError
from whsumo.plan.contract import DELAY, LINK_BACK, LINK_LOST


def rng(seed: int = 1) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_paper_delays_hold_a_fraction_fm_for_one_step_each():
    model = PaperDelays(0.02, rng())
    held = []
    for step in range(1, 2001):
        delayed, events = model.draw(step, 500)
        assert sorted(e.robot for e in events) == np.flatnonzero(delayed).tolist()
        assert all(e.kind == DELAY and e.duration == 1 and e.step == step for e in events)
        held.append(delayed.mean())
    assert abs(np.mean(held) - 0.02) < 0.002


def test_paper_delays_draw_exactly_what_the_paper_model_drew():
    """The default model consumes its stream as whsumo always did: same seed, same robots."""
    a, b = PaperDelays(0.03, rng(5)), rng(5)
    for step in range(1, 50):
        assert np.array_equal(a.draw(step, 100)[0], b.random(100) < 0.03)


@pytest.mark.parametrize("arrivals", ["bernoulli", "poisson"])
def test_event_delays_last_their_drawn_duration(arrivals):
    config = UncertaintyConfig(model=arrivals, delay_p=0.01, delay_min=2, delay_max=4)
    model = EventDelays(config, 200, rng(2))
    remaining = np.zeros(200, dtype=int)
    durations = []
    for step in range(1, 3001):
        delayed, events = model.draw(step, 200)
        for event in events:
            remaining[event.robot] += event.duration
            durations.append(event.duration)
        assert np.array_equal(delayed, remaining > 0)  # delayed exactly while owed steps
        remaining[remaining > 0] -= 1
    assert set(durations) == {2, 3, 4}
    assert abs(len(durations) / (3000 * 200) - 0.01) < 0.002  # ~ delay_p events per robot-step


def test_gaussian_delay_durations_are_whole_steps_of_at_least_one():
    config = UncertaintyConfig(
        model="bernoulli", delay_p=0.2, delay_duration="gaussian", delay_mean=3.0, delay_sd=2.0
    )
    model = EventDelays(config, 100, rng(3))
    durations = [e.duration for step in range(1, 300) for e in model.draw(step, 100)[1]]
    assert min(durations) >= 1 and isinstance(durations[0], int)
    assert 2.5 < np.mean(durations) < 3.7  # clipped at 1: a little above the mean


def test_paper_link_loss_takes_one_link_per_step_and_gives_back_with_fc():
    model = PaperLinkLoss(0.25, active=True, rng=rng(4))
    connected = [True] * 300
    offline = []
    for step in range(1, 2001):
        events = model.draw(step, connected)
        lost = [e for e in events if e.kind == LINK_LOST]
        back = [e.robot for e in events if e.kind == LINK_BACK]
        assert len(lost) == 1 and not connected[lost[0].robot]
        assert back == sorted(back) and all(connected[r] or r == lost[0].robot for r in back)
        offline.append(connected.count(False))
    # a steady state of about 1 / f_c robots offline, whatever the fleet size
    assert abs(np.mean(offline[500:]) - 1 / 0.25) < 0.5


def test_paper_link_loss_is_off_at_level_zero():
    config = parse_scenario({"name": "x", "uncertainty": {"level": 0}}).uncertainty
    injector = fault_injector(config, 10, rng(), rng(2))
    assert all(injector.links(step) == [] for step in range(1, 100))
    assert injector.connected == [True] * 10


def test_per_robot_link_loss_has_rate_p_per_connected_robot():
    model = PerRobotLinkLoss(0.01, 0.5, rng(6))
    connected = [True] * 1000
    lost = 0
    exposed = 0
    for step in range(1, 501):
        exposed += connected.count(True)
        lost += sum(1 for e in model.draw(step, connected) if e.kind == LINK_LOST)
    assert abs(lost / exposed - 0.01) < 0.001
    # in steady state ~ p / (p + f_c) of the fleet is offline: a handful of robots, not 1/f_c
    assert 10 < connected.count(False) < 35


def test_scenario_selects_the_models():
    scenario = parse_scenario(
        {
            "name": "x",
            "uncertainty": {
                "level": 2,
                "model": "poisson",
                "delay_p": 0.05,
                "link_model": "per_robot",
                "link_p": 0.002,
            },
        }
    )
    injector = fault_injector(scenario.uncertainty, 4, rng(), rng(2))
    assert isinstance(injector.delay_model, EventDelays)
    assert isinstance(injector.link_model, PerRobotLinkLoss)
    assert injector.link_model.p == 0.002 and injector.link_model.fc == 0.25


@pytest.mark.parametrize(
    "table, key",
    [
        ({"model": "weibull"}, "uncertainty.model"),
        ({"link_model": "all"}, "uncertainty.link_model"),
        ({"model": "bernoulli", "delay_p": 1.5}, "uncertainty.delay_p"),
        ({"delay_min": 4, "delay_max": 2}, "uncertainty.delay_max"),
        ({"delay_duration": "exp"}, "uncertainty.delay_duration"),
        ({"link_p": -0.1}, "uncertainty.link_p"),
    ],
)
def test_bad_fault_model_keys_are_named(table, key):
    with pytest.raises(InputError) as caught:
        parse_scenario({"name": "x", "uncertainty": table}, source="f.toml")
    assert caught.value.key == key and caught.value.source == "f.toml"


def test_a_runs_fault_events_are_recorded_in_faults_csv(tmp_path):
    import csv

    from whsumo.api import run

    scenario = parse_scenario(
        {
            "name": "f",
            "seed": 4,
            "layout": {
                "floor_m": [30.0, 18.0],
                "face_cells": 6,
                "robot": {"blocks": 2, "block_size": 6},
                "task": {"blocks": 6, "block_size": 6},
                "working": {"blocks": 2, "block_size": 4},
            },
            "fleet": {"robots": 8},
            "tasks": {"count": 10, "frequency": 0.5},
            "uncertainty": {"level": 3},
        }
    )
    run(scenario, engine="discrete", out_dir=tmp_path / "r")
    with (tmp_path / "r" / "faults.csv").open() as handle:
        events = list(csv.DictReader(handle))
    with (tmp_path / "r" / "steps.csv").open() as handle:
        steps = list(csv.DictReader(handle))
    lost = [e for e in events if e["event"] == LINK_LOST]
    back = [e for e in events if e["event"] == LINK_BACK]
    delays = [e for e in events if e["event"] == DELAY]
    # the paper's model: one link lost before a step, unless every robot is offline already
    per_step = [int(e["step"]) for e in lost]
    assert len(per_step) == len(set(per_step)) and len(lost) > 0.9 * len(steps)
    assert 0 < len(back) <= len(lost) and delays
    # replaying the link events gives every step's offline count in steps.csv
    offline: dict[int, bool] = {}
    by_step: dict[int, list[dict]] = {}
    for e in events:
        by_step.setdefault(int(e["step"]), []).append(e)
    for row in steps:
        for e in by_step.get(int(row["step"]), []):
            if e["event"] in (LINK_LOST, LINK_BACK):
                offline[int(e["robot"])] = e["event"] == LINK_LOST
        assert sum(offline.values()) == int(row["lost"]), row["step"]
