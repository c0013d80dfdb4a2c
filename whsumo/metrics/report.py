"""Reports of a sweep folder or a single run folder: report.md, report.html and PNG figures.

`write_report(directory)` looks at what the folder holds. A sweep (results.csv, from `whsumo
sweep`) gets, per experiment, every index against task frequency and against uncertainty level
(mean and a +/- one standard deviation band over trials: the paper's Fig. 5 and 6), the
heat-aware method beside the shortest-path baseline when the sweep has both, the floor with its
sectors coloured by mean and peak heat (Fig. 7 in spirit) and a safety table per run. A run
folder (summary.json, from `whsumo run`) gets its indices, its time series from steps.csv and its
heat map. Heat maps need the run's sector_heat.csv; without one the floor is drawn with its
stations only and the report says so. The HTML needs nothing but the PNGs beside it, which it
references by relative path, and links a run's view.html (the animated run) where one exists.
Every table header and figure title names the index as summary.json and results.csv do, with its
unit; ave_cal_time is shown in milliseconds, and a run's times in steps also in seconds.
"""

from __future__ import annotations

import csv
import html
import json
import math
import os
import re
import shutil
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from whsumo.atomic import remove_stale, sibling, write_atomic
from whsumo.config import parse_scenario
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.metrics import edgedata
from whsumo.metrics.runfiles import (
    INDEX_COLUMNS,
    RESULTS_FILE,
    SUMMARY_FILE,
    ResultRow,
    Summary,
    read_results,
    read_summary,
    sha256_file,
)

VARIANT_NAMES = {
    "heat": "heat-aware",
    "shortest": "shortest-path baseline",
    "pibt": "PIBT (joint planner)",  # `whsumo sweep --planners paper,pibt`
    "pibt-window": "PIBT, K steps ahead",
    "pibt-guided": "PIBT on a guidance",
}
AXIS_NAMES = {"frequency": "task frequency (tasks/step)", "level": "uncertainty level"}
COLOURS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#7f7f7f",
    "#bcbd22",
)
# Heat-aware lines in blues, baseline lines in reds: the variants differ by colour, not only by
# their dashes, and each extra value of the other parameter takes a darker shade.
VARIANT_COLOURS = {
    "heat": ("#1f77b4", "#17becf", "#0b3d91", "#6baed6"),
    "shortest": ("#d62728", "#ff7f0e", "#8c1010", "#fb6a4a"),
    "pibt": ("#2ca02c", "#98df8a", "#165016", "#74c476"),
    "pibt-window": ("#9467bd", "#c5b0d5", "#4b2c6f", "#9e9ac8"),
    "pibt-guided": ("#8c564b", "#c49c94", "#4a2a24", "#bc8a7e"),
}
# Shown values are the stored ones times SCALE (AveCalTime is stored in seconds).
SCALE = {"ave_cal_time": 1000.0, "warmup_cal_time": 1000.0}
UNITS = {
    "makespan": "steps",
    "ave_cal_time": "ms/step",
    "warmup_cal_time": "ms/step",
    "ave_delay": "delayed robots/step",
    "ave_lost": "disconnected robots/step",  # the paper's AveLost: robots without radio link
    "ave_task_waiting_time": "steps",
    "ave_task_finish_time": "steps",
    "max_max_heat": "robots/cell",
    "ave_max_heat": "robots/cell",
    "ave_ave_heat": "robots/cell",
    "throughput": "tasks/step",
    "frequency": "tasks/step",
    "level": "0-5",
    "n": "trials",
}
VIEW_FILE = "view.html"


