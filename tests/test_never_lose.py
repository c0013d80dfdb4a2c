"""A command does what it says or changes nothing and says why in one line; a complete result
on disk is never destroyed by a later command that fails; what whsumo says is true.

Bad input: every case exits 2 with one line on stderr naming the file or option, no traceback,
and leaves the folder it ran in exactly as it was. Kill tests: a run or a sweep killed half-way
leaves the previous result intact and no process behind.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console
from tomlhelp import TINY_TOML, write_scenario

from whsumo.api import run
from whsumo.atomic import work_dir
from whsumo.cli import main
from whsumo.cli.progress import run_progress
from whsumo.config import load_scenario, parse_scenario, to_dict
from whsumo.engine.loop import Loop
from whsumo.execute import Executor
from whsumo.net.sumocfg import sumo_seed

ROOT = Path(__file__).resolve().parents[1]
TINY = TINY_TOML


def tree(folder: Path) -> dict[str, str]:
    """Every file under `folder` (hidden ones too) with the digest of its bytes."""
    out = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            out[str(path.relative_to(folder))] = hashlib.sha256(path.read_bytes()).hexdigest()
        elif path.is_dir():
            out[str(path.relative_to(folder)) + "/"] = ""
    return out


def whsumo(*args: str, cwd: Path, timeout: int = 300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "whsumo.cli", *args],
        cwd=cwd,
        text=True,
        capture_output=True,
        timeout=timeout,
        **kw,
    )


def run_tiny(folder: Path, out: str | Path, *extra: str) -> int:
    """`whsumo run` of folder/tiny.toml on the discrete engine, quietly, into `out`."""
    args = ["run", str(folder / "tiny.toml"), "--engine", "discrete", "--quiet", *extra]
    return main([*args, "--out", str(out)])


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A folder with a scenario file and a complete previous run of it in `done/`."""
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "empty.toml").write_text("# nothing here\n")
    (tmp_path / "huge.toml").write_text(
        # within every key's bounds (10 km a side), but 10^12 cells: the memory check refuses it
        'name = "huge"\n[layout]\nfloor_m = [10000.0, 10000.0]\ncell_m = 0.01\n'
    )
    (tmp_path / "escape.toml").write_text(TINY.replace('name = "tiny"', 'name = "../../x"'))
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "summary.json").write_text('{"my": "own file"}')
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    (tmp_path / "afile").write_text("a file, not a folder")
    assert run_tiny(tmp_path, tmp_path / "done") == 0
    return tmp_path


