"""Golden same-seed outputs: a change of the controller's or a world's decisions shows up here.

Each case runs a scenario with seed 1 and compares the digests of its tasks.csv and of its
steps.csv without the timing column against the stored ones. A digest that changes means the
run decided something differently: make that change in a commit of its own, say why, and
record the new digests there (`python tests/test_golden.py` prints them). SUMO's numbers are
those of the SUMO version pinned in pyproject.toml.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import sys
from pathlib import Path

import pytest

from whsumo.cli import main

# case -> (whsumo run arguments, tasks.csv digest, steps.csv digest without cal_time)
GOLDEN = {
    "lab-discrete": (["lab", "--engine", "discrete"], "f74b9a83a6458bcf", "ab54a56da555836c"),
    "lab-L3-discrete": (
        ["lab", "--engine", "discrete", "--level", "3"],
        "276c784a44160cae",
        "f03f0cd25455b233",
    ),
    "lab-norolling-discrete": (
        ["lab", "--engine", "discrete", "--no-rolling"],
        "6923dc70d2368896",
        "fd9fb4b30e338700",
    ),
    "paper60-discrete": (
        ["paper", "--engine", "discrete", "--tasks", "60", "--level", "1"],
        "05b4768a462a2e89",
        "929f2996c1e47a0a",
    ),
    "lab-sumo": (["lab", "--engine", "sumo"], "41c48c64e46daefb", "5770759c4c452d6b"),
    "lab-L3-sumo": (
        ["lab", "--engine", "sumo", "--level", "3"],
        "a936f8fb75963d89",
        "4aa56265177df626",
    ),
    "lab-norolling-sumo": (
        ["lab", "--engine", "sumo", "--no-rolling"],
        "5e539dc8b4111090",
        "2d7708073b2ec061",
    ),
    "lab-sumo-controller": (
        ["lab", "--engine", "sumo", "--controller", "sumo"],
        "4ac1e3e9e7455df8",
        "8828b4c45891476a",
    ),
    "paper60-sumo": (
        ["paper", "--engine", "sumo", "--tasks", "60", "--level", "1"],
        "1a6c421ff48de329",
        "652108e6870438b5",
    ),
    # A two-way grid floor of one-cell aisles (AISLES below), errands, faults of level 1.
    "aisles-discrete": (
        ["AISLES", "--engine", "discrete"],
        "b9d3205d6ca0d2c8",
        "d4495652c0a90ce7",
    ),
    "aisles-sumo": (["AISLES", "--engine", "sumo"], "c9a6fbe566fd44c4", "76c004b5da540cbd"),
}

# Shelf blocks between one-cell-wide aisles, task cells in them, homes in a band along the top
# (a robot parked in a one-cell aisle would wall it off).
AISLES_MAP = """\
.r.r.r.r.r.r.r.r.
.................
.@@@.@@@.@@@.@@@.
.@@@.@@@.@@@.@@@.
..e...e...e...e..
.@@@.@@@.@@@.@@@.
.@@@.@@@.@@@.@@@.
..e...e...e...e..
"""
AISLES = """\
name = "aisles"
[layout]
generator = "map"
map = "aisles.map"
floor = "two-way"
[fleet]
robots = 8
[tasks]
model = "errands"
count = 30
errands = 2
reveal = 1.0
[uncertainty]
level = 1
[sim]
max_steps = 1500
"""


def digests(run_dir: Path) -> tuple[str, str]:
    """(tasks.csv digest, steps.csv digest without the cal_time column), 16 hex digits."""
    tasks = hashlib.sha256((run_dir / "tasks.csv").read_bytes()).hexdigest()[:16]
    rows = list(csv.reader(io.StringIO((run_dir / "steps.csv").read_text())))
    timing = rows[0].index("cal_time")
    body = "\n".join(",".join(r[:timing] + r[timing + 1 :]) for r in rows)
    return tasks, hashlib.sha256(body.encode()).hexdigest()[:16]


def _run(case: str, out: Path) -> None:
    args = GOLDEN[case][0]
    if args[0] == "AISLES":
        out.parent.joinpath("aisles.map").write_text(AISLES_MAP, encoding="utf-8")
        scenario = out.parent / "aisles.toml"
        scenario.write_text(AISLES, encoding="utf-8")
        args = [str(scenario), *args[1:]]
    code = main(["run", *args, "--seed", "1", "--quiet", "--out", str(out)])
    assert code == 0, f"{case}: whsumo run exited {code}"
    summary = json.loads((out / "summary.json").read_text())
    # the independent monitor (both worlds) and SUMO's own count (SUMO only)
    assert summary["collisions"] == 0 and summary.get("sumo_collisions", 0) == 0, case
    assert summary["planner_errors"] == 0, case  # at every level
    if summary["engine"] == "discrete" and summary["faults"].startswith("no faults"):
        assert summary["safety_stops"] == 0, case  # nothing delays a robot: a planner bug


@pytest.mark.parametrize("case", [c for c in GOLDEN if c.endswith("discrete")])
def test_discrete_golden(case, tmp_path):
    _run(case, tmp_path / "run")
    assert digests(tmp_path / "run") == GOLDEN[case][1:], f"{case}: the decisions changed"


@pytest.mark.sumo
@pytest.mark.parametrize("case", [c for c in GOLDEN if not c.endswith("discrete")])
def test_sumo_golden(case, tmp_path):
    _run(case, tmp_path / "run")
    assert digests(tmp_path / "run") == GOLDEN[case][1:], f"{case}: the decisions changed"


if __name__ == "__main__":  # print the digests of the current code, to record them
    import tempfile

    for name in GOLDEN:
        with tempfile.TemporaryDirectory() as tmp:
            _run(name, Path(tmp) / "run")
            print(name, *digests(Path(tmp) / "run"))
    sys.exit(0)