@dataclass
class Report:
    """The files written: report.md, report.html, the figures, and notes for the reader."""

    markdown: Path
    html: Path
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class _Doc:
    """The report as a list of blocks, rendered to both Markdown and HTML."""

    def __init__(self, directory: Path, out: Path) -> None:
        self.directory = directory
        self.out = out  # where the figures are drawn first (see write_report)
        self.blocks: list[tuple] = []
        self.figures: list[Path] = []
        self.notes: list[str] = []

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("h", level, text))

    def para(self, text: str) -> None:
        self.blocks.append(("p", text))

    def note(self, text: str) -> None:
        self.notes.append(text)
        self.blocks.append(("p", f"Note: {text}"))

    def table(self, headers: list[str], rows: list[list[Any]]) -> None:
        self.blocks.append(
            (
                "table",
                headers,
                [[v if isinstance(v, Link) else _cell(v) for v in row] for row in rows],
            )
        )

    def figure(self, path: Path, caption: str) -> None:
        self.figures.append(path)
        self.blocks.append(("fig", path.name, caption))

    def markdown(self) -> str:
        out = []
        for block in self.blocks:
            if block[0] == "h":
                out.append(f"{'#' * block[1]} {block[2]}")
            elif block[0] == "p":
                out.append(block[1])
            elif block[0] == "table":
                headers, rows = block[1], block[2]
                out.append("| " + " | ".join(headers) + " |")
                out.append("|" + "|".join(" --- " for _ in headers) + "|")
                out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            else:
                out.append(f"![{block[2]}]({block[1]})\n\n*{block[2]}*")
            out.append("")
        return "\n".join(out)

    def html(self, title: str) -> str:
        body = []
        for block in self.blocks:
            if block[0] == "h":
                body.append(f"<h{block[1]}>{html.escape(block[2])}</h{block[1]}>")
            elif block[0] == "p":
                body.append(f"<p>{_inline_html(block[1])}</p>")
            elif block[0] == "table":
                head = "".join(f"<th>{_html_header(h)}</th>" for h in block[1])
                rows = "".join(
                    "<tr>" + "".join(f"<td>{_html_cell(c)}</td>" for c in row) + "</tr>"
                    for row in block[2]
                )
                # A wide table may use the whole window (see _CSS), not only the text column.
                body.append(
                    f'<div class="table"><table><thead><tr>{head}</tr></thead>'
                    f"<tbody>{rows}</tbody></table></div>"
                )
            else:
                src = html.escape(block[1], quote=True)
                body.append(
                    f'<figure><img src="{src}" alt="{html.escape(block[2])}">'
                    f"<figcaption>{html.escape(block[2])}</figcaption></figure>"
                )
        return (
            f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
            + "\n".join(body)
            + "\n</body>\n</html>\n"
        )


# Text stays in a readable column; a table may take the whole window width, so the sweep's
# 14 columns fit a 1280 px window without a scrollbar. Headers wrap only between words and
# after the underscores of index names (<wbr>), never inside a word; "mean ± sd" wraps before ±.
_CSS = (
    "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
    "color:#222}div.table{width:calc(100vw - 2em);max-width:max-content;margin:1em 0;"
    "position:relative;left:50%;transform:translateX(-50%);overflow-x:auto}"
    "table{border-collapse:collapse;font-size:12.5px}"
    "th,td{border:1px solid #ccc;padding:3px 6px;text-align:right}"
    "th{background:#f0f0f0;white-space:normal;overflow-wrap:normal;word-break:normal;"
    "hyphens:manual;vertical-align:bottom}td{white-space:normal}.w,td a{white-space:nowrap}"
    "td:first-child,th:first-child{text-align:left}img{max-width:100%}"
    "figure{margin:1.5em 0}figcaption{color:#555;font-size:13px}"
    "code{background:#f4f4f4;padding:1px 4px}"
)


def write_report(directory: str | Path) -> Report:
    """Write report.md and report.html (and fig_*.png) into a sweep or run folder.

    Everything is drawn in a hidden folder inside `directory` first and moved into place only
    when the whole report is there: a report that fails (a damaged file, a floor that cannot
    be rebuilt) leaves the folder as it was. Bad input is an `InputError`."""
    directory = Path(directory)
    if (directory / SUMMARY_FILE).is_file():
        build = _run_report
    elif (directory / RESULTS_FILE).is_file():
        build = _sweep_report
    else:
        raise InputError(
            str(directory),
            "",
            "neither a run folder (summary.json) nor a sweep folder (results.csv)",
        )
    stage = _stage_dir(directory)
    try:
        doc = _Doc(directory, stage)
        title = build(doc, directory)
        _write_text(stage / "report.md", doc.markdown())
        _write_text(stage / "report.html", doc.html(title))
        _publish(stage, directory)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    figures = [directory / path.name for path in doc.figures]
    return Report(directory / "report.md", directory / "report.html", figures, doc.notes)


