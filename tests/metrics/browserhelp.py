"""Headless Chromium for the viewer tests, driven by selenium through Debian's chromedriver.

`find_chromium()` names the browser and driver or says why there is none; `open_chromium()`
starts one with the flags this closed network needs (no background connections, a fresh
profile) and browser console logging on, so a test can assert the page logged no error.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from whsumo.metrics.trajectory import STATE_NAMES

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
DRIVERS = ("chromedriver",)
WINDOW = (1280, 860)


def find_chromium() -> tuple[str, str] | str:
    """(browser, driver) paths, or the reason they cannot be used."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[test]')"
    browser = os.environ.get("WHSUMO_CHROMIUM") or next(
        (p for p in map(shutil.which, BROWSERS) if p), None
    )
    driver = os.environ.get("WHSUMO_CHROMEDRIVER") or next(
        (p for p in map(shutil.which, DRIVERS) if p), None
    )
    if browser is None or driver is None:
        return (
            "chromium and chromedriver not found (apt-get install chromium "
            "chromium-driver, as .ci/run does)"
        )
    return browser, driver


def open_chromium(browser: str, driver: str, profile: Path | None = None):
    """A selenium Chrome session on headless Chromium; the caller quits it."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = profile or Path(tempfile.mkdtemp(prefix="whsumo-chromium-"))
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        f"--user-data-dir={profile}",
    ):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    # An explicit driver path keeps selenium from looking one up on the network.
    return webdriver.Chrome(service=Service(executable_path=driver), options=options)


def wait_ready(session, timeout_s: float = 60.0) -> None:
    """Wait until the viewer decoded its data (or failed, which raises)."""
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(session, timeout_s, poll_frequency=0.05).until(
        lambda s: s.execute_script(
            "const v = window.whsumoViewer; return v && (v.ready || v.error !== null);"
        )
    )
    error = session.execute_script("return window.whsumoViewer.error;")
    if error:
        raise AssertionError(f"the viewer failed: {error}")


def screenshot(session) -> np.ndarray:
    """The page as an (H, W, 3) uint8 array of device pixels."""
    from PIL import Image

    image = Image.open(io.BytesIO(session.get_screenshot_as_png())).convert("RGB")
    return np.asarray(image)


def hex_rgb(colour: str) -> tuple[int, int, int]:
    colour = colour.lstrip("#")
    return tuple(int(colour[i : i + 2], 16) for i in (0, 2, 4))


def expected_codes(data, frame: int) -> np.ndarray:
    """The colour code of every robot: offline > delayed > held > life-cycle state."""
    flags, state = data["flags"][frame], data["state"][frame].astype(int)
    held = len(STATE_NAMES)  # the viewer's flag colours follow its state colours
    codes = [held + 2, held + 1, held]
    return np.select([flags & 4 != 0, flags & 2 != 0, flags & 1 != 0], codes, state)


def pixel(image: np.ndarray, dpr: float, x: float, y: float) -> tuple[int, int, int]:
    return tuple(int(v) for v in image[int(round(y * dpr - 0.5)), int(round(x * dpr - 0.5))])


def close_to(a, b, tol: int = 6) -> bool:
    return all(abs(int(p) - int(q)) <= tol for p, q in zip(a, b, strict=True))


def isolated(data, frame: int, robot: int, min_m: float) -> bool:
    xy = np.stack([data["x_cm"][frame], data["y_cm"][frame]], axis=1) * float(data["xy_unit_m"])
    d = np.hypot(*(xy - xy[robot]).T)
    d[robot] = np.inf
    return bool(d.min() >= min_m)
