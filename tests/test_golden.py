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
import sys
from pathlib import Path

import pytest

from whsumo.cli import main

# case -> (whsumo run arguments, tasks.csv digest, steps.csv digest without cal_time)
GOLDEN = {
    "lab-discrete": (["lab", "--engine", "discrete"],
                     "96f5ff6ac707bd6f", "caf3c9ceb25b6a4e"),
    "lab-L3-discrete": (["lab", "--engine", "discrete", "--level", "3"],
                        "2759e0c853ecbed6", "8e6f2add315363b9"),
    "lab-norolling-discrete": (["lab", "--engine", "discrete", "--no-rolling"],
                               "6923dc70d2368896", "fd9fb4b30e338700"),
    "paper60-discrete": (["paper", "--engine", "discrete", "--tasks", "60", "--level", "1"],
                         "8bb3f4075270faea", "f0068cd2009ee64d"),
    "lab-sumo": (["lab", "--engine", "sumo"], "493b5deeaa956aa3", "d857dcbfd35f0989"),
    "lab-L3-sumo": (["lab", "--engine", "sumo", "--level", "3"],
                    "7b643d46f543d901", "179b890d2b731522"),
    "lab-norolling-sumo": (["lab", "--engine", "sumo", "--no-rolling"],
                           "2691ee2f1617ef99", "83d683a019249e17"),
    "lab-sumo-controller": (["lab", "--engine", "sumo", "--controller", "sumo"],
                            "4ac1e3e9e7455df8", "d039f309c80267bc"),
    "paper60-sumo": (["paper", "--engine", "sumo", "--tasks", "60", "--level", "1"],
                     "123cec8e03616085", "a120a889bd2f3abe"),
}


def digests(run_dir: Path) -> tuple[str, str]:
    """(tasks.csv digest, steps.csv digest without the cal_time column), 16 hex digits."""
    tasks = hashlib.sha256((run_dir / "tasks.csv").read_bytes()).hexdigest()[:16]
    rows = list(csv.reader(io.StringIO((run_dir / "steps.csv").read_text())))
    timing = rows[0].index("cal_time")
    body = "\n".join(",".join(r[:timing] + r[timing + 1:]) for r in rows)
    return tasks, hashlib.sha256(body.encode()).hexdigest()[:16]


def _run(case: str, out: Path) -> None:
    args = GOLDEN[case][0]
    code = main(["run", *args, "--seed", "1", "--quiet", "--out", str(out)])
    assert code == 0, f"{case}: whsumo run exited {code}"


@pytest.mark.parametrize("case", [c for c in GOLDEN if c.endswith("discrete")])
def test_discrete_golden(case, tmp_path):
    _run(case, tmp_path)
    assert digests(tmp_path) == GOLDEN[case][1:], f"{case}: the decisions changed"


@pytest.mark.sumo
@pytest.mark.parametrize("case", [c for c in GOLDEN if not c.endswith("discrete")])
def test_sumo_golden(case, tmp_path):
    _run(case, tmp_path)
    assert digests(tmp_path) == GOLDEN[case][1:], f"{case}: the decisions changed"


if __name__ == "__main__":  # print the digests of the current code, to record them
    import tempfile

    for name in GOLDEN:
        with tempfile.TemporaryDirectory() as tmp:
            _run(name, Path(tmp))
            print(name, *digests(Path(tmp)))
    sys.exit(0)
