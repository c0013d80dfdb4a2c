"""trajectory.npz: what the recorder is given comes back from a plain `np.load`, packed as the
format says (centimetres, 256ths of a turn, 255ths of full heat), with the floor and the tasks."""

from __future__ import annotations

import math
import re
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from whsumo.config import load_scenario
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.layout.model import CellKind
from whsumo.metrics.synthetic import synthetic_run
from whsumo.metrics.trajectory import (
    COUNTERS,
    FLAG_HELD,
    STATE_NAMES,
    TrajectoryRecorder,
    load_trajectory,
    positions_m,
    xy_unit_for,
)

DOC = Path(__file__).resolve().parents[2] / "docs" / "trajectory.md"


@pytest.fixture(scope="module")
def layout(tiny_file):
    return build_layout(load_scenario(tiny_file))


@pytest.fixture(scope="module")
def saved(layout, tmp_path_factory):
    recorder, tasks = synthetic_run(layout, 8, 120, seed=5)
    path = recorder.save(tmp_path_factory.mktemp("traj") / "trajectory.npz", tasks=tasks)
    return recorder, tasks, path


def _counters(**values: int) -> dict[str, int]:
    return {k: values.get(k, 0) for k in COUNTERS}


def test_plain_np_load_reads_every_key_without_pickle(saved, layout):
    recorder, tasks, path = saved
    with np.load(path, allow_pickle=False) as data:
        keys = set(data.files)
        arrays = {k: data[k] for k in keys}
    assert {
        "format",
        "steps",
        "x_cm",
        "y_cm",
        "heading",
        "state",
        "flags",
        "task",
        "sector_heat",
        *COUNTERS,
        "cell_m",
        "floor_m",
        "cell_xy",
        "cell_kind",
        "cell_sector",
        "moves",
        "station_cell",
        "station_kind",
        "station_name",
        "task_pickup",
        "task_working",
        "task_published",
        "task_assigned",
        "task_picked",
        "task_finished",
        "state_names",
        "xy_unit_m",
        "control_step_s",
    } <= keys
    t, n = 121, 8
    assert int(arrays["format"]) == 2
    assert float(arrays["control_step_s"]) == 1.0
    assert arrays["steps"].dtype == np.int32 and list(arrays["steps"]) == list(range(t))
    for key, dtype in (
        ("x_cm", np.uint16),
        ("y_cm", np.uint16),
        ("heading", np.uint8),
        ("state", np.uint8),
        ("flags", np.uint8),
        ("task", np.int32),
    ):
        assert arrays[key].dtype == dtype and arrays[key].shape == (t, n), key
    assert arrays["sector_heat"].shape == (t, len(layout.sectors))
    assert arrays["sector_heat"].dtype == np.uint8
    for key in COUNTERS:
        assert arrays[key].dtype == np.int32 and arrays[key].shape == (t,)
    assert list(arrays["state_names"]) == list(STATE_NAMES)
    assert len(arrays["task_pickup"]) == len(tasks) > 0


def test_floor_arrays_are_the_layout(saved, layout):
    data = load_trajectory(saved[2])
    assert data["cell_m"] == layout.cell_m
    assert tuple(data["floor_m"]) == layout.floor_m
    assert np.array_equal(data["cell_xy"][:, 0], layout.x)
    assert np.array_equal(data["cell_xy"][:, 1], layout.y)
    assert np.array_equal(data["cell_kind"], layout.kind)
    assert np.array_equal(data["cell_sector"], layout.sector_of)
    assert {tuple(m) for m in data["moves"]} == set(layout.graph.edges)
    names = [s.name for s in layout.stations]
    assert list(data["station_name"]) == names
    kinds = ["robot", "task", "working"]
    assert [kinds[k] for k in data["station_kind"]] == [s.kind for s in layout.stations]
    assert list(data["station_cell"]) == [s.cell for s in layout.stations]


def test_positions_are_the_cells_the_robots_drove_on(saved, layout):
    data = load_trajectory(saved[2])
    assert data["xy_unit_m"] == pytest.approx(0.01)
    centres = {
        (round((x + 0.5) * layout.cell_m, 2), round((y + 0.5) * layout.cell_m, 2))
        for x, y in zip(layout.x, layout.y, strict=True)
    }
    road = {c for c, k in zip(range(layout.n_cells), layout.kind, strict=True) if k != CellKind.BAY}
    road_centres = {
        (
            round((layout.x[c] + 0.5) * layout.cell_m, 2),
            round((layout.y[c] + 0.5) * layout.cell_m, 2),
        )
        for c in road
    }
    for frame in (0, 60, 120):
        places = [tuple(round(v, 2) for v in p) for p in positions_m(data, frame)]
        assert set(places) <= road_centres <= centres
        assert len(set(places)) == len(places)  # never two robots in one cell
    moved = np.any(data["x_cm"][1:] != data["x_cm"][:-1]) or np.any(
        data["y_cm"][1:] != data["y_cm"][:-1]
    )
    assert moved


