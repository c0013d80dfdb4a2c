"""`whsumo report`: a sweep's and a single run's report.md, report.html and PNG figures."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest
from browserhelp import find_chromium, open_chromium

from whsumo.cli import main
from whsumo.config import load_scenario
from whsumo.layout import build_layout
from whsumo.metrics import plots
from whsumo.metrics.report import write_report
from whsumo.metrics.runfiles import read_results

found = find_chromium()

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _images(page: str) -> list[str]:
    return re.findall(r'<img src="([^"]+)"', page)


def _assert_figures(directory, report) -> list[str]:
    page = report.html.read_text()
    images = _images(page)
    assert images and sorted(images) == sorted(p.name for p in report.figures)
    for name in images:
        assert "/" not in name  # relative, beside report.html
        assert (directory / name).read_bytes()[:8] == PNG_SIGNATURE
        assert f"]({name})" in report.markdown.read_text()
    assert "<script" not in page and "http" not in page  # nothing to fetch but the PNGs
    return images


@pytest.mark.slow
def test_sweep_report_has_index_plots_baseline_heat_maps_and_safety(sweep_dir, capsys):
    assert main(["report", str(sweep_dir)]) == 0
    assert "report.html" in capsys.readouterr().out
    report = write_report(sweep_dir)
    images = _assert_figures(sweep_dir, report)
    assert set(images) == {
        "fig_A_vs_frequency.png",
        "fig_A_floor_heat.png",
        "fig_B_vs_level.png",
        "fig_B_floor_heat.png",
    }
    text = report.markdown.read_text()
    assert "heat-aware vs shortest-path baseline" in text
    assert "one control step is 1 s of simulated time" in text
    assert text.count("Experiment A") >= 2 and "Safety per run" in text
    safety = text[text.index("## Safety per run") :]
    rows = [
        line for line in safety.splitlines() if line.startswith("| A-") or line.startswith("| B-")
    ]
    assert len(rows) == 16  # 2 points x 2 trials x 2 variants x 2 experiments
    # discrete: the monitor's 0 collisions, no SUMO counts, 0 deadlocks, conflicts, errors
    assert all("| finished | 0 | n/a | n/a | n/a | 0 | 0 | 0 |" in row for row in rows)
    assert not report.notes  # every run has its sector_heat.csv


@pytest.mark.slow
def test_sweep_report_names_failed_runs(sweep_dir, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(sweep_dir, copy)
    lines = (copy / "results.csv").read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[1].split(",")
    cells[header.index("outcome")] = "error"
    cells[header.index("makespan")] = ""
    cells[header.index("error")] = "RuntimeError: boom"
    # a run that deadlocked is complete on disk but its indices are not comparable
    stuck = lines[2].split(",")
    stuck[header.index("outcome")] = "deadlock"
    (copy / "results.csv").write_text(
        "\n".join([lines[0], ",".join(cells), ",".join(stuck), *lines[3:]]) + "\n"
    )
    report = write_report(copy)
    text = report.markdown.read_text()
    assert "14 finished every task, 2 did not" in text and "RuntimeError: boom" in text
    assert "| deadlock |" in text  # still listed in the safety table


@pytest.mark.sumo
def test_single_run_report_has_time_series_and_heat_map(run_dir):
    assert main(["report", str(run_dir)]) == 0
    report = write_report(run_dir)
    images = _assert_figures(run_dir, report)
    assert set(images) == {"fig_time_series.png", "fig_floor_heat.png"}
    text = report.markdown.read_text()
    # a SUMO run (the default engine): collisions, teleports, emergency brakes, deadlocks
    assert "makespan" in text and "| 0 | 0 | 0 | 0 |" in text
    assert not report.notes


@pytest.mark.sumo
def test_run_without_sector_heat_draws_the_floor_and_says_so(run_dir, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "sector_heat.csv").unlink()
    report = write_report(copy)
    assert any("sector_heat.csv" in note for note in report.notes)
    assert "no sector_heat.csv" in report.html.read_text()
    assert (copy / "fig_floor_heat.png").read_bytes()[:8] == PNG_SIGNATURE


def test_report_of_a_folder_that_is_neither_exits_2(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "summary.json" in err[0]


def test_floor_heat_takes_per_sector_arrays(tiny_file, tmp_path):
    layout = build_layout(load_scenario(tiny_file))
    n = len(layout.sectors)
    mean = np.linspace(0.0, 0.5, n)
    path = plots.floor_heat(
        tmp_path / "floor.png",
        layout,
        [("mean", mean), ("peak", 2 * mean), ("stations only", None)],
    )
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


# --- polish: colours, units, milliseconds, plurals, wide tables, links to view.html -------


def _table_after(text: str, marker: str) -> list[list[str]]:
    """The first Markdown table after `marker`, as rows of cells (header first)."""
    lines = text[text.index(marker) :].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split(" | ")])
    return [rows[0], *rows[2:]]


@pytest.mark.slow
def test_baseline_lines_differ_in_colour_not_only_in_dashes(sweep_dir, monkeypatch, tmp_path):
    captured = []
    real = plots.index_panels

    def spy(path, indices, series, x_label, title, **kwargs):
        captured.append(series)
        return real(path, indices, series, x_label, title, **kwargs)

    monkeypatch.setattr(plots, "index_panels", spy)
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    write_report(copy)
    assert captured
    for series in captured:
        lines = series["makespan"]
        heat = {line.colour for line in lines if not line.dashed}
        base = {line.colour for line in lines if line.dashed}
        assert heat and base and not heat & base


@pytest.mark.slow
def test_cal_time_is_in_milliseconds_and_every_index_header_has_its_unit(sweep_dir, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    text = write_report(copy).markdown.read_text()
    table = _table_after(text, "Mean +/- standard deviation over trials")
    header = table[0]
    assert header[:4] == ["variant", "frequency (tasks/step)", "level (0-5)", "n (trials)"]
    assert "ave_cal_time (ms/step)" in header and "makespan (steps)" in header
    assert all("(" in h for h in header[1:])  # every number column names its unit
    column = header.index("ave_cal_time (ms/step)")
    rows = [r for r in table[1:] if r[0] == "heat-aware"]
    results = [
        r
        for r in read_results(copy / "results.csv")
        if r.experiment == "A"
        and r.variant == "heat"
        and r.frequency == float(rows[0][1])
        and r.level == int(rows[0][2])
    ]
    mean_ms = 1000 * np.mean([r.ave_cal_time for r in results])
    shown = float(rows[0][column].split(" ± ")[0])
    assert shown == pytest.approx(mean_ms, rel=1e-3)
    safety = _table_after(text, "## Safety per run")[0]
    assert "collisions (count)" in safety and "deadlocks (robots)" in safety


@pytest.mark.slow
def test_one_trial_is_singular(sweep_dir, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    meta = json.loads((copy / "sweep.json").read_text())
    meta["spec"]["trials"] = 1
    (copy / "sweep.json").write_text(json.dumps(meta))
    text = write_report(copy).markdown.read_text()
    assert "1 trial per point" in text and "1 trials" not in text
    assert "2 trials" not in text


@pytest.mark.slow
def test_wide_tables_have_their_own_box(sweep_dir, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    page = write_report(copy).html.read_text()
    assert page.count("<table>") == page.count('<div class="table"><table>') > 0
    assert "overflow-wrap:anywhere" not in page  # headers never break inside a word
    assert "ave_<wbr>task_<wbr>waiting_<wbr>time" in page  # but after an underscore


@pytest.mark.slow
def test_sweep_report_links_the_runs_that_have_a_view(sweep_dir, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    rows = read_results(copy / "results.csv")
    watched, unwatched = rows[0], rows[1]
    (copy / "runs" / watched.key / "view.html").write_text("<!DOCTYPE html>")
    report = write_report(copy)
    text, page = report.markdown.read_text(), report.html.read_text()
    href = f"runs/{watched.key}/view.html"
    assert f"| [{watched.label}]({href}) |" in text
    assert f'<a href="{href}">{watched.label}</a>' in page
    assert f"runs/{unwatched.key}/view.html" not in text  # no view, no link
    assert "1 run can be watched" in text
    assert "<script" not in page and "http" not in page


@pytest.mark.sumo
@pytest.mark.slow
def test_run_report_links_its_view_and_gives_index_units(run_dir, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "view.html").write_text("<!DOCTYPE html>")
    report = write_report(copy)
    assert '<a href="view.html">view.html</a>' in report.html.read_text()
    text = report.markdown.read_text()
    indices = _table_after(text, "## Indices")
    assert indices[0] == ["index", "value", "unit", "in seconds"]
    cal = next(r for r in indices if r[0] == "ave_cal_time")
    summary = json.loads((copy / "summary.json").read_text())
    assert cal[2] == "ms/step" and cal[3] == ""
    assert float(cal[1]) == pytest.approx(1000 * summary["ave_cal_time"], rel=1e-3)
    # times in steps are also given in seconds, at the run's control step
    step_s = summary["config"]["sim"]["control_step_s"]
    finish = next(r for r in indices if r[0] == "ave_task_finish_time")
    assert finish[2] == "steps"
    assert float(finish[3].removesuffix(" s")) == pytest.approx(float(finish[1]) * step_s, rel=1e-3)
    lost = next(r for r in indices if r[0] == "ave_lost")
    assert lost[2] == "disconnected robots/step"
    assert f"One control step is {step_s:g} s" in text


BROKEN_WORDS = """
const broken = [];
for (const cell of document.querySelectorAll("th, td")) {
  const walker = document.createTreeWalker(cell, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    for (const m of node.data.matchAll(/\\S+/g)) {
      const range = document.createRange();
      range.setStart(node, m.index);
      range.setEnd(node, m.index + m[0].length);
      const lines = new Set([...range.getClientRects()].map((r) => Math.round(r.top)));
      if (lines.size > 1) broken.push(m[0]);
    }
  }
}
return broken;
"""


@pytest.mark.browser
def test_the_sweep_tables_fit_the_window_and_no_word_breaks(sweep_dir, tmp_path):
    """In real Chromium at 1280 px: no table scrolls sideways and no header or value is
    split inside a word (headers wrap between words and after underscores)."""
    if isinstance(found, str):
        pytest.skip(found)
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    page = write_report(copy).html
    session = open_chromium(*found, profile=tmp_path / "profile")
    try:
        session.get(page.as_uri())
        boxes = session.execute_script(
            "return [...document.querySelectorAll('div.table')]"
            ".map((d) => [d.scrollWidth, d.clientWidth, d.querySelectorAll('th').length]);"
        )
        page_width = session.execute_script(
            "return [document.documentElement.scrollWidth, window.innerWidth];"
        )
        broken = session.execute_script(BROKEN_WORDS)
        headers = session.execute_script(
            "return [...document.querySelectorAll('th')].map((th) => th.textContent);"
        )
    finally:
        session.quit()
    assert max(columns for _, _, columns in boxes) >= 14  # the widest table is there
    assert all(scroll <= client + 1 for scroll, client, _ in boxes), boxes
    assert page_width[0] <= page_width[1]
    assert broken == []
    assert "ave_lost (disconnected robots/step)" in headers


def test_fault_counts_are_drawn_as_a_moving_mean(tmp_path):
    noisy = np.tile([0.0, 4.0], 300)  # a count that jumps every step
    window = plots.smoothing_window(len(noisy))
    assert window == 20
    smooth = plots.moving_mean(noisy, window)
    assert smooth.shape == noisy.shape
    assert np.allclose(smooth[window:-window], 2.0)  # the trend, not the noise
    assert np.allclose(plots.moving_mean(np.full(50, 3.0), 7), 3.0)  # ends are not pulled down
    path = plots.time_series(
        tmp_path / "t.png",
        np.arange(len(noisy)),
        {"delayed": noisy, "lost": noisy[::-1]},
        "t",
        control_step_s=0.5,
    )
    assert path.read_bytes()[:8] == PNG_SIGNATURE
