"""Running a sweep: the same results serially, on worker processes and on a Dask cluster;
resuming; failed, killed and interrupted runs recorded without losing the finished ones."""

from __future__ import annotations

import csv
import json
import sys

import pytest

from whsumo.cli import main
from whsumo.sweep import TIMING_COLUMNS, SweepSpec, read_results, run_sweep
from whsumo.sweep.worker import FAIL_ENV

# 2 frequencies x 2 levels x 2 trials, every combination: 8 runs.
SMALL_GRID = ["--experiments", "grid", "--frequencies", "1,3", "--levels", "0,2", "--trials", "2"]


def _rows(out) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    for row in rows:
        for column in TIMING_COLUMNS:
            assert row.pop(column) != ""  # measured, but different every time
        # The command names its own sweep folder; the rest of it must match.
        row["command"] = row["command"].replace(str(out.resolve()), "OUT")
    return rows


def _sweep(tiny, out, *extra: str) -> int:
    return main(["sweep", str(tiny), "--out", str(out), *SMALL_GRID, "--quiet", *extra])


@pytest.mark.slow
def test_serial_processes_and_dask_give_identical_results(tiny, tmp_path):
    distributed = pytest.importorskip("distributed")
    assert _sweep(tiny, tmp_path / "serial", "--workers", "1") == 0
    assert _sweep(tiny, tmp_path / "procs", "--workers", "2") == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        assert (
            _sweep(
                tiny,
                tmp_path / "dask",
                "--executor",
                "dask",
                "--scheduler",
                cluster.scheduler_address,
            )
            == 0
        )
    serial = _rows(tmp_path / "serial")
    assert len(serial) == 8
    assert {(r["frequency"], r["level"]) for r in serial} == {
        ("1.0", "0"),
        ("1.0", "2"),
        ("3.0", "0"),
        ("3.0", "2"),
    }
    assert all(r["outcome"] == "finished" and r["error"] == "" for r in serial)
    assert _rows(tmp_path / "procs") == serial
    assert _rows(tmp_path / "dask") == serial
    for row in serial:  # every run folder is whole and the same as the serial one
        for name in ("tasks.csv", "steps.csv"):
            assert (tmp_path / "dask" / "runs" / row["key"] / name).is_file()
        tasks = (tmp_path / "serial" / "runs" / row["key"] / "tasks.csv").read_text()
        assert (tmp_path / "procs" / "runs" / row["key"] / "tasks.csv").read_text() == tasks


@pytest.mark.slow
def test_results_csv_has_one_typed_row_per_run(tiny, tmp_path):
    out = tmp_path / "s"
    assert _sweep(tiny, out, "--workers", "1", "--baseline") == 0
    rows = read_results(out / "results.csv")
    assert len(rows) == 16
    assert {r.variant for r in rows} == {"heat", "shortest"}
    for row in rows:
        assert isinstance(row.makespan, int) and isinstance(row.throughput, float)
        assert row.tasks_unfinished == 0 and row.planner_errors == 0  # at every level
        assert row.collisions == 0  # the independent monitor of the executed moves
        if row.level == 0:  # nothing delays a robot: a stop is a planner bug
            assert row.safety_stops == 0, row.label
        assert row.sumo_collisions is None and row.teleports is None  # n.a. in discrete
        assert row.label == (f"grid-f{row.frequency:g}-l{row.level}-t{row.trial}-{row.variant}")


@pytest.mark.slow
def test_resume_skips_complete_runs_and_reruns_an_incomplete_one(tiny, tmp_path, capsys):
    out = tmp_path / "s"
    assert _sweep(tiny, out, "--workers", "1") == 0
    rows = _rows(out)
    summaries = {r["key"]: out / "runs" / r["key"] / "summary.json" for r in rows}
    stamps = {key: path.stat().st_mtime_ns for key, path in summaries.items()}
    broken = rows[3]["key"]
    summaries[broken].unlink()  # as if the run had been cut before its last file
    capsys.readouterr()
    assert _sweep(tiny, out, "--workers", "1") == 0
    assert "1 ran, 7 skipped (complete)" in capsys.readouterr().out
    for key, path in summaries.items():
        if key != broken:
            assert path.stat().st_mtime_ns == stamps[key]
    assert summaries[broken].is_file()
    assert _rows(out) == rows