def _stage_dir(directory: Path) -> Path:
    """A fresh hidden folder in `directory` to draw the report in (those of killed reports
    go first); `InputError` when the folder cannot be written."""
    target = directory / "report"
    remove_stale(directory, r"\.report\.(\d+)-[0-9a-f]+\.tmp")
    stage = sibling(target, "tmp")
    try:
        stage.mkdir()
        (stage / ".write-test").write_bytes(b"")
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        reason = exc.strerror or str(exc)
        raise InputError(str(directory), "", f"cannot write the report here: {reason}") from None
    (stage / ".write-test").unlink()
    return stage


def _publish(stage: Path, directory: Path) -> None:
    """Move the finished report's files from `stage` into `directory` (same file system:
    renames), after checking that each can go there; report.html last."""
    names = sorted(p.name for p in stage.iterdir())
    names.sort(key=lambda name: name == "report.html")
    for name in names:
        if (directory / name).is_dir():
            raise InputError(str(directory / name), "", "is a folder: cannot write the report")
    for name in names:
        try:
            os.replace(stage / name, directory / name)
        except OSError as exc:
            reason = exc.strerror or str(exc)
            raise InputError(str(directory / name), "", f"cannot write: {reason}") from None


# --- a sweep ------------------------------------------------------------------------------


def _sweep_report(doc: _Doc, directory: Path) -> str:
    from whsumo.metrics import plots

    rows = read_results(directory / RESULTS_FILE)
    # Indices of a run that did not finish its tasks (deadlock, max_steps, error) are not
    # comparable with finished ones: such runs appear in the safety table, not in the means.
    complete = [r for r in rows if r.outcome == "finished" and r.makespan is not None]
    spec = _read_json(directory / "sweep.json").get("spec", {})
    name = Path(str(spec.get("scenario", directory.name))).stem
    title = f"whsumo sweep: {name}"
    doc.heading(title, 1)
    failed = [r for r in rows if r not in complete]
    engines = sorted({r.engine for r in rows if r.engine})
    trials, run_count = _count(spec.get("trials"), "trial"), _count(len(rows), "run")
    doc.para(
        f"Scenario `{spec.get('scenario', '?')}`, engine {', '.join(engines) or '?'}, "
        f"root seed {spec.get('root_seed', '?')}, {trials} per point. {run_count}: "
        f"{len(complete)} finished every task, {len(failed)} did not "
        "(see the safety table). Means and bands are over the trials of a point that "
        "finished every task; bands are +/- one standard deviation."
    )
    views = [r for r in rows if (directory / "runs" / r.key / VIEW_FILE).is_file()]
    if views:
        doc.para(
            f"{_count(len(views), 'run')} can be watched: the run column of the safety "
            "table links each run's `view.html` (the robots animated on the floor)."
        )
    layout = _layout_of(directory / "runs" / complete[0].key) if complete else None
    step_s = (
        _control_step_s(read_summary(directory / "runs" / complete[0].key / SUMMARY_FILE))
        if complete
        else None
    )
    if step_s is not None:
        doc.para(f"Times are in control steps; one control step is {step_s:g} s of simulated time.")
    experiments = list(dict.fromkeys(r.experiment for r in rows))
    for experiment in experiments:
        runs = [r for r in complete if r.experiment == experiment]
        if not runs:
            doc.heading(f"Experiment {experiment}")
            doc.para("No complete run.")
            continue
        _experiment_section(doc, directory, experiment, runs, layout, plots)
    _safety_section(doc, directory, rows)
    if rows:
        doc.heading("Reproducing a run")
        doc.para(
            "Every row of `results.csv` has the run's seed and the `whsumo run` command "
            f"that reproduces it alone, e.g. `{rows[0].command}`."
        )
    return title


