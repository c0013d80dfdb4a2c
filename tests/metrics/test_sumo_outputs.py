"""SUMO's own outputs of a run (`--sumo-output`, `--sumo-option`): the files, what they say,
that they leave the run as it was, the report's lane figure, and SUMO's own plotting tools."""

from __future__ import annotations

import csv
import gzip
import json
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import sumo

from whsumo.cli import main
from whsumo.metrics.edgedata import lane_traffic

pytestmark = pytest.mark.sumo
OUTPUTS = (
    "fcd.xml.gz",
    "edgedata.xml",
    "lanedata.xml",
    "tripinfo.xml",
    "collisions.xml",
    "summary.xml",
    "statistics.xml",
)


@pytest.fixture(scope="module")
def lab_out(tmp_path_factory) -> Path:
    """The lab in SUMO with its outputs, and FCD accelerations asked for through --sumo-option."""
    out = tmp_path_factory.mktemp("outputs") / "lab"
    args = ["run", "lab", "--sumo-output", "--out", str(out), "--quiet"]
    assert main([*args, "--sumo-option", "fcd-output.acceleration=true"]) == 0
    return out


def _tasks(run_dir: Path) -> list[dict[str, str]]:
    with (run_dir / "tasks.csv").open(newline="") as handle:
        return list(csv.DictReader(handle))


def _legs(run_dir: Path) -> list[dict[str, str]]:
    return [e.attrib for e in ET.parse(run_dir / "sumo" / "tripinfo.xml").getroot()]


def test_every_output_is_in_the_run_folder_and_names_its_files_relative_to_it(lab_out):
    sumo_dir = lab_out / "sumo"
    for name in OUTPUTS:
        opener = gzip.open if name.endswith(".gz") else open
        with opener(sumo_dir / name, "rt") as handle:
            text = handle.read()
        ET.fromstring(re.sub(r"<\?xml[^>]*\?>", "", text, count=1).strip())  # well-formed
        # SUMO's header repeats its options: every file it names exists beside the output
        named = re.findall(r'<[\w.-]+(?:-file|-files|-output|error-log) value="([^"]+)"', text)
        assert name == "tripinfo.xml" or named, name
        for value in named:
            for file in value.split(","):
                assert not Path(file).is_absolute(), (name, file)
                assert (sumo_dir / file).is_file(), (name, file)


def test_fcd_has_every_robot_at_every_control_step(lab_out):
    steps = int(json.loads((lab_out / "summary.json").read_text())["steps"])
    with gzip.open(lab_out / "sumo" / "fcd.xml.gz", "rt") as handle:
        root = ET.parse(handle).getroot()
    times = [float(t.get("time")) for t in root]
    assert len(times) >= steps and np.allclose(np.diff(times), 1.0)  # one per control step
    for timestep in root:
        assert sorted(v.get("id") for v in timestep) == [f"robot{i}" for i in range(7)]
    assert all(v.get("acceleration") is not None for v in root[-1])  # the --sumo-option


def test_edge_and_lane_data_come_per_scenario_interval_with_their_measures(lab_out):
    for name, tag in (("edgedata.xml", "edge"), ("lanedata.xml", "lane")):
        root = ET.parse(lab_out / "sumo" / name).getroot()
        intervals = root.findall("interval")
        assert len(intervals) >= 5
        for interval in intervals:  # the lab's sim.output_interval_s = 10
            assert float(interval.get("end")) - float(interval.get("begin")) <= 10.0 + 1e-9
        assert float(intervals[1].get("end")) - float(intervals[1].get("begin")) == 10.0
        records = list(root.iter(tag))
        for measure in ("entered", "left", "density", "occupancy", "speed", "waitingTime"):
            assert all(measure in r.attrib for r in records), (name, measure)
        assert sum(int(r.get("entered")) for r in records) > 50


def test_tripinfo_has_a_pickup_and_a_delivery_leg_per_task_where_tasks_csv_says(lab_out):
    tasks = {t["task"]: t for t in _tasks(lab_out)}
    legs = _legs(lab_out)
    kinds = Counter((leg["task"], leg["leg"]) for leg in legs if leg["task"])
    assert kinds == Counter({(t, k): 1 for t in tasks for k in ("pickup", "delivery")})
    by_task = {(leg["task"], leg["leg"]): leg for leg in legs if leg["task"]}
    for task_id, task in tasks.items():
        pickup, delivery = by_task[task_id, "pickup"], by_task[task_id, "delivery"]
        assert pickup["robot"] == delivery["robot"] == task["robot"]
        assert (pickup["to"], delivery["from"], delivery["to"]) == (
            task["pickup"],
            task["pickup"],
            task["working"],
        )
        # SUMO time runs half a second ahead of the control step (the fleet's start)
        assert float(pickup["arrival"]) <= float(task["picked"]) + 1.0
        assert float(pickup["arrival"]) <= float(delivery["depart"])
        assert float(delivery["arrival"]) <= float(task["finished"]) + 1.0
        assert float(delivery["routeLength"]) > 0.3  # at least a cell driven
    for robot in {leg["robot"] for leg in legs}:  # each robot's legs chain station to station
        mine = [leg for leg in legs if leg["robot"] == robot]
        for before, after in zip(mine, mine[1:], strict=False):
            assert before["to"] == after["from"] and float(before["arrival"]) <= float(
                after["depart"]
            )


