"""What the commands write when the place cannot take it (a read-only folder, a disk that fills
during a run) or the reader leaves early (`| head`): one line, exit 2, the earlier result kept,
and never exit 0 without the file."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from diskhelp import fill, read_only_folder, small_disk

from whsumo.cli import main
from whsumo.layout.mapgen import kiva_map

REPO = Path(__file__).resolve().parents[1]


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_validate_picture_into_a_read_only_folder(tmp_path, capsys):
    with read_only_folder(tmp_path) as folder:
        assert main(["validate", "lab", "--picture", str(folder / "lab.png")]) == 2
        line = one_line(capsys)
        assert line.startswith(f"whsumo: error: {folder}: --picture: cannot write here: ")
        assert list(folder.iterdir()) == []


def test_sweep_into_a_read_only_folder(tiny, tmp_path, capsys):
    with read_only_folder(tmp_path) as folder:
        argv = ["sweep", str(tiny), "--experiments", "B", "--levels", "1", "--trials", "1"]
        assert main([*argv, "--workers", "1", "--quiet", "--out", str(folder / "sw")]) == 2
        line = one_line(capsys)
        assert line.startswith(f"whsumo: error: {folder / 'sw'}: ")
        assert "cannot write here" in line or "Read-only" in line or "Permission" in line


def test_run_into_a_read_only_folder(tmp_path, capsys):
    with read_only_folder(tmp_path) as folder:
        argv = ["run", "lab", "--engine", "discrete", "--quiet", "--out", str(folder / "run")]
        assert main(argv) == 2
        assert "cannot write here" in one_line(capsys)


def test_a_disk_that_fills_during_a_run_keeps_the_earlier_run(tmp_path, capsys):
    with small_disk(tmp_path, 1024) as disk:
        out = disk / "run"
        argv = ["run", "lab", "--engine", "discrete", "--quiet", "--out", str(out)]
        assert main(argv) == 0
        before = {p.name: p.read_bytes() for p in out.iterdir()}
        capsys.readouterr()
        fill(disk, leave_kib=8)  # room for the run's folder, not for its files
        assert main([*argv, "--seed", "2"]) == 2
        line = one_line(capsys)
        assert line == (
            f"whsumo: error: {out}: cannot write the run: No space left on device; "
            "the earlier run there is kept"
        )
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        assert json.loads(before["summary.json"])["seed"] == 1
        assert sorted(p.name for p in disk.iterdir()) == ["filler", "run"]  # no half-built run


def test_a_disk_that_fills_during_a_sweep_is_one_line(tiny, tmp_path, capsys):
    with small_disk(tmp_path, 1024) as disk:
        fill(disk, leave_kib=64)  # the sweep's plan fits, a run's files do not
        argv = ["sweep", str(tiny), "--experiments", "B", "--levels", "1,2", "--trials", "1"]
        code = main([*argv, "--workers", "1", "--quiet", "--out", str(disk / "sw")])
        assert code == 2
        line = one_line(capsys)
        assert line.startswith(f"whsumo: error: {disk / 'sw'}")
        assert line.endswith("No space left on device")


def run_with_closed_stdout(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """`whsumo ARGV | head -0`, with no race: the reader is gone before the first line."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run(
            [sys.executable, "-m", "whsumo.cli", *argv],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            cwd=cwd,
            env={**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"},
            timeout=300,
            check=False,
        )
    finally:
        os.close(write_end)


@pytest.mark.slow
def test_import_piped_into_head_writes_the_scenario(tmp_path):
    (tmp_path / "kiva.map").write_text(kiva_map(pod_rows=3, left=4, right=4, home_blocks=1))
    done = run_with_closed_stdout(
        ["import", "kiva.map", "-o", "k.toml", "--picture", "k.png"], tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert "generator" in (tmp_path / "k.toml").read_text()
    assert (tmp_path / "k.png").stat().st_size > 0


@pytest.mark.slow
def test_validate_piped_into_head_draws_the_picture(tmp_path):
    done = run_with_closed_stdout(["validate", "lab", "--picture", "lab.png"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "lab.png").read_bytes()[:4] == b"\x89PNG"


def test_a_rerun_keeps_the_files_a_user_added_and_says_so(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "lab", "--engine", "discrete", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    assert main(["view", str(out)]) == 0
    (out / "notes.txt").write_text("why this run")
    (out / "analysis").mkdir()
    (out / "analysis" / "plot.py").write_text("print(1)")
    capsys.readouterr()
    assert main([*argv, "--seed", "2", "--no-trajectory"]) == 0
    printed = capsys.readouterr().out
    assert f"  kept in {out}/: analysis, notes.txt (not whsumo's" in printed
    assert (out / "notes.txt").read_text() == "why this run"
    assert (out / "analysis" / "plot.py").read_text() == "print(1)"
    assert json.loads((out / "summary.json").read_text())["seed"] == 2
    # what whsumo wrote for the earlier run goes: it would show that run, not this one
    assert not (out / "view.html").exists() and not (out / "trajectory.npz").exists()


@pytest.mark.sumo
@pytest.mark.parametrize("leave_kib", [8, 40, 120])
def test_a_disk_that_fills_during_a_sumo_run_is_one_line(tmp_path, capsys, leave_kib):
    # The disk fills at another file each time: the export's XML, netconvert's network (which
    # netconvert leaves cut short and still exits 0), the run's own files.
    with small_disk(tmp_path, 2048) as disk:
        out = disk / "run"
        argv = ["run", "lab", "--quiet", "--out", str(out)]
        assert main(argv) == 0
        before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
        capsys.readouterr()
        fill(disk, leave_kib=leave_kib)
        assert main([*argv, "--seed", "2"]) == 2
        line = one_line(capsys)
        assert line.startswith("whsumo: error: ") and (
            "No space left on device" in line or "is the disk full?" in line
        ), line
        assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
        assert sorted(p.name for p in disk.iterdir()) == ["filler", "run"]