def _experiment_section(
    doc: _Doc, directory: Path, experiment: str, runs: list[ResultRow], layout, plots
) -> None:
    frequencies = sorted({r.frequency for r in runs})
    levels = sorted({r.level for r in runs})
    variants = [v for v in VARIANT_NAMES if any(r.variant == v for r in runs)]
    what = {
        "A": f"indices vs task frequency at uncertainty level {_join(levels)}",
        "B": f"indices vs uncertainty level at task frequency {_join(frequencies)}",
    }.get(experiment, "every task frequency x every uncertainty level")
    doc.heading(f"Experiment {experiment}: {what}")
    groups = _group(runs, ("variant", "frequency", "level"))
    for axis, other in (("frequency", "level"), ("level", "frequency")):
        xs = frequencies if axis == "frequency" else levels
        others = levels if axis == "frequency" else frequencies
        if len(xs) < 2:
            continue
        series: dict[str, list] = {index: [] for index in INDEX_COLUMNS}
        for i, value in enumerate(others):
            for variant in variants:
                candidates = [
                    (
                        x,
                        groups.get(
                            (variant, x, value) if axis == "frequency" else (variant, value, x)
                        ),
                    )
                    for x in xs
                ]
                points = [(x, g) for x, g in candidates if g]
                if not points:
                    continue
                shades = VARIANT_COLOURS.get(variant)
                colour = (
                    shades[i % len(shades)]
                    if shades and len(variants) > 1
                    else COLOURS[i % len(COLOURS)]
                )
                label = VARIANT_NAMES[variant] if len(variants) > 1 else ""
                if len(others) > 1:
                    label = f"{other} {value:g}" + (f", {label}" if label else "")
                for index in INDEX_COLUMNS:
                    mean, std = zip(
                        *(_mean_std([getattr(r, index) for r in g]) for _, g in points), strict=True
                    )
                    scale = SCALE.get(index, 1.0)
                    series[index].append(
                        plots.Series(
                            label or VARIANT_NAMES[variant],
                            np.array([x for x, _ in points]),
                            scale * np.array(mean),
                            scale * np.array(std),
                            colour,
                            dashed=variant == "shortest",
                        )
                    )
        path = plots.index_panels(
            doc.out / f"fig_{experiment}_vs_{axis}.png",
            INDEX_COLUMNS,
            series,
            AXIS_NAMES[axis],
            f"Experiment {experiment}: indices vs {AXIS_NAMES[axis]}",
            titles={index: _header(index) for index in INDEX_COLUMNS},
        )
        doc.figure(
            path,
            f"Experiment {experiment}: every index against {AXIS_NAMES[axis]}; "
            "mean over trials with a +/- one standard deviation band"
            + (
                "; heat-aware in blues, the shortest-path baseline in reds and dashed"
                if "shortest" in variants
                else ""
            )
            + ("; PIBT (the joint planner) in greens" if "pibt" in variants else "")
            + ("; PIBT K steps ahead in purples" if "pibt-window" in variants else "")
            + ("; PIBT on a guidance in browns" if "pibt-guided" in variants else "")
            + ".",
        )
    doc.para("Mean +/- standard deviation over trials (n = trials that finished every task):")
    headers = ["variant", *map(_header, ("frequency", "level", "n", *INDEX_COLUMNS))]
    table = []
    for (variant, frequency, level), g in groups.items():
        table.append(
            [VARIANT_NAMES.get(variant, variant), frequency, level, len(g)]
            + [_pm(*_mean_std([_shown(i, getattr(r, i)) for r in g])) for i in INDEX_COLUMNS]
        )
    doc.table(headers, table)
    if "heat" in variants and "shortest" in variants:
        _baseline_table(doc, experiment, groups)
    _heat_section(doc, directory, experiment, runs, variants, layout)


def _baseline_table(doc: _Doc, experiment: str, groups: dict) -> None:
    doc.heading(f"Experiment {experiment}: heat-aware vs shortest-path baseline", 3)
    doc.para(
        "Each cell: heat-aware mean / shortest-path mean (change of heat-aware relative "
        "to the baseline). The baseline routes on the shortest sector path (k_h = k_l = 0) "
        "with the same seeds."
    )
    table = []
    points = sorted({(f, lv) for (_, f, lv) in groups})
    for frequency, level in points:
        heat, short = (
            groups.get(("heat", frequency, level)),
            groups.get(("shortest", frequency, level)),
        )
        if not heat or not short:
            continue
        cells = []
        for index in INDEX_COLUMNS:
            h = _mean_std([_shown(index, getattr(r, index)) for r in heat])[0]
            s = _mean_std([_shown(index, getattr(r, index)) for r in short])[0]
            change = f" ({100 * (h - s) / s:+.0f}%)" if s else ""
            cells.append(f"{_num(h)} / {_num(s)}{change}")
        table.append([frequency, level, *cells])
    doc.table([_header(h) for h in ("frequency", "level", *INDEX_COLUMNS)], table)