def test_values_are_packed_as_documented(layout, tmp_path):
    recorder = TrajectoryRecorder(layout, 4)
    heading = np.array([0.0, math.pi / 2, -math.pi / 2, 2 * math.pi - 1e-9])
    heat = np.zeros(len(layout.sectors))
    heat[:3] = [0.5, 1.0, 1.7]  # above full scale is clipped
    recorder.add(
        0,
        np.array([0.0, 1.234, 29.99, 15.0]),
        np.array([0.0, 2.0, 17.99, 0.005]),
        heading,
        np.array([0, 1, 3, 5]),
        np.array([0, 1, 2, 6]),
        np.array([-1, 0, 3, -1]),
        heat,
        _counters(
            tasks_waiting=4, tasks_in_progress=2, tasks_finished=1, delayed=1, disconnected=1
        ),
    )
    path = recorder.save(
        tmp_path / "t.npz",
        tasks={
            "task_pickup": [2, 3, 1, 0],
            "task_working": [5, -1, 4, 4],
            "task_published": [0, 1, 0, 0],
            "task_assigned": [0, -1, -1, 0],
            "task_picked": [-1, -1, -1, -1],
            "task_finished": [-1, -1, -1, -1],
        },
    )
    data = load_trajectory(path)
    assert list(data["x_cm"][0]) == [0, 123, 2999, 1500]
    assert list(data["y_cm"][0]) == [0, 200, 1799, 0]  # 0.5 cm rounds to even
    assert list(data["heading"][0]) == [0, 64, 192, 0]
    assert list(data["sector_heat"][0][:4]) == [128, 255, 255, 0]
    assert data["heat_full_scale"] == 1.0
    assert list(data["flags"][0]) == [0, 1, 2, 6]
    assert list(data["task"][0]) == [-1, 0, 3, -1]
    assert [int(data[k][0]) for k in COUNTERS] == [4, 2, 1, 1, 1]
    assert list(data["task_working"]) == [5, -1, 4, 4]


def test_task_objects_become_arrays_with_minus_one_for_not_happened(saved):
    _, tasks, path = saved
    data = load_trajectory(path)
    for key, attr in (
        ("task_published", "published"),
        ("task_assigned", "assigned"),
        ("task_finished", "finished"),
        ("task_pickup", "pickup"),
    ):
        expected = [-1 if getattr(t, attr) is None else getattr(t, attr) for t in tasks]
        assert list(data[key]) == expected
    assert (data["task_finished"] == -1).any()  # some tasks were still on their way
    carried = data["task"][data["task"] >= 0]
    assert carried.size and carried.max() < len(tasks)


def test_counters_and_flags_of_the_synthetic_run_agree(saved):
    data = load_trajectory(saved[2])
    held = (data["flags"] & FLAG_HELD) != 0
    assert held.any() and not held.all()
    assert np.array_equal(data["delayed"], ((data["flags"] & 2) != 0).sum(axis=1))
    assert np.array_equal(data["disconnected"], ((data["flags"] & 4) != 0).sum(axis=1))
    assert np.all(np.diff(data["tasks_finished"]) >= 0)


def test_large_floors_take_a_coarser_unit_so_they_still_fit():
    assert xy_unit_for((510.0, 320.0)) == pytest.approx(0.01)
    assert xy_unit_for((655.35, 10.0)) == pytest.approx(0.01)
    assert xy_unit_for((700.0, 10.0)) == pytest.approx(0.02)
    assert 1400.0 / xy_unit_for((1400.0, 10.0)) <= 65535


def test_recorder_refuses_wrong_shapes_and_steps(layout):
    recorder = TrajectoryRecorder(layout, 2)
    ok = dict(
        x_m=np.zeros(2),
        y_m=np.zeros(2),
        heading_rad=np.zeros(2),
        state=np.zeros(2),
        flags=np.zeros(2),
        task=np.zeros(2),
        sector_heat=np.zeros(len(layout.sectors)),
        counters=_counters(),
    )
    recorder.add(0, **ok)
    with pytest.raises(ValueError, match="steps must increase"):
        recorder.add(0, **ok)
    with pytest.raises(ValueError, match="x_m has shape"):
        recorder.add(1, **{**ok, "x_m": np.zeros(3)})
    with pytest.raises(ValueError, match="counters lack"):
        recorder.add(1, **{**ok, "counters": {"tasks_waiting": 0}})
    assert len(recorder) == 1


