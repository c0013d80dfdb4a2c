"""view.html: a self-contained page whose blob decodes to the run's arrays, and, in real headless
Chromium, robots drawn in their state colour exactly where trajectory.npz puts them, a slider
and a play button that change the frame, a robot picker, a heat overlay and a clean console."""

from __future__ import annotations

import base64
import json
import os
import re
import zlib
from contextlib import contextmanager

import numpy as np
import pytest
from browserhelp import (
    close_to,
    expected_codes,
    find_chromium,
    hex_rgb,
    isolated,
    open_chromium,
    pixel,
    screenshot,
    wait_ready,
)

from whsumo.cli import main
from whsumo.config import load_scenario
from whsumo.layout import build_layout
from whsumo.metrics import viewer
from whsumo.metrics.synthetic import synthetic_run
from whsumo.metrics.trajectory import COUNTERS, STATE_NAMES, load_trajectory
from whsumo.metrics.viewer import pack, start_frame, write_viewer

ROBOTS, STEPS = 24, 160


@pytest.fixture(scope="module")
def run(tiny_file, tmp_path_factory):
    """A run folder with a synthetic trajectory, a summary and its view.html."""
    layout = build_layout(load_scenario(tiny_file))
    recorder, tasks = synthetic_run(layout, ROBOTS, STEPS, seed=11, fault_rate=0.02)
    folder = tmp_path_factory.mktemp("viewer") / "run"
    folder.mkdir()
    recorder.save(folder / "trajectory.npz", tasks=tasks)
    (folder / "summary.json").write_text(
        json.dumps({"engine": "discrete", "seed": 11, "config": {"name": "tiny"}})
    )
    page = write_viewer(folder)
    return folder, page, load_trajectory(folder / "trajectory.npz")


def _unpack(page: str) -> tuple[dict, bytes]:
    blob = re.search(r'id="whsumo-data">([^<]*)</script>', page).group(1)
    raw = zlib.decompress(base64.b64decode(blob))
    n = int.from_bytes(raw[:4], "little")
    return json.loads(raw[8 : 8 + n]), raw


def test_page_is_one_file_that_fetches_nothing(run):
    folder, page, _ = run
    text = page.read_text()
    assert page == folder / "view.html"
    assert "<title>whsumo run: tiny on discrete, seed 11</title>" in text
    assert not re.search(r"\b(src|href)\s*=\s*\"(?!data:)", text)  # no file or URL loaded
    assert "http://" not in text and "https://" not in text
    assert text.count("<script") == 2  # the data and the inline program


def test_blob_decodes_to_the_trajectory(run):
    _, page, data = run
    header, raw = _unpack(page.read_text())
    meta, specs = header["meta"], header["arrays"]
    assert (meta["frames"], meta["robots"]) == (STEPS + 1, ROBOTS)
    assert meta["station_names"] == list(data["station_name"])

    def array(name):
        spec = specs[name]
        assert spec["offset"] % 8 == 0  # typed-array views need aligned offsets
        count = int(np.prod(spec["shape"]))
        out = np.frombuffer(raw, spec["dtype"], count, spec["offset"]).reshape(spec["shape"])
        # What the page does: add the per-robot differences back up, wrapping at 2**16.
        return np.cumsum(out, axis=1, dtype=np.uint16) if spec["delta"] else out

    assert np.array_equal(array("x"), data["x_cm"].T)
    assert np.array_equal(array("y"), data["y_cm"].T)
    assert np.array_equal(array("state"), data["state"].T)
    assert np.array_equal(array("task"), data["task"].T)
    assert np.array_equal(array("counters"), np.stack([data[k] for k in COUNTERS]))