def _heat_section(
    doc: _Doc,
    directory: Path,
    experiment: str,
    runs: list[ResultRow],
    variants: list[str],
    layout,
) -> None:
    from whsumo.metrics import plots

    if layout is None:
        return
    # The most loaded point shows the most: highest frequency, then highest level.
    frequency, level = max((r.frequency, r.level) for r in runs)
    panels = []
    missing = 0
    for variant in variants:
        chosen = [
            r for r in runs if (r.variant, r.frequency, r.level) == (variant, frequency, level)
        ]
        read = [_sector_heat(directory / "runs" / r.key) for r in chosen]
        missing += sum(h is None for h in read)
        heats = [h for h in read if h is not None]
        name = VARIANT_NAMES[variant]
        if heats:
            mean = np.mean([h[0] for h in heats], axis=0)
            peak = np.max([h[1] for h in heats], axis=0)
            panels += [
                (f"{name}: mean heat per sector", mean),
                (f"{name}: peak heat per sector", peak),
            ]
        else:
            panels.append((f"{name}: floor and stations (no sector heat)", None))
    where = f"task frequency {frequency:g}, uncertainty level {level}"
    path = plots.floor_heat(
        doc.out / f"fig_{experiment}_floor_heat.png",
        layout,
        panels,
        columns=2,
        title=f"Experiment {experiment}: {where}",
    )
    doc.figure(
        path,
        f"Experiment {experiment}, the floor to scale at {where}: sectors "
        "coloured by heat (mean over the run, then over trials; peak: the highest over "
        "the run and trials), stations marked by kind.",
    )
    if missing:
        doc.note(
            f"{missing} run(s) of experiment {experiment} have no sector_heat.csv; "
            "their floor is drawn without heat."
        )


def _safety_section(doc: _Doc, directory: Path, rows: list[ResultRow]) -> None:
    doc.heading("Safety per run")
    doc.para(
        "Collisions are the independent monitor's, in both worlds: in SUMO two robots "
        "closer than their length (sampled every SUMO step, on any lanes), on the "
        "lock-step floor vertex and swap conflicts of the moves executed. SUMO collisions, "
        "teleports and emergency brakes are SUMO's own counts; the discrete engine has "
        "none of them (n/a). A run is safe only with 0 collisions."
    )
    table = []
    for r in rows:
        view = Path("runs") / r.key / VIEW_FILE
        label = Link(str(r.label), view.as_posix()) if (directory / view).is_file() else r.label
        table.append(
            [
                label,
                r.outcome,
                _na(r.collisions),
                _na(r.sumo_collisions),
                _na(r.teleports),
                _na(r.emergency_brakes),
                _na(r.deadlocks),
                _na(r.conflicts),
                _na(r.planner_errors),
                _na(r.tasks_unfinished),
                r.error or "",
            ]
        )
    doc.table(
        [
            "run",
            "outcome",
            "collisions (count)",
            "SUMO collisions (count)",
            "teleports (count)",
            "emergency brakes (count)",
            "deadlocks (robots)",
            "conflicts (count)",
            "planner errors (count)",
            "tasks unfinished (tasks)",
            "error",
        ],
        table,
    )


# --- a single run -------------------------------------------------------------------------


# What a task and a goal are in each task model (the report says which one ran).
TASK_MODEL_WORDS = {
    "paper": "a task is a pickup and a delivery: two goals",
    "errands": "a task is its ordered errands, each a goal",
    "kiva": "every goal is a task of its own, drawn at random until the run's last step",
}


