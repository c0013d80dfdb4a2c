"""Planning a sweep: points, seeds, keys and the `whsumo run` command of every run."""

from __future__ import annotations

import json
import shlex

import pytest

from whsumo.cli import main
from whsumo.config import apply_overrides, config_key, load_scenario, to_dict
from whsumo.errors import InputError
from whsumo.sweep import TIMING_COLUMNS, SweepSpec, plan_runs, run_seed
from whsumo.sweep.plan import run_command

SEED_A_F5_L1_T1 = 4325491229150133183  # pinned: every process and release derives this one


def test_default_spec_is_the_papers_two_experiments(tmp_path):
    points = plan_runs(SweepSpec(scenario="paper"), tmp_path)
    a = [p for p in points if p.experiment == "A"]
    b = [p for p in points if p.experiment == "B"]
    assert sorted({p.frequency for p in a}) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
    assert {p.level for p in a} == {1} and {p.frequency for p in b} == {5.0}
    assert sorted({p.level for p in b}) == [1, 2, 3, 4, 5]
    assert len(a) == 40 and len(b) == 25 and {p.variant for p in points} == {"heat"}
    config = points[0].config
    assert config["fleet"]["robots"] == 1008 and config["tasks"]["count"] == 3000
    assert len({p.seed for p in points}) == len(points)  # every run its own stream
    assert len({p.key for p in points}) == len(points)


def test_seeds_are_stable_numbers_not_python_hash():
    # Pinned: the same root and coordinates give this seed in every process and release.
    assert run_seed(1, "A", 5.0, 1, 1) == run_seed(1, "A", 5, 1, 1) == SEED_A_F5_L1_T1
    assert run_seed(1, "A", 5.0, 1, 2) != run_seed(1, "A", 5.0, 1, 1)
    assert run_seed(2, "A", 5.0, 1, 1) != run_seed(1, "A", 5.0, 1, 1)
    assert run_seed(1, "B", 5.0, 1, 1) != run_seed(1, "A", 5.0, 1, 1)


def test_baseline_shares_the_seed_and_differs_in_weights_and_key(tiny, tmp_path):
    points = plan_runs(
        SweepSpec(
            scenario=str(tiny), experiments=("A",), frequencies=(1.0,), trials=1, baseline=True
        ),
        tmp_path,
    )
    heat, short = points
    assert (heat.variant, short.variant) == ("heat", "shortest")
    assert heat.seed == short.seed and heat.key != short.key
    assert short.config["planner"]["kh"] == 0.0 and short.config["planner"]["kl"] == 0.0
    assert heat.config["planner"]["kh"] == 10.0
    assert "--kh 0.0 --kl 0.0" in short.command and "--kh" not in heat.command
    assert config_key("discrete", heat.config) == heat.key


def test_shared_overrides_reach_every_run_and_its_command(tiny, tmp_path):
    points = plan_runs(
        SweepSpec(
            scenario=str(tiny),
            experiments=("B",),
            levels=(0, 2),
            trials=1,
            options={"robots": 6, "kh": 5.0, "frequency": 2.0},
        ),
        tmp_path,
    )
    for point in points:
        assert point.config["fleet"]["robots"] == 6 and point.config["planner"]["kh"] == 5.0
        assert point.config["tasks"]["frequency"] == 2.0
        words = shlex.split(point.command)
        assert words[:3] == ["whsumo", "run", str(tiny)]
        assert words[words.index("--robots") + 1] == "6"
        assert words[words.index("--seed") + 1] == str(point.seed)
        assert words[words.index("--out") + 1] == str(tmp_path.resolve() / "runs" / point.key)
    assert [p.config["uncertainty"]["level"] for p in points] == [0, 2]


def test_recorded_command_reruns_a_point_alone_with_the_same_numbers(tiny, tmp_path):
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "sweep",
                str(tiny),
                "--out",
                str(out),
                "--experiments",
                "A",
                "--frequencies",
                "2",
                "--level",
                "2",
                "--trials",
                "1",
                "--workers",
                "1",
                "--quiet",
            ]
        )
        == 0
    )
    row = (out / "results.csv").read_text().splitlines()[1]
    point = json.loads((out / "sweep.json").read_text())["runs"][0]
    assert str(point["seed"]) in row
    swept = json.loads((out / "runs" / point["key"] / "summary.json").read_text())
    words = shlex.split(point["command"])
    alone = tmp_path / "alone"
    words[words.index("--out") + 1] = str(alone)
    assert main(words[1:]) == 0
    rerun = json.loads((alone / "summary.json").read_text())
    timing = set(TIMING_COLUMNS)  # the measured seconds
    assert {k: v for k, v in rerun.items() if k not in timing} == {
        k: v for k, v in swept.items() if k not in timing
    }
    assert (alone / "steps.csv").read_text().count("\n") == (
        out / "runs" / point["key"] / "steps.csv"
    ).read_text().count("\n")