def test_a_file_of_another_format_is_refused(tmp_path):
    path = tmp_path / "t.npz"
    np.savez(path, format=np.int32(3), steps=np.zeros(0))
    with pytest.raises(InputError, match="format 3"):
        load_trajectory(path)


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def test_a_format_1_file_reads_with_the_counter_renamed(saved, tmp_path):
    arrays = _arrays(saved[2])
    arrays["format"] = np.int32(1)
    arrays["offline"] = arrays.pop("disconnected")
    del arrays["control_step_s"]
    np.savez_compressed(tmp_path / "old.npz", **arrays)
    data = load_trajectory(tmp_path / "old.npz")
    assert np.array_equal(data["disconnected"], arrays["offline"])
    assert data["control_step_s"] is None


@pytest.mark.parametrize(
    "damage, says",
    [
        (lambda a: a.update(y_cm=a["y_cm"][:, :-1]), "y_cm: has shape"),
        (lambda a: a.update(x_cm=a["x_cm"][:, :, None]), "x_cm: has shape"),
        (lambda a: a.update(sector_heat=a["sector_heat"][:, :1]), "sector_heat: has shape"),
        (lambda a: a.update(cell_xy=a["cell_xy"][:, :1]), "cell_xy: has shape"),
        (lambda a: a.update(steps=a["steps"].astype(float)), "steps: has dtype float64"),
        (lambda a: a.update(state=a["state"] + 10), "state: has values outside 0..9"),
        (lambda a: a.update(station_cell=a["station_cell"] + 10**6), "station_cell: has values"),
        (lambda a: a.update(task=a["task"] + 10**6), "task: has values outside"),
        (lambda a: a.update(control_step_s=np.float64(-1)), "control_step_s: must be positive"),
        (lambda a: a.pop("moves"), "moves: is missing"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_an_inconsistent_file_is_refused_naming_the_key(saved, tmp_path, damage, says):
    arrays = _arrays(saved[2])
    damage(arrays)
    np.savez_compressed(tmp_path / "bad.npz", **arrays)
    with pytest.raises(InputError, match=re.escape(says)):
        load_trajectory(tmp_path / "bad.npz")


def test_declared_sizes_are_checked_before_anything_is_inflated(saved, tmp_path):
    """A few hundred kB of zeros declaring 200 MB: refused from the headers alone, in one
    line, without the memory the arrays would take."""
    arrays = _arrays(saved[2])
    t, n = 5_000, 10_000
    for key in ("x_cm", "y_cm"):
        arrays[key] = np.zeros((t, n), np.uint16)
    path = tmp_path / "bomb.npz"
    np.savez_compressed(path, **arrays)
    assert path.stat().st_size < 2**20
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=r"x_cm: the arrays would take 19\d MB"):
            load_trajectory(path, max_bytes=64 * 2**20)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2**20


def test_an_entry_smaller_than_its_header_declares_is_refused(saved, tmp_path):
    """A forged .npy header claiming 10**9 rows over a few bytes: numpy would allocate them."""
    arrays = _arrays(saved[2])
    path = tmp_path / "forged.npz"
    np.savez_compressed(path, **arrays)
    with zipfile.ZipFile(path) as archive:
        entries = {i.filename: archive.read(i) for i in archive.infolist()}
    header = entries["steps.npy"][:128].decode("latin1")
    entries["steps.npy"] = (
        header.replace(
            f"({len(arrays['steps'])},)", "(1000000000,)".ljust(len(f"({len(arrays['steps'])},)"))
        ).encode("latin1")[:128]
        + entries["steps.npy"][128:]
    )
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    with pytest.raises(InputError, match="steps: declares int32 .1000000000,. .4,000,000,000"):
        load_trajectory(path)


def test_a_truncated_file_is_refused(saved, tmp_path):
    path = tmp_path / "cut.npz"
    path.write_bytes(saved[2].read_bytes()[:5000])
    with pytest.raises(InputError, match="cut.npz: cannot be read"):
        load_trajectory(path)


def test_the_documented_numpy_recipe_runs(saved):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert blocks, "docs/trajectory.md has no python example"
    recipe = blocks[0].replace('"run/trajectory.npz"', repr(str(saved[2])))
    namespace: dict = {}
    exec(compile(recipe, str(DOC), "exec"), namespace)  # noqa: S102 - our own documentation
    assert namespace["xy"].shape == (8, 2)


def test_the_documented_pandas_recipe_runs(saved):
    pd = pytest.importorskip("pandas")  # the analysis extra (the test extra brings it too)
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert len(blocks) >= 2, "docs/trajectory.md has no pandas example"
    recipe = "\n".join(blocks[:2]).replace('"run/trajectory.npz"', repr(str(saved[2])))
    namespace: dict = {}
    exec(compile(recipe, str(DOC), "exec"), namespace)  # noqa: S102 - our own documentation
    frames, steps, robots = namespace["frames"], namespace["T"], namespace["N"]
    assert isinstance(frames, pd.DataFrame) and len(frames) == steps * robots
    assert set(frames["state"].cat.categories) == set(namespace["t"]["state_names"])
    assert len(namespace["counters"]) == steps and len(namespace["tasks"]) > 0