def _run_report(doc: _Doc, directory: Path) -> str:
    from whsumo.metrics import plots

    summary = read_summary(directory / SUMMARY_FILE)
    name = summary.name or directory.name
    title = f"whsumo run: {name} on {summary.engine}, seed {summary.seed}"
    doc.heading(title, 1)
    faults = summary.faults or f"f_m {summary.fm}, f_c {summary.fc}"
    doc.para(
        f"Outcome **{summary.outcome}**: {summary.tasks_finished} of "
        f"{summary.tasks_published} published tasks finished; "
        f"{summary.robots} robots, task frequency {summary.frequency}, "
        f"{faults}."
    )
    model = summary.task_model or "paper"
    if summary.goals is not None:
        per_hour = "n/a" if summary.goals_per_hour is None else f"{summary.goals_per_hour:.0f}"
        per_step = "n/a" if summary.goals_per_step is None else f"{summary.goals_per_step:.3f}"
        doc.para(
            f"Task model **{model}** ({TASK_MODEL_WORDS.get(model, model)}): "
            f"{summary.goals} goals reached, {per_step} goals per step, {per_hour} goals per "
            "hour of simulated time."
        )
    else:
        doc.para(f"Task model **{model}** ({TASK_MODEL_WORDS.get(model, model)}).")
    if (directory / VIEW_FILE).is_file():
        doc.para(f"Watch the run: [{VIEW_FILE}]({VIEW_FILE}) animates every robot on the floor.")
    doc.heading("Indices")
    step_s = _control_step_s(summary)
    doc.table(
        ["index", "value", "unit", "in seconds"],
        [
            [
                i,
                _shown(i, getattr(summary, i)),
                UNITS.get(i, ""),
                _seconds(i, getattr(summary, i), step_s),
            ]
            for i in (*INDEX_COLUMNS, "warmup_cal_time")
        ],
    )
    if summary.warmup_steps:
        doc.para(
            f"ave_cal_time is the mean over the steps after the first {summary.warmup_steps}; "
            f"warmup_cal_time is the mean of those first steps (steps 1 to "
            f"{summary.warmup_steps}: compilation and SUMO's first insertions)."
        )
    if step_s is not None:
        doc.para(f"One control step is {step_s:g} s of simulated time.")
    doc.heading("Safety")
    doc.para(
        "Collisions are the independent monitor's (in SUMO: two robots closer than their "
        "length, sampled every SUMO step; on the lock-step floor: vertex and swap conflicts "
        "of the moves executed); SUMO collisions are SUMO's own count."
    )
    if summary.controller == "sumo":
        doc.para(
            "Baseline run (`--controller sumo`): SUMO routed the robots and resolved their "
            "conflicts on its own, without whsumo's sectors, reservations or junction "
            "guard; its collisions and deadlocks are the baseline's result."
        )
    doc.table(
        [
            "collisions (count)",
            "SUMO collisions (count)",
            "teleports (count)",
            "emergency brakes (count)",
            "deadlocks (robots)",
            "conflicts (count)",
            "planner errors (count)",
            "onboard safety stops (count)",
            "tasks unfinished (tasks)",
        ],
        [
            [
                _na(summary.collisions),
                _na(summary.sumo_collisions),
                _na(summary.teleports),
                _na(summary.emergency_brakes),
                summary.deadlocks,
                summary.conflicts,
                _na(summary.planner_errors),
                _na(summary.safety_stops),
                summary.tasks_unfinished,
            ]
        ],
    )
    errors = summary.planner_error_detail
    if errors:
        doc.para(
            f"The world refused {summary.planner_errors} of the planner's commands as "
            "illegal on the floor (the robot stayed where it was), or the books its "
            "assignments (a task not waiting, given twice, a robot not free); the first:"
        )
        doc.table(
            ["step", "robot", "what", "cells", "with robot"],
            [[e["step"], e["robot"], e["what"], e["cells"], e.get("with", "")] for e in errors],
        )
    steps = _read_steps(directory / "steps.csv")
    doc.heading("Time series")
    if steps:
        path = plots.time_series(
            doc.out / "fig_time_series.png",
            steps["step"],
            steps,
            f"{name}: per control step",
            control_step_s=step_s,
        )
        window = plots.smoothing_window(len(steps["step"]))
        doc.figure(
            path,
            "Tasks waiting, in progress and finished; max and mean sector heat; "
            "robots delayed and disconnected (no radio link), per control step"
            + (
                f", as a moving mean over {window} steps over the faint raw counts"
                if window > 1
                else ""
            )
            + ".",
        )
    else:
        doc.note("steps.csv is missing or empty: no time series.")
    layout = _layout_of(directory, doc)
    heat = _sector_heat(directory)
    doc.heading("Heat map")
    if heat is None:
        panels: list[tuple[str, np.ndarray | None]] = [("floor and stations", None)]
        doc.note(
            "this run folder has no sector_heat.csv: the floor is drawn with its stations "
            "only, without heat."
        )
    else:
        panels = [("mean heat per sector", heat[0]), ("peak heat per sector", heat[1])]
    path = plots.floor_heat(
        doc.out / "fig_floor_heat.png",
        layout,
        panels,
        columns=2,
        title=f"{name}: the floor to scale",
    )
    doc.figure(
        path,
        "The floor to scale: sectors coloured by their mean and peak heat over the "
        "run (robots in the sector over its capacity), stations marked by kind.",
    )
    traffic = edgedata.floor_traffic(
        doc.out / "fig_floor_traffic.png", directory / "sumo", layout.floor_m, name
    )
    if traffic is not None:  # a run made with --sumo-output
        doc.figure(traffic, edgedata.CAPTION)
    return title