# case -> (arguments, what the one line must say)
BAD_INPUT = {
    "gui-without-display": (["run", "lab", "--gui", "--out", "done"], "no display"),
    "out-not-a-run": (
        ["run", "tiny.toml", "--engine", "discrete", "--out", "mine"],
        "not a whsumo run",
    ),
    "out-is-a-file": (
        ["run", "tiny.toml", "--engine", "discrete", "--out", "afile"],
        "not a folder",
    ),
    "out-under-a-file": (
        ["run", "tiny.toml", "--engine", "discrete", "--out", "afile/run"],
        "cannot write here",
    ),
    "out-in-proc": (
        ["run", "tiny.toml", "--engine", "discrete", "--out", "/proc/whsumo-run"],
        "cannot write here",
    ),
    "floor-too-large": (["validate", "huge.toml"], "WHSUMO_MAX_CELLS"),
    "run-floor-too-large": (
        ["run", "huge.toml", "--engine", "discrete", "--out", "done"],
        "limit of",
    ),
    "max-steps-too-large": (
        ["run", "tiny.toml", "--max-steps", "100000000000000000000", "--out", "done"],
        "sim.max_steps",
    ),
    "sweep-no-workers": (["sweep", "tiny.toml", "--workers", "0", "--out", "sw"], "--workers"),
    "sweep-negative-workers": (
        ["sweep", "tiny.toml", "--workers", "-3", "--out", "sw"],
        "--workers",
    ),
    "empty-scenario": (["run", "empty.toml", "--out", "done"], "is empty"),
    "folder-as-scenario": (["validate", "mine"], "is a folder"),
    "tasks-on-fixed-list": (
        ["run", "lab", "--engine", "discrete", "--tasks", "3", "--out", "done"],
        "fixed task list",
    ),
    "frequency-on-fixed-list": (
        ["run", "lab", "--engine", "discrete", "--frequency", "2", "--out", "done"],
        "fixed task list",
    ),
    "sweep-frequencies-on-fixed-list": (
        ["sweep", "lab", "--frequencies", "1,2", "--out", "sw"],
        "fixed task list",
    ),
    "planner-option-for-baseline": (
        ["run", "lab", "--controller", "sumo", "--kh", "0", "--out", "done"],
        "does not apply",
    ),
    "replay-a-discrete-run": (["replay", "done"], "only SUMO runs"),
    "replay-speed-without-gui": (["replay", "done", "--speed", "2"], "discrete"),
    "view-nothing": (["view", "mine"], "no trajectory.npz"),
    "sweep-step-length-discrete": (
        ["sweep", "tiny.toml", "--step-length", "0.5", "--out", "sw"],
        "needs --engine sumo",
    ),
    "planner-workers-without-rolling": (
        ["run", "lab", "--engine", "discrete", "--no-rolling", "--planner-workers", "2"],
        "--planner-workers",
    ),
    "no-tasks": (
        ["run", "tiny.toml", "--engine", "discrete", "--tasks", "0"],
        "--tasks: tasks.count: must be at least 1",
    ),
    "override-named-by-its-flag": (
        ["run", "tiny.toml", "--engine", "discrete", "--horizon", "0"],
        "--horizon: planner.horizon",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(BAD_INPUT))
def test_bad_input_is_one_line_exit_2_and_changes_nothing(workdir, case):
    args, says = BAD_INPUT[case]
    before = tree(workdir)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = whsumo(*args, cwd=workdir, env=env)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("whsumo: error: ") and says in lines[0], lines[0]
    assert tree(workdir) == before  # nothing written, nothing replaced, nothing removed


def test_a_failing_run_never_starts_the_simulation(workdir, monkeypatch):
    """The output folder is checked first: the discrete engine used to find out only after
    the whole simulation."""
    monkeypatch.setattr(Loop, "run", lambda self: pytest.fail("the simulation started"))
    assert run_tiny(workdir, "/proc/whsumo-run") == 2


@pytest.mark.slow
def test_a_run_folder_whose_sumo_folder_is_not_ours_is_not_replaced(workdir):
    (workdir / "done" / "sumo").mkdir()
    (workdir / "done" / "sumo" / "mine.txt").write_text("a user's file")
    before = tree(workdir)
    done = whsumo(
        "run", "tiny.toml", "--engine", "discrete", "--quiet", "--out", "done", cwd=workdir
    )
    assert done.returncode == 2 and "sumo/" in done.stderr
    assert tree(workdir) == before


@pytest.mark.slow
def test_a_rerun_replaces_a_run_only_when_it_is_complete(workdir):
    before = json.loads((workdir / "done" / "summary.json").read_text())
    done = whsumo(
        "run",
        "tiny.toml",
        "--engine",
        "discrete",
        "--quiet",
        "--seed",
        "9",
        "--out",
        "done",
        cwd=workdir,
    )
    assert done.returncode == 0, done.stderr
    after = json.loads((workdir / "done" / "summary.json").read_text())
    assert (before["seed"], after["seed"]) == (3, 9)
    assert not [p for p in workdir.iterdir() if p.name.startswith(".done.")]  # no leftovers


def test_a_result_left_aside_by_a_process_killed_mid_swap_is_put_back(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    old = tmp_path / f".done.{int(dead.stdout)}-0badf00d.old"  # the first rename happened
    old.mkdir()
    (old / "summary.json").write_text('{"steps": 7}')
    work = work_dir(tmp_path / "done")
    assert (tmp_path / "done" / "summary.json").read_text() == '{"steps": 7}'
    assert not old.exists() and work.is_dir() and work.parent == tmp_path


def _start_sumo_run(workdir: Path, out: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "whsumo.cli",
            "run",
            "paper",
            "--tasks",
            "300",
            "--quiet",
            "--out",
            out,
        ],
        cwd=workdir,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C as in a terminal, even when these tests run in the background (a shell starts
        # background jobs with SIGINT ignored, and a child keeps that: Python then never
        # raises KeyboardInterrupt)
        preexec_fn=_ctrl_c_as_in_a_terminal,
    )


def _ctrl_c_as_in_a_terminal() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_until_running(workdir: Path, out: str, process: subprocess.Popen) -> Path:
    """The run's work folder, once SUMO is stepping in it (its command log exists)."""
    for _ in range(600):
        work = [p for p in workdir.iterdir() if p.name.startswith(f".{out}.")]
        if work and (work[0] / "sumo" / "commands.jsonl.gz").exists():
            time.sleep(1.0)
            return work[0]
        assert process.poll() is None, process.communicate()
        time.sleep(0.1)
    raise AssertionError("the run never got going")


@pytest.mark.sumo
@pytest.mark.parametrize("how", ["SIGINT", "SIGKILL"])
def test_a_killed_rerun_leaves_the_previous_result_as_it_was(workdir, how):
    before = tree(workdir / "done")
    process = _start_sumo_run(workdir, "done")
    work = _wait_until_running(workdir, "done", process)
    process.send_signal(getattr(signal, how))
    _, err = process.communicate(timeout=60)
    assert tree(workdir / "done") == before
    if how == "SIGINT":
        assert process.returncode == 130 and "interrupted" in err
        assert not work.exists()  # an interrupted run cleans up after itself
    else:
        assert work.exists()  # a killed one cannot; the next run does
        done = whsumo(
            "run", "tiny.toml", "--engine", "discrete", "--quiet", "--out", "done", cwd=workdir
        )
        assert done.returncode == 0, done.stderr
        assert not work.exists()
        assert not [p for p in workdir.iterdir() if p.name.startswith(".done.")]


# a sweep of 8 tiny runs on 2 workers (long enough to be killed half-way)
SWEEP = (
    "sweep",
    "tiny.toml",
    "--experiments",
    "A",
    "--frequencies",
    "0.5,1,1.5,2",
    "--trials",
    "2",
    "--workers",
    "2",
    "--quiet",
    "--out",
    "sw",
)


def _descendants(pid: int) -> set[int]:
    """Every process below `pid` (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_killing_a_sweep_ends_its_workers_and_keeps_finished_runs(workdir):
    process = subprocess.Popen(
        [sys.executable, "-m", "whsumo.cli", *SWEEP],
        cwd=workdir,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    for _ in range(600):
        finished = list((workdir / "sw" / "runs").glob("*/summary.json"))
        workers = _descendants(process.pid)
        if finished and len(workers) >= 2:
            break
        assert process.poll() is None, process.communicate()
        time.sleep(0.1)
    else:
        raise AssertionError("the sweep never had a finished run and its workers")
    kept = {p: p.read_bytes() for p in finished}
    process.kill()
    process.wait(timeout=30)
    for _ in range(200):
        if not any(_alive(pid) for pid in workers):
            break
        time.sleep(0.1)
    left = [pid for pid in workers if _alive(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, "worker or resource-tracker processes outlived their sweep"
    assert all(p.read_bytes() == data for p, data in kept.items())
    # the interrupted sweep resumes: every run finished, none run twice
    done = whsumo(*SWEEP, cwd=workdir)
    assert done.returncode == 0, done.stderr
    skipped = int(re.search(r"(\d+) skipped", done.stdout).group(1))
    assert len(kept) <= skipped < 8


@pytest.mark.slow
def test_default_run_folders_differ_by_configuration_and_stay_under_runs(workdir):
    for tasks in ("5", "3"):
        done = whsumo(
            "run", "tiny.toml", "--engine", "discrete", "--quiet", "--tasks", tasks, cwd=workdir
        )
        assert done.returncode == 0, done.stderr
    folders = sorted(p.name for p in (workdir / "runs").iterdir())
    assert len(folders) == 2 and all(f.startswith("tiny-discrete-s3-") for f in folders)
    assert (
        f"results in runs/{folders[0]}" in done.stdout
        or f"results in runs/{folders[1]}" in done.stdout
    )
    done = whsumo("run", "escape.toml", "--engine", "discrete", "--quiet", cwd=workdir)
    assert done.returncode == 0, done.stderr
    assert not (workdir.parent / "x-discrete-s3").exists()
    escaped = [p for p in (workdir / "runs").iterdir() if "x-discrete" in p.name]
    assert len(escaped) == 1 and escaped[0].parent == workdir / "runs"


@pytest.mark.sumo
def test_sweep_seeds_beyond_sumos_int_reach_the_sumocfg_derived(tmp_path):
    seed = 2**32 + 5
    scenario = load_scenario("lab").with_overrides(seed=seed)
    run(scenario, engine="discrete")  # the scenario seed itself is fine for whsumo
    path = write_scenario(tmp_path / "lab.toml", to_dict(scenario))
    assert main(["export", str(path), "-o", str(tmp_path / "x")]) == 0
    text = (tmp_path / "x" / "lab.sumocfg").read_text()
    assert re.search(r'<seed value="(\d+)"', text).group(1) == str(sumo_seed(seed))
    assert sumo_seed(seed) < 2**31


@pytest.mark.sumo
def test_an_unsafe_run_says_so_in_its_headline_outcome_and_exit_code(tmp_path, capsys):
    """The SUMO-routing baseline on a crowded strip collides: never "finished"."""
    sys.path.insert(0, str(ROOT / "tests" / "engine"))
    from cosimhelp import strip_scenario

    path = write_scenario(
        tmp_path / "strip.toml", to_dict(strip_scenario(robots=10, tasks=20, seed=1, level=1))
    )
    code = main(["run", str(path), "--controller", "sumo", "--quiet", "--out", str(tmp_path / "r")])
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    out = capsys.readouterr().out
    assert summary["collisions"] > 0 and summary["tasks_finished"] == 20
    assert (summary["outcome"], summary["safe"], summary["ok"], code) == ("unsafe", False, False, 1)
    assert "UNSAFE: all 20 tasks finished, but with" in out.splitlines()[0]


def test_indices_with_no_data_are_null_not_zero(tmp_path, capsys):
    (tmp_path / "tiny.toml").write_text(TINY)
    code = run_tiny(tmp_path, tmp_path / "r", "--max-steps", "5")
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    out = capsys.readouterr().out
    assert code == 1 and summary["outcome"] == "max_steps" and summary["tasks_finished"] == 0
    assert summary["makespan"] is None and summary["ave_task_finish_time"] is None
    assert "makespan           n/a" in out and "task finish time   n/a" in out
    assert "STOPPED at max_steps (5 steps) after 0 of 15 tasks" in out


def _release_everything(self, held=None, step=None):
    """A broken executor: every robot moves to its next planned cell at once, its planned
    waits and whoever is there ignored (the world holds the delayed ones; the onboard
    avoidance behind it stops what would collide)."""
    nxt = np.minimum(self.pos + 1, self.rows.length - 1)
    go = nxt > self.pos
    self.granted = np.where(go, np.maximum(self.granted, nxt), self.granted)
    return np.where(go, self.rows.cells[np.arange(self.n), nxt], -1)


def test_onboard_stops_are_not_unsafe_and_the_readme_says_so(monkeypatch):
    # the executor keeps robots apart, so the avoidance behind it stops nothing: break it
    monkeypatch.setattr(Executor, "moves", _release_everything)
    scenario = parse_scenario({**_tiny_dict(), "uncertainty": {"level": 0}})
    summary = run(scenario, engine="discrete").summary
    assert summary.safety_stops > 0 and summary.planner_errors == 0
    assert summary.ok and summary.outcome == "finished"
    readme = (ROOT / "README.md").read_text()
    assert "onboard stops" in readme and "not collisions" in readme


def _tiny_dict() -> dict:
    import tomllib

    return tomllib.loads(TINY)


def test_the_progress_bar_ends_on_the_final_counts():
    buffer = io.StringIO()
    display = run_progress("tiny", console=Console(file=buffer, force_terminal=True, width=120))
    for step in range(1, 52):  # the last update is at step 51, not a multiple of 5
        display.step(step, {"finished": step - 10, "total": 50, "waiting": 1, "lost": 0})
    display.close()
    frames = re.findall(r"(\d+)/50", buffer.getvalue())
    assert frames and frames[-1] == "41"  # what the summary will say, not step 50's 40


def test_a_fleet_mostly_offline_is_reported_as_a_stall_with_its_reason():
    few = {
        **_tiny_dict(),
        "fleet": {"robots": 4},
        "uncertainty": {"level": 5},
        "planner": {"deadlock_steps": 100},
        "tasks": {"count": 20, "frequency": 0.5},
    }
    summary = run(parse_scenario(few), engine="discrete").summary
    assert summary.outcome == "stall" and summary.steps < 1000
    assert "link_model" in summary.stall_reason and "about 10 robots" in summary.stall_reason
    few["uncertainty"] = {"level": 5, "link_model": "per_robot", "link_p": 0.002}
    summary = run(parse_scenario(few), engine="discrete").summary
    assert summary.outcome == "finished" and summary.tasks_finished == 20


@pytest.mark.slow
def test_result_files_get_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        (tmp_path / "tiny.toml").write_text(TINY)
        assert run_tiny(tmp_path, tmp_path / "r") == 0
        assert main(["report", str(tmp_path / "r")]) == 0
    finally:
        os.umask(old)
    modes = {p.name: p.stat().st_mode & 0o777 for p in (tmp_path / "r").iterdir() if p.is_file()}
    assert {"summary.json", "tasks.csv", "report.html"} <= set(modes)
    assert set(modes.values()) == {0o644}, modes


def test_nothing_shipped_points_outside_the_repository():
    shipped = [
        ROOT / "README.md",
        ROOT / "pyproject.toml",
        *(ROOT / "docs").rglob("*"),
        *(ROOT / "whsumo").rglob("*.py"),
        *(ROOT / "scenarios").rglob("*"),
    ]
    for path in shipped:
        if path.is_file():
            text = path.read_text(errors="replace")
            assert "../shared" not in text and ".library" not in text, path
    readme = (ROOT / "README.md").read_text()
    assert "docs/design.md" in readme and "docs/cosim-notes.md" in readme
    assert "1904.01303" in (ROOT / "docs" / "design.md").read_text()