def test_sumo_outputs_leave_the_run_as_it_was(lab_out, tmp_path):
    plain = tmp_path / "plain"
    assert main(["run", "lab", "--out", str(plain), "--quiet"]) == 0
    assert (plain / "tasks.csv").read_text() == (lab_out / "tasks.csv").read_text()
    replay_check = "sumo/replay.json"
    assert (plain / replay_check).read_text() == (lab_out / replay_check).read_text()
    assert not (plain / "sumo" / "fcd.xml.gz").exists()


@pytest.mark.parametrize(
    "option, says",
    [
        ("time-to-teleport=300", "time-to-teleport: cannot be changed: teleporting is always off"),
        ("--seed=3", "seed: cannot be changed"),
        ("e=100", "e: cannot be changed"),
        ("fcd-output=x.xml", "fcd-output: cannot be changed"),
        ("device.tripinfo.probability=0", "legs read every robot's tripinfo device"),
        ("no-such-option=1", "sumo refuses it: On processing option '--no-such-option'"),
        ("fcd-output.geo=maybe", "'maybe' is not a valid bool"),
        ("fcd-output.geo", "must be KEY=VALUE"),
    ],
)
def test_a_sumo_option_that_would_break_the_run_is_refused_in_one_line(
    tmp_path, capsys, option, says
):
    out = tmp_path / "x"
    assert main(["run", "lab", f"--sumo-option={option}", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("whsumo: error: --sumo-option"), err
    assert says in err[0]
    assert not out.exists() and not list(tmp_path.iterdir())


def test_a_sumo_option_needs_the_sumo_engine(tmp_path, capsys):
    args = ["run", "lab", "--engine", "discrete", "--sumo-option", "fcd-output.geo=true"]
    assert main([*args, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "--sumo-option" in capsys.readouterr().err


def test_the_report_draws_the_floor_by_lane_occupancy_and_speed(lab_out):
    assert main(["report", str(lab_out)]) == 0
    assert "fig_floor_traffic.png" in (lab_out / "report.md").read_text()
    from PIL import Image

    image = np.asarray(Image.open(lab_out / "fig_floor_traffic.png").convert("RGB")).astype(int)
    red = (image[..., 0] > 150) & (image[..., 1] < 90) & (image[..., 2] < 90)
    assert red.sum() > 500  # the busiest lanes, in the occupancy panel's dark reds


def test_lane_traffic_weights_occupancy_by_time_and_speed_by_robot_seconds(tmp_path):
    path = tmp_path / "lanedata.xml"
    path.write_text(
        '<meandata><interval begin="0" end="10" id="l">'
        '<lane id="a_0" occupancy="4" speed="1.0" sampledSeconds="2"/>'
        '<lane id="b_0" occupancy="1" speed="0.5" sampledSeconds="1"/></interval>'
        '<interval begin="10" end="30" id="l">'
        '<lane id="a_0" occupancy="1" speed="0.25" sampledSeconds="6"/></interval></meandata>'
    )
    traffic = lane_traffic(path)
    assert traffic.seconds == 30.0
    assert traffic.occupancy["a_0"] == pytest.approx((4 * 10 + 1 * 20) / 30)
    assert traffic.occupancy["b_0"] == pytest.approx(10 / 30)  # absent later: 0 % then
    assert traffic.speed["a_0"] == pytest.approx((1.0 * 2 + 0.25 * 6) / 8)


def test_sumo_plotting_tool_from_the_readme_plots_the_legs(lab_out, tmp_path):
    """The README's plotXMLAttributes command, with this install's SUMO tools."""
    tools = Path(sumo.SUMO_HOME) / "tools" / "visualization"
    picture = tmp_path / "legs.png"
    done = subprocess.run(
        [
            sys.executable,
            str(tools / "plotXMLAttributes.py"),
            "-x",
            "depart",
            "-y",
            "routeLength",
            "-i",
            "robot",
            "--scatterplot",
            "--blind",
            "-o",
            str(picture),
            str(lab_out / "sumo" / "tripinfo.xml"),
        ],
        env={**os.environ, "SUMO_HOME": sumo.SUMO_HOME, "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert picture.stat().st_size > 10_000