# --- helpers ------------------------------------------------------------------------------


def _layout_of(run_dir: Path, doc: _Doc | None = None):
    """The floor of a run, rebuilt from the effective config in its summary.json and, for a
    map floor, from the copy of the map the run folder keeps (checked against the digest the
    run recorded; the map's first place serves when the copy is gone and it is unchanged)."""
    path = run_dir / SUMMARY_FILE
    summary = read_summary(path)
    # The floor needs the layout section only: the task file may be elsewhere by now.
    config = {k: v for k, v in summary.config.items() if k != "tasks"}
    floor_map = summary.inputs.get("map")
    if floor_map is not None:
        config["layout"] = {**config.get("layout", {}), "map": str(_map_of(run_dir, floor_map))}
    elif config.get("layout", {}).get("generator") == "map" and doc is not None:
        doc.note(
            "this run folder keeps no copy of its map (an earlier whsumo made it): the floor is "
            "drawn from the map file as it is now."
        )
    return build_layout(parse_scenario(config, source=str(path)))


def _map_of(run_dir: Path, floor_map) -> Path:
    """The run's map file: the folder's copy, else the original, whichever has the run's
    digest; `InputError` when neither has."""
    for candidate in (run_dir / floor_map.copy, Path(floor_map.path)):
        if candidate.is_file() and sha256_file(candidate) == floor_map.sha256:
            return candidate.resolve()
    raise InputError(
        str(run_dir / floor_map.copy),
        "",
        f"is missing or changed, and so is {floor_map.path}: neither is the map this run "
        "read (its SHA-256 differs), so its floor cannot be drawn",
    )