def test_positions_that_wrap_around_survive_the_difference_coding(run):
    data = dict(run[2])
    data["x_cm"] = data["x_cm"].copy()
    data["x_cm"][:, 0] = np.where(np.arange(len(data["x_cm"])) % 2, 65535, 0)
    header, raw = _unpack(
        base64.b64encode(zlib.compress(pack(data)))
        .decode()
        .join(['id="whsumo-data">', "</script>"])
    )
    spec = header["arrays"]["x"]
    diffs = np.frombuffer(raw, np.uint16, int(np.prod(spec["shape"])), spec["offset"])
    sums = np.cumsum(diffs.reshape(spec["shape"]), axis=1, dtype=np.uint16)
    assert np.array_equal(sums[0], data["x_cm"][:, 0])


def test_a_folder_without_trajectory_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="trajectory"):
        write_viewer(tmp_path)


# --- in the browser -----------------------------------------------------------------------

found = find_chromium()
browser = pytest.mark.browser


@pytest.fixture(scope="module")
def page(run, tmp_path_factory):
    if isinstance(found, str):
        pytest.skip(found)
    session = open_chromium(*found, profile=tmp_path_factory.mktemp("profile"))
    try:
        session.get(run[1].as_uri())
        wait_ready(session)
        yield session
        errors = [e for e in session.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, f"console errors: {errors}"
    finally:
        session.quit()


@browser
@pytest.mark.parametrize("step", [0, 37, 120])
def test_robots_are_drawn_in_their_state_colour_where_the_file_puts_them(page, run, step):
    data = run[2]
    palette = [hex_rgb(c) for c in page.execute_script("return window.whsumoViewer.colours;")]
    state = page.execute_script(f"return window.whsumoViewer.seek({step});")
    assert state["step"] == step and not state["playing"]
    view = page.execute_script("return window.whsumoViewer.transform();")
    image = screenshot(page)
    frame = state["frame"]
    codes = expected_codes(data, frame)
    unit = float(data["xy_unit_m"])
    checked = set()
    for robot in range(ROBOTS):
        if not isolated(data, frame, robot, float(data["cell_m"])):
            continue  # a neighbour's body could cover this one's centre
        x_m, y_m = data["x_cm"][frame, robot] * unit, data["y_cm"][frame, robot] * unit
        x = view["ox"] + x_m * view["scale"]
        y = view["oy"] + (view["floorH"] - y_m) * view["scale"]
        hook = page.execute_script(f"return window.whsumoViewer.robotPixel({robot});")
        assert abs(hook["x"] - x) < 0.01 and abs(hook["y"] - y) < 0.01
        colour = pixel(image, view["dpr"], x, y)
        assert close_to(colour, palette[codes[robot]]), (robot, colour, codes[robot])
        checked.add(int(codes[robot]))
    assert len(checked) >= 2  # more than one colour was really told apart


@browser
def test_the_floor_shows_stations_by_kind_and_nothing_off_the_floor(page, run):
    data = run[2]
    page.execute_script("window.whsumoViewer.seek(0);")
    view = page.execute_script("return window.whsumoViewer.transform();")
    image = screenshot(page)
    cell_m = float(data["cell_m"])
    occupied = {
        (int(x), int(y))
        for x, y in zip(
            data["x_cm"][0] // (100 * cell_m), data["y_cm"][0] // (100 * cell_m), strict=True
        )
    }
    seen = {}
    for cell, kind in zip(data["station_cell"], data["station_kind"], strict=True):
        cx, cy = data["cell_xy"][cell]
        if (cx, cy) in occupied:
            continue
        x = view["ox"] + (cx + 0.5) * cell_m * view["scale"]
        y = view["oy"] + (view["floorH"] - (cy + 0.5) * cell_m) * view["scale"]
        seen.setdefault(int(kind), set()).add(pixel(image, view["dpr"], x, y))
    assert set(seen) == {0, 1, 2}
    assert all(len(colours) == 1 for colours in seen.values())  # one colour per kind
    assert len({next(iter(c)) for c in seen.values()}) == 3  # and three different ones
    left = view["ox"] - 6  # left of the floor: page background
    assert pixel(image, view["dpr"], left, view["oy"] + 20) == (255, 255, 255)


@browser
def test_the_slider_changes_the_frame_and_the_picture(page):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    page.execute_script("window.whsumoViewer.seek(0);")
    before = screenshot(page)
    slider = page.find_element(By.ID, "slider")
    width = slider.size["width"]
    ActionChains(page).move_to_element_with_offset(slider, int(width * 0.25), 0).click().perform()
    frame = page.execute_script("return window.whsumoViewer.frame();")
    assert frame["frame"] == pytest.approx(0.75 * STEPS, abs=0.06 * STEPS)
    assert int(slider.get_attribute("value")) == frame["frame"]
    label = page.find_element(By.ID, "steplabel").text
    minutes, seconds = divmod(frame["step"], 60)  # the synthetic run's control step is 1 s
    assert label == f"step {frame['step']} ({minutes}:{seconds:02d})"
    page.execute_script("return new Promise(r => requestAnimationFrame(() => r()));")
    assert np.any(screenshot(page) != before)


@browser
def test_play_advances_and_pause_stops(page):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    start = page.execute_script("return window.whsumoViewer.seek(10);")["frame"]
    page.find_element(By.ID, "play").click()
    WebDriverWait(page, 30).until(
        lambda s: s.execute_script("return window.whsumoViewer.frame().frame;") > start + 2
    )
    page.find_element(By.ID, "play").click()
    paused = page.execute_script("return window.whsumoViewer.frame();")
    assert not paused["playing"]
    page.execute_script("return new Promise(r => setTimeout(r, 300));")
    assert page.execute_script("return window.whsumoViewer.frame();")["frame"] == paused["frame"]


@browser
def test_counters_show_the_files_counters(page, run):
    from selenium.webdriver.common.by import By

    data = run[2]
    frame = page.execute_script("return window.whsumoViewer.seek(90);")["frame"]
    for name in COUNTERS:
        assert page.find_element(By.ID, f"c-{name}").text == str(int(data[name][frame]))


@browser
def test_clicking_a_robot_shows_its_id_state_task_and_stations(page, run):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    data = run[2]
    frame = None
    for step in range(40, STEPS):
        carriers = [
            r
            for r in range(ROBOTS)
            if data["task"][step, r] >= 0 and isolated(data, step, r, 2 * float(data["cell_m"]))
        ]
        if carriers:
            frame, robot = step, carriers[0]
            break
    assert frame is not None
    page.execute_script(f"window.whsumoViewer.seek({frame});")
    where = page.execute_script(f"return window.whsumoViewer.robotPixel({robot});")
    body = page.find_element(By.TAG_NAME, "body")
    ActionChains(page).move_to_element_with_offset(
        body, int(where["x"] - body.size["width"] / 2), int(where["y"] - body.size["height"] / 2)
    ).click().perform()
    assert page.execute_script("return window.whsumoViewer.selected();") == robot
    text = {
        n: page.find_element(By.ID, f"r-{n}").text
        for n in ("robot", "state", "task", "pickup", "working")
    }
    task = int(data["task"][frame, robot])
    names = data["station_name"]
    assert text["robot"] == str(robot)
    assert text["state"] == str(data["state_names"][data["state"][frame, robot]])
    assert text["task"] == str(task)
    assert text["pickup"] == names[data["task_pickup"][task]]
    assert text["working"] == names[data["task_working"][task]]
    # The pickup station is ringed in the task-station edge colour on the picture.
    view = page.execute_script("return window.whsumoViewer.transform();")
    image = screenshot(page)
    cell = data["station_cell"][data["task_pickup"][task]]
    cx, cy = (data["cell_xy"][cell] + 0.5) * float(data["cell_m"])
    radius = max(7, float(data["cell_m"]) * view["scale"] * 0.9)
    x = view["ox"] + cx * view["scale"]
    y = view["oy"] + (view["floorH"] - cy) * view["scale"] - radius
    ring = hex_rgb("#d08a2c")
    near = [pixel(image, view["dpr"], x, y + d) for d in (-1, 0, 1)]
    assert any(close_to(p, ring, 30) for p in near), near
    page.execute_script("window.whsumoViewer.select(-1);")


@browser
def test_heat_overlay_tints_a_hot_sector(page, run):
    data = run[2]
    frame = int(np.argmax(data["sector_heat"].max(axis=1)))
    sector = int(np.argmax(data["sector_heat"][frame]))
    page.execute_script(f"window.whsumoViewer.seekFrame({frame});")
    view = page.execute_script("return window.whsumoViewer.transform();")
    cell_m = float(data["cell_m"])
    taken = cells_taken(data, frame, cell_m)
    cells = [
        c
        for c in np.flatnonzero(data["cell_sector"] == sector)
        if tuple(data["cell_xy"][c]) not in taken and data["cell_kind"][c] == 0
    ]
    cx, cy = (data["cell_xy"][cells[0]] + 0.5) * cell_m
    x = view["ox"] + cx * view["scale"]
    y = view["oy"] + (view["floorH"] - cy) * view["scale"]
    plain = pixel(screenshot(page), view["dpr"], x, y)
    page.find_element("id", "heat").click()
    page.execute_script("return new Promise(r => requestAnimationFrame(() => r()));")
    tinted = pixel(screenshot(page), view["dpr"], x, y)
    page.find_element("id", "heat").click()
    assert plain[0] == plain[1] == plain[2]  # a grey lane before
    assert tinted[0] > tinted[1] + 20 and tinted[0] > tinted[2] + 20  # red-tinted after


PAYLOAD = '<img src=x onerror="window.pwned=1">'


@contextmanager
def _fresh(path, tmp_path):
    """A new browser session on `path`, for tests that need the page as it opens."""
    if isinstance(found, str):
        pytest.skip(found)
    session = open_chromium(*found, profile=tmp_path / "profile")
    try:
        session.get(path.as_uri())
        wait_ready(session)
        yield session
    finally:
        session.quit()


@browser
def test_names_from_the_run_show_as_text_and_run_nothing(run, tmp_path):
    data = dict(run[2])
    data["station_name"] = np.array([f"{PAYLOAD}{i}" for i in range(len(data["station_name"]))])
    states = list(data["state_names"])
    data["state_names"] = np.array([states[0], f"<b>{PAYLOAD}</b>", *states[2:]])
    folder = tmp_path / "run"
    folder.mkdir()
    np.savez_compressed(folder / "trajectory.npz", **data)
    name = "{{JS}}" + PAYLOAD
    (folder / "summary.json").write_text(json.dumps({"config": {"name": name}}))
    page = write_viewer(folder)
    frame, robot = next(
        (k, r) for k in range(1, STEPS) for r in range(ROBOTS) if data["task"][k, r] >= 0
    )
    task = int(data["task"][frame, robot])
    with _fresh(page, tmp_path) as session:
        session.execute_script(f"window.whsumoViewer.seekFrame({frame});")
        session.execute_script(f"window.whsumoViewer.select({robot});")
        shown = session.execute_script(
            """return {
                images: document.querySelectorAll("img, b").length,
                pwned: window.pwned === undefined ? null : window.pwned,
                title: document.title, bar: document.getElementById("title").textContent,
                legend: document.getElementById("legend").textContent,
                pickup: document.getElementById("r-pickup").textContent,
                working: document.getElementById("r-working").textContent,
            };"""
        )
        session.execute_script("window.whsumoViewer.select(-1);")
        prompt = session.find_element("id", "robot").text
    assert shown["images"] == 0 and shown["pwned"] is None
    assert shown["title"] == shown["bar"] == f"whsumo run: {name}"
    assert f"<b>{PAYLOAD}</b>" in shown["legend"]
    assert shown["pickup"] == f"{PAYLOAD}{data['task_pickup'][task]}"
    assert prompt.startswith("Click a robot, or")


@browser
def test_the_page_opens_where_robots_move_not_on_the_parked_fleet(run, tmp_path):
    data = run[2]
    expected = start_frame(data)
    moved = (data["x_cm"][expected] != data["x_cm"][expected - 1]) | (
        data["y_cm"][expected] != data["y_cm"][expected - 1]
    )
    assert expected > 0 and moved.any()
    with _fresh(run[1], tmp_path) as session:
        opened = session.execute_script("return window.whsumoViewer.frame();")
        label = session.find_element("id", "steplabel").text
    assert opened["frame"] == expected and not opened["playing"]
    assert label.startswith(f"step {data['steps'][expected]} (")


def _luma(rgb) -> float:
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


def _parked(data, frame: int) -> list[int]:
    """Robots standing alone on a station bay at `frame`."""
    bays = {tuple(data["cell_xy"][c]) for c in data["station_cell"]}
    cell_cm = 100 * float(data["cell_m"])
    return [
        r
        for r in range(data["x_cm"].shape[1])
        if (int(data["x_cm"][frame, r] // cell_cm), int(data["y_cm"][frame, r] // cell_cm)) in bays
        and isolated(data, frame, r, 2 * float(data["cell_m"]))
    ]


@browser
@pytest.mark.sumo
def test_a_robot_on_a_station_is_outlined_so_it_never_melts_into_it(run_dir, tmp_path):
    """In a real run, between a parked robot's state colour and the station bay under it
    there is a dark outline (a blue robot on a blue robot station was lost at 5 x 4 px)."""
    data = load_trajectory(run_dir / "trajectory.npz")
    frame = max(range(len(data["steps"])), key=lambda k: len(_parked(data, k)))
    with _fresh(write_viewer(run_dir, tmp_path / "view.html"), tmp_path) as page:
        page.execute_script(f"window.whsumoViewer.seekFrame({frame});")
        _assert_outlined(page, data, frame)


def _assert_outlined(page, data, frame: int) -> None:
    view = page.execute_script("return window.whsumoViewer.transform();")
    image = screenshot(page)
    palette = [hex_rgb(c) for c in page.execute_script("return window.whsumoViewer.colours;")]
    codes = expected_codes(data, frame)
    reach = max(6, float(data["robot_m"][1]) * view["scale"]) / 2 + 4  # beyond the body
    checked = 0
    for robot in _parked(data, frame):
        if codes[robot] == len(STATE_NAMES) + 2:
            continue  # a black body needs no outline
        where = page.execute_script(f"return window.whsumoViewer.robotPixel({robot});")
        heading = int(data["heading"][frame, robot]) * 2 * np.pi / 256
        # walk from the centre across the robot's side, out beyond its body onto the bay
        normal = np.array([np.sin(heading), np.cos(heading)])
        line = [
            pixel(image, view["dpr"], where["x"] + d * normal[0], where["y"] + d * normal[1])
            for d in np.arange(0, reach, 0.5)
        ]
        assert close_to(line[0], palette[codes[robot]])
        body, outside = _luma(line[0]), _luma(line[-1])
        edge = min(_luma(p) for p in line)
        assert edge < 0.75 * body and edge < 0.5 * outside, (robot, line)
        checked += 1
    assert checked >= 2


@browser
def test_the_heat_overlay_has_a_colour_scale_that_matches_it(page, run):
    from selenium.webdriver.common.by import By

    data = run[2]
    frame = int(np.argmax(data["sector_heat"].max(axis=1)))
    heat = data["sector_heat"][frame]
    page.execute_script(f"window.whsumoViewer.seekFrame({frame});")
    assert not page.find_element(By.ID, "heatscale").is_displayed()
    page.execute_script("window.whsumoViewer.setHeat(true);")
    page.execute_script("return new Promise(r => requestAnimationFrame(() => r()));")
    scale = page.find_element(By.ID, "heatscale")
    assert scale.is_displayed()
    assert [page.find_element(By.ID, k).text for k in ("heat-lo", "heat-mid", "heat-hi")] == [
        "0",
        "0.5",
        "1 (full)",
    ]
    view = page.execute_script("return window.whsumoViewer.transform();")
    bar = page.execute_script(
        "const r = document.getElementById('heatbar').getBoundingClientRect();"
        "return [r.left, r.top, r.width, r.height];"
    )
    image = screenshot(page)
    cell_m = float(data["cell_m"])
    taken = cells_taken(data, frame, cell_m)
    compared = set()
    for cell in np.flatnonzero(data["cell_kind"] == 0):
        sector = data["cell_sector"][cell]
        if sector < 0 or tuple(data["cell_xy"][cell]) in taken or heat[sector] in compared:
            continue
        cx, cy = (data["cell_xy"][cell] + 0.2) * cell_m  # off the lane's direction arrow
        on_floor = pixel(
            image,
            view["dpr"],
            view["ox"] + cx * view["scale"],
            view["oy"] + (view["floorH"] - cy) * view["scale"],
        )
        x = bar[0] + 1 + (bar[2] - 3) * int(heat[sector]) / 255
        on_scale = pixel(image, view["dpr"], x, bar[1] + bar[3] / 2)
        assert close_to(on_floor, on_scale, 8), (heat[sector], on_floor, on_scale)
        compared.add(heat[sector])
    page.execute_script("window.whsumoViewer.setHeat(false);")
    assert len(compared) >= 3  # several heat values, light to dark


def test_view_says_a_page_cannot_be_written_not_that_the_run_cannot_be_read(run, tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "trajectory.npz").write_bytes((run[0] / "trajectory.npz").read_bytes())
    (folder / "view.html").mkdir()  # in the way of the page, as a read-only folder would be
    assert main(["view", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "view.html: cannot be written" in err[0], err
    assert "--out" in err[0] and "cannot be read" not in err[0]
    out = tmp_path / "elsewhere.html"
    assert main(["view", str(folder), "--out", str(out)]) == 0
    assert "whsumo-data" in out.read_text()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_view_in_a_read_only_folder_is_one_line(run, tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "trajectory.npz").write_bytes((run[0] / "trajectory.npz").read_bytes())
    folder.chmod(0o555)
    try:
        assert main(["view", str(folder)]) == 2
    finally:
        folder.chmod(0o755)
    assert "view.html: cannot be written" in capsys.readouterr().err


def test_view_refuses_a_trajectory_too_large_for_a_page_in_one_line(
    run, tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(viewer, "MAX_ROBOT_FRAMES", ROBOTS * STEPS)  # one frame too few
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "trajectory.npz").write_bytes((run[0] / "trajectory.npz").read_bytes())
    assert main(["view", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert f"x_cm: {ROBOTS} robots x {STEPS + 1} frames is more than a page plays" in err[0]
    assert not (folder / "view.html").exists()


def test_a_sweep_run_too_long_for_a_page_keeps_its_trajectory(tiny_file, monkeypatch):
    """The page limit refuses a page, never the run: the sweep keeps the run's results and
    trajectory.npz, and `whsumo view` on it later says why there is no page."""
    from whsumo.config import to_dict
    from whsumo.sweep.worker import execute_run

    monkeypatch.setattr(viewer, "MAX_ROBOT_FRAMES", 1)
    job = {
        "key": "k",
        "label": "A-f1-l0-t1-heat",
        "engine": "discrete",
        "config": to_dict(load_scenario(tiny_file)),
        "keep": ("trajectories",),
    }
    answer = execute_run(job)
    assert "error" not in answer, answer.get("error")
    assert "trajectory.npz" in answer["files"] and "view.html" not in answer["files"]


def cells_taken(data, frame: int, cell_m: float) -> set[tuple[int, int]]:
    """The grid cells (column, row) robots stand in at `frame` of a trajectory."""
    cells = zip(
        data["x_cm"][frame] // (100 * cell_m), data["y_cm"][frame] // (100 * cell_m), strict=True
    )
    return {(int(x), int(y)) for x, y in cells}
