"""view.html: a self-contained page whose blob decodes to the run's arrays, and, in real headless
Chromium, robots drawn in their state colour exactly where trajectory.npz puts them, a slider
and a play button that change the frame, a robot picker, a heat overlay and a clean console."""

from __future__ import annotations

import base64
import json
import re
import zlib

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

from whsumo.config import load_scenario
from whsumo.layout import build_layout
from whsumo.metrics.synthetic import synthetic_run
from whsumo.metrics.trajectory import COUNTERS, load_trajectory
from whsumo.metrics.viewer import pack, write_viewer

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
    assert label == f"step {frame['step']}"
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
    taken = {
        (int(x), int(y))
        for x, y in zip(
            data["x_cm"][frame] // (100 * cell_m),
            data["y_cm"][frame] // (100 * cell_m),
            strict=True,
        )
    }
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