def _sector_heat(run_dir: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(mean, peak) per sector from sector_heat.csv, or None when the run has none."""
    path = run_dir / "sector_heat.csv"
    if not path.is_file():
        return None
    table = _read_csv(path, ("sector", "mean_heat", "peak_heat"))
    order = np.argsort(table["sector"], kind="stable")
    return table["mean_heat"][order], table["peak_heat"][order]


def _read_steps(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        return {}
    return _read_csv(path, ("step",))


def _read_csv(path: Path, needed: tuple[str, ...]) -> dict[str, np.ndarray]:
    """A numeric CSV file as one array per column (empty cells NaN; no rows: {});
    `InputError` naming the file, the line and the reason when it is damaged."""
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None:
                raise InputError(str(path), "", "is empty (no header line)")
            rows = []
            for row in reader:
                if len(row) != len(header):
                    raise InputError(
                        str(path),
                        f"line {reader.line_num}",
                        f"has {len(row)} cells, the header {len(header)}",
                    )
                rows.append([float(c) if c != "" else math.nan for c in row])
    except ValueError as exc:
        raise InputError(str(path), f"line {reader.line_num}", f"not a number: {exc}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(str(path), "", f"cannot be read: {exc}") from None
    missing = [c for c in needed if c not in header]
    if missing:
        raise InputError(str(path), "line 1", f"has no {missing[0]} column")
    if not rows:
        return {}
    columns = np.array(rows, dtype=float).T
    return dict(zip(header, columns, strict=True))


def _group(rows: list[ResultRow], keys: tuple[str, ...]) -> dict[tuple, list[ResultRow]]:
    groups: dict[tuple, list[ResultRow]] = defaultdict(list)
    order = {v: i for i, v in enumerate(VARIANT_NAMES)}
    for row in sorted(rows, key=lambda r: (order.get(r.variant, 9), r.frequency, r.level, r.trial)):
        groups[tuple(getattr(row, k) for k in keys)].append(row)
    return dict(groups)


def _mean_std(values: list[Any]) -> tuple[float, float]:
    data = np.array([v for v in values if v is not None], dtype=float)
    if not len(data):
        return math.nan, math.nan
    return float(data.mean()), float(data.std(ddof=1)) if len(data) > 1 else 0.0


@dataclass(frozen=True)
class Link:
    """A table cell that links a file beside the report (a relative path)."""

    text: str
    href: str


def _md_cell(cell: str | Link) -> str:
    if isinstance(cell, Link):
        text = cell.text.replace("|", "\\|")
        return f"[{text}]({cell.href})"
    return cell.replace("|", "\\|")


def _html_cell(cell: str | Link) -> str:
    if isinstance(cell, Link):
        return f'<a href="{html.escape(cell.href, quote=True)}">{html.escape(cell.text)}</a>'
    # A cell breaks only between its words (and before " ± sd"), never inside a number.
    words = html.escape(cell).replace(" ± ", " ±\u00a0").split(" ")
    return " ".join(f'<span class="w">{w}</span>' if "-" in w else w for w in words)


def _html_header(text: str) -> str:
    """A header that may wrap after an underscore or a slash, besides between words."""
    return html.escape(text).replace("_", "_<wbr>").replace("/", "/<wbr>")


def _header(name: str) -> str:
    """A column name with its unit, e.g. "ave_cal_time (ms/step)"."""
    unit = UNITS.get(name)
    return f"{name} ({unit})" if unit else name


def _shown(index: str, value: Any) -> Any:
    """A stored index value in the unit the report shows (None stays None)."""
    if value is None or index not in SCALE:
        return value
    return float(value) * SCALE[index]


def _control_step_s(summary: Summary) -> float | None:
    """Seconds per control step from a run's effective config, None when it does not say."""
    value = summary.config.get("sim", {}).get("control_step_s")
    return float(value) if isinstance(value, int | float) and value > 0 else None


def _seconds(index: str, value: Any, step_s: float | None) -> str:
    """A time in steps as seconds ("" for what is not a time in steps)."""
    if UNITS.get(index) != "steps" or step_s is None or value is None:
        return ""
    return f"{_num(float(value) * step_s)} s"


def _count(n: Any, noun: str) -> str:
    """ "1 trial", "3 trials", "? trials" when unknown."""
    if n is None or n == "?":
        return f"? {noun}s"
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _pm(mean: float, std: float) -> str:
    return f"{_num(mean)} ± {_num(std, 2)}"


def _num(value: float, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}g}"


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return _num(value)
    return str(value)


def _na(value: Any) -> str:
    return "n/a" if value is None or value == "" else str(value)


def _join(values: list) -> str:
    return ", ".join(f"{v:g}" for v in values)


def _inline_html(text: str) -> str:
    """`code`, **bold** and [links](relative/path) in a paragraph, everything else escaped."""
    out = []
    for i, part in enumerate(text.split("`")):
        if i % 2:
            out.append(f"<code>{html.escape(part)}</code>")
        else:
            bits = html.escape(part).split("**")
            joined = "".join(f"<b>{b}</b>" if j % 2 else b for j, b in enumerate(bits))
            out.append(_LINK.sub(r'<a href="\2">\1</a>', joined))
    return "".join(out)


_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s\"]+)\)")


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _write_text(path: Path, text: str) -> Path:
    return write_atomic(path, text)
