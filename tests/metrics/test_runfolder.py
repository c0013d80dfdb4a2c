"""A run folder is self-contained and typed: summary.json and results.csv read as `Summary` and
`ResultRow`, the folder keeps copies of its map and task file (checked by digest), `whsumo report`
works on a copied run whose map moved, and a report that fails writes nothing."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from whsumo.api import run
from whsumo.cli import main
from whsumo.cli.run import print_summary
from whsumo.config import load_scenario, parse_scenario, shipped_scenario
from whsumo.errors import InputError
from whsumo.layout.mapgen import kiva_map
from whsumo.metrics.records import StepRecord, summarise
from whsumo.metrics.runfiles import (
    RESULT_COLUMNS,
    WARMUP_STEPS,
    ResultRow,
    read_results,
    read_summary,
    summary_json,
    write_results,
)

MAP_TOML = """\
name = "kiva"
seed = 3
[layout]
generator = "map"
map = "kiva.map"
[fleet]
robots = 4
[tasks]
count = 6
frequency = 1.0
[robot]
length_m = 0.8
width_m = 0.6
"""
REPORT_FILES = ("report.md", "report.html", "fig_time_series.png", "fig_floor_heat.png")


@pytest.fixture(scope="module")
def map_run(tmp_path_factory) -> Path:
    """A discrete run on a Kiva map floor; its scenario and map in the folder above it."""
    root = tmp_path_factory.mktemp("maprun")
    (root / "kiva.map").write_text(kiva_map(pod_rows=3, left=4, right=4, home_blocks=1))
    (root / "kiva.toml").write_text(MAP_TOML)
    out = root / "run"
    assert main(["run", str(root / "kiva.toml"), "--engine", "discrete", "--out", str(out)]) == 0
    return out


def _copy(run_dir: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copied-run"
    shutil.copytree(run_dir, copy)
    return copy


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("whsumo: error: "), err
    return err[0]


def test_a_map_run_keeps_its_map_and_records_its_digest(map_run):
    summary = read_summary(map_run / "summary.json")
    floor_map = summary.inputs["map"]
    original = map_run.parent / "kiva.map"
    assert floor_map.path == str(original.resolve()) and floor_map.copy == "input-map.map"
    assert (map_run / "input-map.map").read_bytes() == original.read_bytes()
    assert len(floor_map.sha256) == 64 and "tasks" not in summary.inputs


@pytest.mark.slow
def test_report_on_a_copied_run_works_after_its_map_moved(map_run, tmp_path, capsys):
    copy = _copy(map_run, tmp_path)
    (map_run.parent / "kiva.map").rename(map_run.parent / "kiva.map.moved")
    try:
        assert main(["report", str(copy)]) == 0
    finally:
        (map_run.parent / "kiva.map.moved").rename(map_run.parent / "kiva.map")
    for name in REPORT_FILES:
        assert (copy / name).is_file(), name
    assert "keeps no copy of its map" not in (copy / "report.md").read_text()


@pytest.mark.slow
def test_report_draws_the_folders_copy_when_the_map_was_replaced(map_run, tmp_path):
    first = _copy(map_run, tmp_path / "a")
    assert main(["report", str(first)]) == 0
    original = map_run.parent / "kiva.map"
    text = original.read_text()
    try:
        original.write_text(kiva_map(pod_rows=2, left=4, right=4, home_blocks=1))
        second = _copy(map_run, tmp_path / "b")
        assert main(["report", str(second)]) == 0
    finally:
        original.write_text(text)
    floor = "fig_floor_heat.png"
    assert (second / floor).read_bytes() == (first / floor).read_bytes()


@pytest.mark.slow
def test_report_refuses_a_replaced_map_and_writes_nothing(map_run, tmp_path, capsys):
    """The folder's copy gone and the map's first place holding another map: not this run's
    floor. Nothing of the report is written (the floor is drawn after the time series)."""
    copy = _copy(map_run, tmp_path)
    (copy / "input-map.map").unlink()
    original = map_run.parent / "kiva.map"
    text = original.read_text()
    try:
        original.write_text(kiva_map(pod_rows=2, left=4, right=4, home_blocks=1))
        before = sorted(p.name for p in copy.iterdir())
        assert main(["report", str(copy)]) == 2
    finally:
        original.write_text(text)
    line = _one_error_line(capsys)
    assert "input-map.map" in line and "SHA-256" in line
    assert sorted(p.name for p in copy.iterdir()) == before  # no figure, no hidden folder


@pytest.mark.slow
def test_report_of_a_run_whose_map_is_gone_writes_nothing(map_run, tmp_path, capsys):
    copy = _copy(map_run, tmp_path)
    (copy / "input-map.map").unlink()
    original = map_run.parent / "kiva.map"
    original.rename(tmp_path / "kiva.map")
    try:
        assert main(["report", str(copy)]) == 2
    finally:
        (tmp_path / "kiva.map").rename(original)
    assert "is missing or changed" in _one_error_line(capsys)
    assert not [p for p in copy.iterdir() if p.name.startswith(("fig_", "report", ".report"))]


@pytest.mark.parametrize(
    ("damage", "named"),
    [
        (lambda s: s.replace('"steps": ', '"steps": "many", "x": '), "summary.json: steps"),
        # strict: a count in quotes is damage, not a number to coerce
        (lambda s: s.replace('"robots": ', '"robots": "4", "x": '), "summary.json: robots"),
        (lambda s: s[: len(s) // 2], "summary.json: is not JSON"),
    ],
)
def test_a_damaged_summary_is_one_line_and_exit_2(map_run, tmp_path, capsys, damage, named):
    copy = _copy(map_run, tmp_path)
    path = copy / "summary.json"
    path.write_text(damage(path.read_text()))
    assert main(["report", str(copy)]) == 2
    assert named in _one_error_line(capsys)
    assert not (copy / "report.md").exists()


def test_a_damaged_steps_csv_is_one_line_and_exit_2(map_run, tmp_path, capsys):
    copy = _copy(map_run, tmp_path)
    lines = (copy / "steps.csv").read_text().splitlines()
    lines[3] = lines[3].replace(",", ",x", 1)
    (copy / "steps.csv").write_text("\n".join(lines) + "\n")
    assert main(["report", str(copy)]) == 2
    assert "steps.csv: line 4: not a number" in _one_error_line(capsys)


@pytest.mark.slow
def test_report_into_a_folder_it_cannot_write_leaves_it_as_it_was(map_run, tmp_path, capsys):
    copy = _copy(map_run, tmp_path)
    (copy / "report.md").mkdir()  # report.md cannot be replaced
    (copy / "report.md" / "keep").write_text("mine")
    before = sorted(p.name for p in copy.iterdir())
    assert main(["report", str(copy)]) == 2
    assert "report.md: is a folder" in _one_error_line(capsys)
    assert sorted(p.name for p in copy.iterdir()) == before


@pytest.mark.slow
def test_report_into_a_read_only_folder_is_one_line_and_exit_2(map_run, tmp_path, capsys):
    """A folder on a read-only mount (root writes through permission bits, so as root the test
    mounts the copy read-only in a mount namespace of its own; elsewhere chmod does)."""
    copy = _copy(map_run, tmp_path)
    if os.geteuid() != 0:
        copy.chmod(0o555)
        try:
            assert main(["report", str(copy)]) == 2
        finally:
            copy.chmod(0o755)
        assert "cannot write the report here" in _one_error_line(capsys)
        return
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare(1) to mount a folder read-only")
    mount = tmp_path / "read-only"
    mount.mkdir()
    script = (
        f"mount --bind {shlex.quote(str(copy))} {shlex.quote(str(mount))} && "
        f"mount -o remount,bind,ro {shlex.quote(str(mount))} || exit 99; "
        f"exec {shlex.quote(sys.executable)} -m whsumo.cli report {shlex.quote(str(mount))}"
    )
    done = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True)
    if done.returncode == 99:
        pytest.skip(f"cannot mount read-only here: {done.stderr.strip()}")
    err = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(err) == 1, done.stderr
    assert "cannot write the report here: Read-only file system" in err[0]
    assert not [p for p in copy.iterdir() if p.name.startswith(("fig_", "report", ".report"))]


@pytest.mark.slow
def test_a_damaged_results_csv_is_one_line_and_exit_2(sweep_dir, tmp_path, capsys):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    lines = (copy / "results.csv").read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[2].split(",")
    cells[header.index("makespan")] = "soon"
    (copy / "results.csv").write_text("\n".join([*lines[:2], ",".join(cells), *lines[3:]]))
    assert main(["report", str(copy)]) == 2
    line = _one_error_line(capsys)
    assert "results.csv: line 3: column makespan" in line
    (copy / "results.csv").write_text("\n".join([*lines[:2], "A,heat,1"]) + "\n")
    assert main(["report", str(copy)]) == 2
    assert "results.csv: line 3: has not as many cells" in _one_error_line(capsys)
    assert not [p for p in copy.iterdir() if p.name.startswith(("fig_", "report"))]


def test_results_csv_columns_are_the_row_fields_and_read_back_typed(sweep_dir, tmp_path):
    text = (sweep_dir / "results.csv").read_text()
    assert text.splitlines()[0].split(",") == list(RESULT_COLUMNS)
    rows = read_results(sweep_dir / "results.csv")
    assert rows and all(isinstance(r, ResultRow) for r in rows)
    # the discrete engine's collisions are the executed moves' conflicts; SUMO's are n.a.
    assert all(r.collisions == 0 and r.sumo_collisions is None for r in rows)
    assert all(isinstance(r.level, int) for r in rows)
    assert all(r.warmup_cal_time is not None and r.warmup_cal_time > 0 for r in rows)
    write_results(tmp_path / "results.csv", rows)  # read and written again: the same bytes
    assert (tmp_path / "results.csv").read_bytes() == (sweep_dir / "results.csv").read_bytes()


def _steps(cal_times: list[float]) -> list[StepRecord]:
    return [StepRecord(i + 1, t, 0, 0, 0.0, 0.0, 0, 0, 0, 0, 0) for i, t in enumerate(cal_times)]


RUN_FACTS = dict(
    engine="discrete",
    controller="whsumo",
    outcome="max_steps",
    safe=True,
    ok=False,
    conflicts=0,
    planner_errors=0,
    deadlocks=0,
    deadlocked_robots=[],
    deadlock_detail=[],
    seed=1,
    robots=1,
    frequency=1.0,
    faults="none",
    fm=0.0,
    fc=1.0,
    tasks_total=1,
    wall_time_s=1.0,
    versions={},
    config={},
)


def test_the_warm_up_steps_are_reported_apart_from_ave_cal_time():
    warm = [4.0, 2.0, 0.5, 0.5, 0.5]
    summary = summarise(_steps(warm + [0.01] * 95), [], 0, 1, **RUN_FACTS)
    assert WARMUP_STEPS == len(warm) and summary.warmup_steps == len(warm)
    assert summary.warmup_cal_time == pytest.approx(1.5)
    assert summary.ave_cal_time == pytest.approx(0.01) and summary.p95_cal_time == 0.01
    assert summary.ave_cal_time <= summary.p95_cal_time  # the warm-up no longer lifts the mean
    short = summarise(_steps([3.0, 1.0]), [], 0, 1, **RUN_FACTS)
    assert (short.warmup_steps, short.warmup_cal_time, short.ave_cal_time) == (2, 2.0, None)


def test_summary_json_reads_back_as_the_runs_summary(tmp_path):
    result = run(load_scenario(shipped_scenario("lab")), engine="discrete", out_dir=tmp_path)
    assert read_summary(tmp_path / "summary.json") == result.summary
    raw = json.loads((tmp_path / "summary.json").read_text())
    # a discrete run has no SUMO counts: the keys are left out, as they always were; its
    # collisions are the executed moves' conflicts
    assert "sumo_collisions" not in raw and "stall_reason" not in raw and "sumo" not in raw
    assert raw["collisions"] == 0
    assert raw["warmup_steps"] == WARMUP_STEPS and raw["makespan"] == result.summary.makespan
    # a field without a default is always written, one at its default never
    assert raw["planner_errors"] == 0 and "planner_error_detail" not in raw
    text = (tmp_path / "summary.json").read_text()
    assert summary_json(read_summary(tmp_path / "summary.json")) == text  # the same bytes
    with pytest.raises(AttributeError):
        result.summary.outcome = "changed"  # frozen: nothing rewrites a run's summary


def test_summaries_of_an_earlier_whsumo_without_the_monitor_still_read(tmp_path, capsys):
    run(load_scenario(shipped_scenario("lab")), engine="discrete", out_dir=tmp_path)
    raw = json.loads((tmp_path / "summary.json").read_text())
    del raw["collisions"]  # a discrete run of an earlier whsumo counted only conflicts
    (tmp_path / "summary.json").write_text(json.dumps(raw))
    old = read_summary(tmp_path / "summary.json")
    assert (old.collisions, old.sumo_collisions) == (None, None)
    # and its SUMO runs counted SUMO's collisions as `collisions`, without `sumo_collisions`
    raw.update(engine="sumo", collisions=2, teleports=0, emergency_brakes=0)
    (tmp_path / "summary.json").write_text(json.dumps(raw))
    old = read_summary(tmp_path / "summary.json")
    assert (old.collisions, old.sumo_collisions) == (2, None)
    print_summary(old, tmp_path)
    shown = capsys.readouterr().out
    assert "0 conflicts" in shown and "in SUMO            2 collisions" in shown


def test_a_task_file_is_recorded_by_path_digest_and_count_not_task_by_task(tmp_path):
    lab = shipped_scenario("lab")
    rows = (lab.parent / "lab-table1.csv").read_text().splitlines()
    many = [rows[0]]
    for k in range(200):  # 2400 tasks: Table I, again every 40 steps
        for row in rows[1:]:
            publish, rest = row.split(",", 1)
            many.append(f"{int(publish) + 40 * k},{rest}")
    (tmp_path / "lab.toml").write_text(lab.read_text())
    (tmp_path / "lab-table1.csv").write_text("\n".join(many) + "\n")
    scenario = load_scenario(tmp_path / "lab.toml")
    out = tmp_path / "run"
    code = main(
        [
            "run",
            str(tmp_path / "lab.toml"),
            "--engine",
            "discrete",
            "--max-steps",
            "3",
            "--quiet",
            "--out",
            str(out),
        ]
    )
    assert code == 1  # stopped at max_steps
    summary = read_summary(out / "summary.json")
    tasks = summary.config["tasks"]
    assert "fixed" not in tasks and tasks["count"] == 2400
    assert tasks["file"] == str((tmp_path / "lab-table1.csv").resolve())
    assert summary.inputs["tasks"].count == 2400
    assert summary.inputs["tasks"].sha256 == tasks["sha256"]
    assert (out / "input-tasks.csv").read_bytes() == (tmp_path / "lab-table1.csv").read_bytes()
    assert (out / "summary.json").stat().st_size < 20_000
    # the run is reproducible from its folder: the config with the folder's copy of the tasks
    copied = {**tasks, "file": str(out / "input-tasks.csv")}
    again = parse_scenario({**summary.config, "tasks": copied})
    assert again.tasks.fixed == scenario.tasks.fixed and again.layout == scenario.layout
    # and a task file changed since is not that run's
    (tmp_path / "lab-table1.csv").write_text("\n".join(many[:-1]) + "\n")
    with pytest.raises(InputError, match="has changed"):
        parse_scenario(summary.config)


def test_a_task_digest_needs_its_file(tmp_path):
    with pytest.raises(InputError, match="tasks.sha256: is the digest of a task file"):
        parse_scenario({"name": "x", "tasks": {"sha256": "0" * 64}})