@pytest.mark.slow
def test_a_failing_run_is_recorded_and_the_sweep_exits_nonzero(tiny, tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    monkeypatch.setenv(FAIL_ENV, "grid-f3-l0-t2-heat")
    assert _sweep(tiny, out, "--workers", "2") == 1
    err = capsys.readouterr().err
    assert "FAILED grid-f3-l0-t2-heat" in err and "injected failure" in err
    rows = read_results(out / "results.csv")
    failed = [r for r in rows if r.outcome == "error"]
    assert [r.label for r in failed] == ["grid-f3-l0-t2-heat"]
    assert "RuntimeError: injected failure" in failed[0].error
    error_txt = (out / "runs" / failed[0].key / "error.txt").read_text()
    assert "Traceback" in error_txt
    assert sum(r.outcome == "finished" for r in rows) == 7
    # Fixed, the same command runs only the failed point.
    monkeypatch.delenv(FAIL_ENV)
    assert _sweep(tiny, out, "--workers", "1") == 0
    assert "1 ran, 7 skipped" in capsys.readouterr().out
    assert not (out / "runs" / failed[0].key / "error.txt").exists()


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="os._exit of a pool worker")
def test_a_killed_worker_is_blamed_on_its_run_only(tiny, tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    monkeypatch.setenv(FAIL_ENV, "kill:grid-f1-l2-t1-heat")
    assert _sweep(tiny, out, "--workers", "2") == 1
    assert "FAILED grid-f1-l2-t1-heat" in capsys.readouterr().err
    rows = read_results(out / "results.csv")
    assert [r.label for r in rows if r.outcome == "error"] == ["grid-f1-l2-t1-heat"]
    assert sum(r.outcome == "finished" for r in rows) == 7
    assert "worker process" in next(r.error for r in rows if r.outcome == "error")


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_interrupt_keeps_finished_runs_and_resumes(tiny, tmp_path, workers):
    out = tmp_path / "s"
    spec = SweepSpec(
        scenario=str(tiny), experiments=("grid",), frequencies=(1.0, 3.0), levels=(0, 2), trials=2
    )

    def ctrl_c_after_three(done: int, total: int, label: str) -> None:
        if done == 3:
            raise KeyboardInterrupt

    outcome = run_sweep(spec, out, workers=workers, progress=ctrl_c_after_three)
    assert outcome.cancelled and outcome.exit_code == 130
    rows = read_results(out / "results.csv")
    finished = [r for r in rows if r.outcome == "finished"]
    assert len(finished) == 3 and len(rows) == 8
    assert {r.outcome for r in rows} <= {"finished", "interrupted", "pending"}
    for row in rows:
        complete = (out / "runs" / row.key / "summary.json").is_file()
        assert complete == (row.outcome == "finished")
    again = run_sweep(spec, out, workers=1)
    assert again.exit_code == 0 and len(again.skipped) == 3 and len(again.ran) == 5
    assert all(r.outcome == "finished" for r in read_results(out / "results.csv"))


def test_dask_without_the_extra_is_one_line_naming_it(tiny, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    assert (
        _sweep(tiny, tmp_path / "s", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:1") == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cluster" in err[0] and "pip install" in err[0]


@pytest.mark.slow
def test_sweep_json_records_the_spec_and_every_run(tiny, tmp_path):
    out = tmp_path / "s"
    assert _sweep(tiny, out, "--workers", "1", "--seed", "11") == 0
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["spec"]["root_seed"] == 11 and len(sweep["runs"]) == 8
    point = json.loads((out / "runs" / sweep["runs"][0]["key"] / "point.json").read_text())
    assert point["runs"][0]["seed"] == sweep["runs"][0]["seed"]
    assert point["config"]["seed"] == sweep["runs"][0]["seed"]


@pytest.mark.slow
def test_a_folder_is_resumed_only_by_its_own_sweep(tiny, tmp_path, capsys):
    out = tmp_path / "s"
    assert _sweep(tiny, out, "--workers", "1", "--seed", "11") == 0
    before = (out / "results.csv").read_bytes()
    capsys.readouterr()
    assert _sweep(tiny, out, "--workers", "1", "--seed", "12") == 2  # another sweep's folder
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sweep.json: holds a sweep made with other options: " in err[0]
    assert "--seed 11 there, 12 asked;" in err[0]
    assert (out / "results.csv").read_bytes() == before  # its results are untouched
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert _sweep(tiny, mine, "--workers", "1") == 2
    assert "not a whsumo sweep" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


@pytest.mark.sumo
def test_a_sweep_in_sumo_records_sumos_safety_counts(tiny, tmp_path):
    # sweep seeds go up to 2**63: SUMO gets its own 31-bit seed derived from each
    out = tmp_path / "s"
    assert (
        main(
            [
                "sweep",
                str(tiny),
                "--engine",
                "sumo",
                "--out",
                str(out),
                "--experiments",
                "A",
                "--frequencies",
                "1",
                "--trials",
                "2",
                "--workers",
                "2",
                "--quiet",
            ]
        )
        == 0
    )
    rows = read_results(out / "results.csv")
    assert len(rows) == 2 and {r.engine for r in rows} == {"sumo"}
    for row in rows:
        assert row.outcome == "finished" and row.tasks_unfinished == 0
        assert (row.collisions, row.teleports, row.emergency_brakes) == (0, 0, 0)
        # a sweep keeps each run's results, not its SUMO files (its command remakes them)
        assert not (out / "runs" / row.key / "sumo").exists()
