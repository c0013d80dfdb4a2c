"""Benchmark of the trajectory file and the viewer on a synthetic run (default: 1008 robots,
3000 steps on the paper floor) or on a real run folder (`--run DIR`, e.g. of
`whsumo run paper --tasks 3000`): file sizes, write times, and in headless Chromium the page's
load time (navigation to data decoded and first frame drawn) and its frame rate while playing.

    python tools/bench_viewer.py [SCENARIO] [--robots N] [--steps T] [--jitter M] [--seconds S]
    python tools/bench_viewer.py --run RUN_DIR [--seconds S]

The frame rate counts requestAnimationFrame callbacks in the page while it plays at 20 steps/s
with the heat overlay on and a robot selected (its trail drawn): the browser calls back at most
at the display rate (60/s), fewer when a frame takes too long to draw. Needs selenium and
Debian's chromium and chromium-driver.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from whsumo.config import load_scenario, resolve_scenario
from whsumo.layout import build_layout
from whsumo.metrics.synthetic import synthetic_run
from whsumo.metrics.viewer import write_viewer

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--window-size=1280,860",
    "--force-device-scale-factor=1",
)

FPS_SCRIPT = """
const [seconds, done] = [arguments[0], arguments[arguments.length - 1]];
const v = window.whsumoViewer;
v.seek(0); v.setSpeed(20); v.setHeat(true); v.select(0); v.play();
const before = v.stats();
let count = 0, worst = 0, last = null;
const started = performance.now();
function tick(now) {
  if (last !== null) worst = Math.max(worst, now - last);
  last = now; count += 1;
  if (now - started < seconds * 1000) { requestAnimationFrame(tick); return; }
  v.pause();
  const after = v.stats();
  done({fps: count / ((now - started) / 1000), worst_ms: worst,
        draws: after.draws - before.draws, draw_ms: after.drawMs - before.drawMs,
        frame: v.frame().frame});
}
requestAnimationFrame(tick);
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenario",
        nargs="?",
        default="paper",
        help="scenario file or shipped name (default: paper)",
    )
    parser.add_argument("--robots", type=int, default=1008)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument(
        "--jitter",
        type=float,
        default=0.0,
        help="noise (m) on every position, as a co-simulated robot has",
    )
    parser.add_argument("--seconds", type=float, default=5.0, help="how long to play")
    parser.add_argument("--loads", type=int, default=3, help="page loads to time")
    parser.add_argument("--keep", type=Path, help="keep the run folder here")
    parser.add_argument(
        "--run",
        type=Path,
        help="a real run folder with trajectory.npz (its view.html is written anew)",
    )
    args = parser.parse_args(argv)
    if args.run is not None:
        return _real(args)
    scenario = load_scenario(resolve_scenario(args.scenario))
    layout = build_layout(scenario)
    started = time.perf_counter()
    recorder, tasks = synthetic_run(layout, args.robots, args.steps, seed=1, jitter_m=args.jitter)
    generated = time.perf_counter() - started
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp) / "run"
        folder.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        npz = recorder.save(folder / "trajectory.npz", tasks=tasks)
        saved = time.perf_counter() - started
        started = time.perf_counter()
        page = write_viewer(folder)
        written = time.perf_counter() - started
        print(
            f"{scenario.name}: {args.robots} robots x {args.steps} steps "
            f"(synthetic, jitter {args.jitter:g} m; generated in {generated:.1f} s)"
        )
        print(f"  trajectory.npz {npz.stat().st_size / 1e6:.2f} MB, saved in {saved:.2f} s")
        print(f"  view.html      {page.stat().st_size / 1e6:.2f} MB, written in {written:.2f} s")
        _browser_figures(page, Path(tmp) / "profile", args.loads, args.seconds)
    return 0


def _real(args) -> int:
    """The figures of a real run folder (a relative path too: the browser gets a file URI)."""
    run_dir = args.run.resolve()
    npz = run_dir / "trajectory.npz"
    if not npz.is_file():
        print(
            f"bench_viewer: error: {args.run}: no trajectory.npz (not a run folder?)",
            file=sys.stderr,
        )
        return 2
    started = time.perf_counter()
    page = write_viewer(run_dir)
    written = time.perf_counter() - started
    frames = np.load(npz)["x_cm"].shape
    print(f"{args.run}: {frames[1]} robots x {frames[0] - 1} steps (a real run)")
    print(f"  trajectory.npz {npz.stat().st_size / 1e6:.2f} MB")
    print(f"  view.html      {page.stat().st_size / 1e6:.2f} MB, written in {written:.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        _browser_figures(page, Path(tmp) / "profile", args.loads, args.seconds)
    return 0


def _browser_figures(page: Path, profile: Path, loads: int, seconds: float) -> None:
    """Load time and frame rate of `page` in headless Chromium, or a line saying why not."""
    browser = _browser(profile)
    if browser is None:
        print("  no chromium/chromedriver/selenium: browser figures skipped")
        return
    try:
        _measure(browser, page, loads, seconds)
    finally:
        browser.quit()


def _measure(browser, page: Path, loads: int, seconds: float) -> None:
    from selenium.webdriver.support.ui import WebDriverWait

    timings = []
    for _ in range(loads):
        browser.get("about:blank")
        started = time.perf_counter()
        browser.get(page.resolve().as_uri())
        WebDriverWait(browser, 120, poll_frequency=0.02).until(
            lambda s: s.execute_script(
                "const v = window.whsumoViewer; return v && (v.ready || v.error !== null);"
            )
        )
        wall = time.perf_counter() - started
        in_page = browser.execute_script("return window.whsumoViewer.loadMs;")
        error = browser.execute_script("return window.whsumoViewer.error;")
        if error:
            raise SystemExit(f"viewer failed: {error}")
        timings.append((wall, in_page / 1000))
    walls = ", ".join(f"{w:.2f}" for w, _ in timings)
    pages = ", ".join(f"{p:.2f}" for _, p in timings)
    print(
        f"  load (navigation -> decoded, first frame): page clock {pages} s; wall clock {walls} s"
    )
    browser.set_script_timeout(seconds + 30)
    result = browser.execute_async_script(FPS_SCRIPT, seconds)
    mean_draw = result["draw_ms"] / max(1, result["draws"])
    print(
        f"  playing (20 steps/s, heat on, robot selected): {result['fps']:.1f} frames/s, "
        f"slowest frame {result['worst_ms']:.0f} ms, draw {mean_draw:.2f} ms/frame "
        f"over {result['draws']} draws, reached frame {result['frame']}"
    )


def _browser(profile: Path):
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        return None
    binary, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if binary is None or driver is None:
        return None
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(executable_path=driver), options=options)


if __name__ == "__main__":
    sys.exit(main())
