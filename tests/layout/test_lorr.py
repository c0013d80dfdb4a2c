"""LoRR problem files as published: the JSON, the map, agent and task files it names, its delays
mapped onto `[uncertainty]`, and every bad input one `InputError` naming file, key or line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from lorrhelp import DELAYS, problem

from whsumo.config import parse_scenario
from whsumo.engine.faults import fault_injector
from whsumo.errors import InputError
from whsumo.layout.lorr import (
    LorrDelays,
    problem_summary,
    read_agent_file,
    read_problem,
    read_task_file,
    uncertainty_table,
)


def refusal(path: Path) -> InputError:
    with pytest.raises(InputError) as info:
        read_problem(path)
    assert "\n" not in str(info.value)
    return info.value


def test_a_problem_reads_with_the_files_it_names(tmp_path: Path) -> None:
    p = read_problem(problem(tmp_path))
    assert (p.grid.height, p.grid.width, p.free_cells) == (5, 6, 12)
    assert p.team_size == 3
    assert p.starts == (7, 10, 21)  # the first teamSize of the file's 4
    assert p.tasks == ((8, 15), (14,), (20, 9, 22))
    assert p.revealed_tasks == 4  # int(1.5 x 3)
    assert p.position(21) == (3, 3)
    assert p.agent_file.endswith("agents/room_3.agents")
    assert p.delays == LorrDelays(3, 1, 5, "bernoulli", 0.02, 2.0, "gaussian", 0.5, 0.35)
    assert p.unmodelled == {"agentCounter": 10, "version": "2026 LoRR"}


def test_the_standalone_readers_read_every_entry(tmp_path: Path) -> None:
    path = problem(tmp_path, agents="\ufeff4\n7\n10\n21\n16\n")  # a byte-order mark first
    assert read_agent_file(path.parent / "agents/room_3.agents") == (7, 10, 21, 16)
    assert read_task_file(path.parent / "tasks/room.tasks") == ((8, 15), (14,), (20, 9, 22))


def test_defaults_and_unknown_keys_are_named(tmp_path: Path) -> None:
    path = problem(
        tmp_path,
        numTasksReveal=None,
        agentSize=None,
        delayConfig={**DELAYS, "burst": 4},
        maxCounter=5,
        taskAssignmentStrategy="greedy",
    )
    p = read_problem(path)
    assert (p.reveal, p.revealed_tasks, p.agent_size) == (1.0, 3, 1.0)
    assert p.unmodelled == {
        "agentCounter": 10,
        "version": "2026 LoRR",
        "maxCounter": 5,
        "taskAssignmentStrategy": "greedy",
        "delayConfig.burst": 4,
    }
    summary = "\n".join(problem_summary(p))
    for named in ("agentCounter = 10", "maxCounter = 5", '"greedy"', "delayConfig.burst = 4"):
        assert named in summary


def test_the_summary_counts_what_was_read(tmp_path: Path) -> None:
    lines = problem_summary(read_problem(problem(tmp_path)))
    assert lines[0].endswith("5 x 6, 12 free cells")
    assert lines[1].startswith("robots: 3 ")
    assert "3 from" in lines[2] and "1-3 errands per task (mean 2.00)" in lines[2]
    assert lines[3].startswith("revealed at once: 4 tasks")
    assert 'model = "bernoulli", delay_p = 0.02' in lines[4]
    assert lines[-1] == 'not modelled by whsumo: agentCounter = 10, version = "2026 LoRR"'


def test_bernoulli_gaussian_delays_map_onto_the_event_model() -> None:
    delays = LorrDelays(0, 1, 5, "bernoulli", 0.02, 2.0, "gaussian", 0.5, 0.35)
    table, unmapped = uncertainty_table(delays, 200)
    assert table == {
        "level": 0,
        "model": "bernoulli",
        "delay_p": 0.02,
        "delay_duration": "gaussian",
        "delay_mean": 3.0,  # 1 + 4 x 0.5
        "delay_sd": pytest.approx(1.4),  # 4 x 0.35
    }
    assert any("seed 0" in note for note in unmapped)
    assert any("clamps a delay to 1-5 steps" in note for note in unmapped)
    scenario = parse_scenario({"uncertainty": table})  # a valid [uncertainty] table
    assert scenario.uncertainty.rates == (0.0, 1.0)  # no link loss: LoRR has none


def test_poisson_delays_spread_the_fleet_rate_over_the_robots() -> None:
    given = LorrDelays(0, 2, 2, "poisson", 0.5, 4.0, "gaussian", 0.5, 0.2)
    table, unmapped = uncertainty_table(given, 200)
    assert table["model"] == "poisson" and table["delay_p"] == pytest.approx(0.02)
    # one duration only: uniform 2-2, as LoRR always takes minDelay then
    assert (table["delay_duration"], table["delay_min"], table["delay_max"]) == ("uniform", 2, 2)
    assert any("Poisson(4)" in note for note in unmapped)
    inferred = LorrDelays(0, 1, 3, "poisson", 0.01, None, "uniform", 0.5, 0.0)
    assert uncertainty_table(inferred, 100).table["delay_p"] == pytest.approx(0.01)  # 100 x 0.01


def test_the_mapped_delays_hold_robots_in_whsumo() -> None:
    delays = LorrDelays(0, 2, 4, "bernoulli", 0.5, None, "uniform", 0.5, 0.0)
    scenario = parse_scenario({"uncertainty": uncertainty_table(delays, 50).table})
    rng = np.random.default_rng(1)
    injector = fault_injector(scenario.uncertainty, 50, rng, np.random.default_rng(2))
    events = []
    for step in range(20):
        held, new = injector.delays(step)
        assert 0 < held.sum() <= 50
        events += new
    assert events and {e.duration for e in events} <= {2, 3, 4}
    assert injector.links(20) == []  # links stay up


def test_no_delay_config_means_no_delays(tmp_path: Path) -> None:
    p = read_problem(problem(tmp_path, delayConfig=None))
    assert p.delays is None
    assert uncertainty_table(p.delays, p.team_size).table == {"level": 0}


def test_a_start_on_a_wall(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, agents="3\n7\n0\n21\n"))
    assert error.source.endswith("room_3.agents") and error.key == "line 3"
    assert error.reason == "start 0 (map 0:0) is on a wall ('@')"


def test_fewer_starts_than_the_team(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, agents="# v\n2\n7\n10\n"))
    assert error.key == "line 2"
    assert error.reason == "holds 2 starts, fewer than the problem's teamSize of 3"


def test_more_robots_than_free_cells(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, teamSize=13, agents="13\n" + "7\n" * 13))
    assert error.key == "teamSize" and error.reason.startswith("13 robots do not fit the 12 free")


def test_two_robots_on_one_start(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, agents="3\n7\n10\n7\n"))
    assert error.key == "line 4" and "also line 2's" in error.reason


def test_an_agent_file_shorter_than_its_count(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, agents="5\n7\n10\n21\n"))
    assert error.source.endswith("room_3.agents") and error.key == "line 1"
    assert error.reason == "the count says 5 lines follow, the file has 3"


def test_a_negative_start(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, agents="3\n7\n-10\n21\n"))
    assert error.key == "line 3" and "the start is a negative location" in error.reason


def test_an_errand_on_a_wall(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, tasks="2\n8,15\n14,12\n"))
    assert error.source.endswith("room.tasks") and error.key == "line 3"
    assert error.reason == "errand 2 12 (map 2:0) is on a wall ('@')"


def test_an_errand_off_the_map(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, tasks="2\n8,30\n14\n"))
    assert error.key == "line 2"
    assert error.reason.startswith("errand 2 30 is off the map: the 5 x 6 map has locations 0-29")


def test_a_task_line_with_a_non_number(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, tasks="2\n8,15\n14,x9\n"))
    assert error.key == "line 3" and "errand 2 of the task is not a location" in error.reason
    assert "'x9'" in error.reason


def test_a_negative_errand(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, tasks="1\n-8\n"))
    assert error.key == "line 2" and "errand 1 of the task is a negative location" in error.reason


def test_a_task_file_shorter_than_its_count(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, tasks="4\n8\n9\n"))
    assert error.key == "line 1" and "the count says 4 lines follow, the file has 2" in error.reason


@pytest.mark.parametrize(
    ("key", "value", "reason"),
    [
        ("teamSize", "200", 'must be a whole number, got the string "200"'),
        ("teamSize", True, "must be a whole number, got the boolean true"),
        ("teamSize", 2.5, "must be a whole number, got the number 2.5"),
        ("teamSize", 0, "must be >= 1, got 0"),
        ("numTasksReveal", "1", 'must be a number, got the string "1"'),
        ("numTasksReveal", 0.1, "reveals no task"),
        ("agentSize", -1.0, "must be > 0, got -1.0"),
        ("mapFile", 5, "must be a file path (a string), got the number 5"),
        ("agentFile", None, "missing"),
        ("delayConfig", [1], "must be an object, got an array"),
    ],
)
def test_a_json_key_of_the_wrong_type(tmp_path: Path, key: str, value, reason: str) -> None:
    error = refusal(problem(tmp_path, **{key: value}))
    assert error.source.endswith("room_3.json") and error.key == key
    assert reason in error.reason


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("pDelay", True, "must be a number, got the boolean true"),
        ("pDelay", 1.5, "is a probability: must be <= 1"),
        ("eventModel", "gamma", 'must be one of bernoulli, poisson, got the string "gamma"'),
        ("maxDelay", 0, "must be >= 1, got 0"),
        ("gaussMeanRatio", 2.0, "must be in [0, 1]"),
    ],
)
def test_a_delay_key_of_the_wrong_type(tmp_path: Path, name: str, value, reason: str) -> None:
    error = refusal(problem(tmp_path, delayConfig={**DELAYS, name: value}))
    assert error.key == f"delayConfig.{name}" and reason in error.reason


def test_a_missing_map_file(tmp_path: Path) -> None:
    error = refusal(problem(tmp_path, mapFile="maps/gone.map"))
    assert error.source.endswith("room_3.json") and error.key == "mapFile"
    assert error.reason.startswith("no such map file: ") and error.reason.endswith("gone.map")


def test_json_that_is_not_json(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{\n  "teamSize": 3,\n  "mapFile": maps/room.map\n}\n', encoding="utf-8")
    error = refusal(path)
    assert error.key == "line 3:col 14" and error.reason.startswith("not JSON: Expecting value")


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ('{"teamSize": 3, "teamSize": 4}', "key 'teamSize' given twice"),
        ('{"teamSize": NaN}', "NaN is not a JSON number"),
        ("[1, 2]", "a LoRR problem is a JSON object, got an array"),
    ],
)
def test_json_that_is_no_problem(tmp_path: Path, text: str, reason: str) -> None:
    path = tmp_path / "odd.json"
    path.write_text(text, encoding="utf-8")
    assert reason in refusal(path).reason