@pytest.mark.parametrize(
    "spec, option",
    [
        (SweepSpec(experiments=("C",)), "--experiments"),
        (SweepSpec(frequencies=(0.0,)), "--frequencies"),
        (SweepSpec(levels=(6,)), "--levels"),
        (SweepSpec(trials=0), "--trials"),
    ],
)
def test_bad_spec_is_an_input_error(spec, option, tmp_path):
    with pytest.raises(InputError) as info:
        plan_runs(spec, tmp_path)
    assert info.value.source == option


def test_bad_input_exits_2_with_one_line_and_runs_nothing(tiny, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["sweep", str(tiny), "--out", str(out), "--frequencies", "1,x"]) == 2
    assert (
        main(
            [
                "sweep",
                str(tiny),
                "--out",
                str(out),
                "--robots",
                "99",
                "--trials",
                "1",
                "--experiments",
                "A",
                "--frequencies",
                "1",
            ]
        )
        == 2
    )
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 2 and "--frequencies" in errors[0] and "C1" in errors[1]
    assert not (out / "runs").exists()


def test_dry_run_lists_runs_and_commands(tiny, tmp_path, capsys):
    out = tmp_path / "s"
    assert (
        main(
            [
                "sweep",
                str(tiny),
                "--out",
                str(out),
                "--experiments",
                "grid",
                "--frequencies",
                "1,3",
                "--levels",
                "0,2",
                "--trials",
                "2",
                "--baseline",
                "--dry-run",
            ]
        )
        == 0
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 17 and lines[-1].startswith("16 runs (16 distinct)")
    assert lines[0].startswith("grid-f1-l0-t1-heat") and "whsumo run" in lines[0]
    assert not out.exists()


def test_seeds_of_many_trials_are_distinct_and_in_a_scenario_seeds_range():
    seeds = [run_seed(1, "A", 5.0, 1, trial) for trial in range(1, 100_001)]
    assert len(set(seeds)) == len(seeds)  # 32-bit seeds gave 99,998 distinct here
    assert all(0 <= s < 2**63 for s in seeds)


def test_trials_share_the_validated_point_and_differ_in_seed_only(tiny, tmp_path):
    spec = SweepSpec(scenario=str(tiny), experiments=("B",), levels=(0, 2), trials=3)
    points = plan_runs(spec, tmp_path)
    base = load_scenario(tiny)
    for point in points:  # what every point would be if it were built alone
        options = {"level": point.level, "frequency": point.frequency, "seed": point.seed}
        config = to_dict(apply_overrides(base, options))
        assert point.config == config
        assert point.key == config_key("discrete", config)
        out = tmp_path.resolve() / "runs" / point.key
        assert point.command == run_command(str(tiny.resolve()), "discrete", options, out)


def test_too_many_runs_are_refused_before_any_is_built(tiny, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["sweep", str(tiny), "--out", str(out), "--trials", str(10**12)]) == 2
    line = capsys.readouterr().err.strip()
    assert line == (
        "whsumo: error: --trials: 1,000,000,000,000 trials make 13,000,000,000,000 runs; a sweep "
        "holds at most 100,000 (split it into sweeps with fewer trials, frequencies or levels)"
    )
    assert not out.exists()


def test_a_scenario_with_a_fixed_task_list_sweeps_experiment_b_by_default(tmp_path, capsys):
    assert main(["sweep", "lab", "--out", str(tmp_path / "s"), "--dry-run"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines[:-1]] == [
        f"B-f1-l{level}-t{trial}-heat" for level in range(1, 6) for trial in range(1, 6)
    ]
    assert lines[-1].startswith("25 runs (25 distinct)")


def test_frequencies_for_a_fixed_task_list_are_refused_not_ignored(tmp_path, capsys):
    assert main(["sweep", "lab", "--frequencies", "1,2", "--out", str(tmp_path / "s")]) == 2
    assert capsys.readouterr().err.strip() == (
        "whsumo: error: --frequencies: does not apply: lab has a fixed task list (tasks.fixed), "
        "so its sweep varies the uncertainty level only (experiment B)"
    )
    assert not (tmp_path / "s").exists()
