"""What a run, a sweep or a replay shows while it works, on stderr (stdout carries only results).

On a terminal, a rich progress bar: a run's over finished tasks, saying what it is doing before
the first step (building the floor, exporting to SUMO, starting SUMO, the first step); a sweep's
over runs. Elsewhere (a pipe, a log file, CI) a plain line now and then: a run prints each stage
of its set-up once done, then a line every N control steps, N chosen after the first 10 s of
stepping so a line comes about every 20 s (`--progress-every N` fixes it), and the final counts;
a sweep prints a line per finished run. A headless replay shows a bar over its steps on a
terminal, nothing elsewhere. A reader that leaves (a closed pipe) ends the lines,
never the run.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import IO, Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

LINE_SECONDS = 20.0  # about how often a plain progress line comes
MEASURE_SECONDS = 10.0  # stepping this long before the line interval is chosen


class NoProgress:
    """Shows nothing (--quiet)."""

    def stage(self, text: str) -> None:
        """What the run is doing now."""

    def step(self, step: int, counts: dict[str, Any]) -> None:
        """After a control step: its counts (finished, total, waiting, lost, safety)."""

    def run_done(self, done: int, total: int, label: str) -> None:
        """A sweep's run `label` ended: `done` of `total`."""

    def close(self) -> None:
        """The work ended: the last counts stay visible."""


def run_progress(
    name: str,
    quiet: bool = False,
    every: int | None = None,
    console: Console | None = None,
    stream: IO[str] | None = None,
):
    """The display of one run: nothing (`quiet`), a rich bar on a terminal (or `console`), plain
    lines elsewhere (every `every` steps, or about every 20 s)."""
    if quiet:
        return NoProgress()
    stream = sys.stderr if stream is None else stream
    if console is None and _is_terminal(stream) and every is None:
        console = Console(file=stream)
    if console is not None:
        return RunBar(name, console)
    return RunLines(name, stream, every)


def sweep_progress(quiet: bool = False, stream: IO[str] | None = None):
    """The display of a sweep: nothing, a rich bar over runs on a terminal, else a line a run."""
    if quiet:
        return NoProgress()
    stream = sys.stderr if stream is None else stream
    if _is_terminal(stream):
        return SweepBar(Console(file=stream))
    return SweepLines(stream)


def replay_bar(quiet: bool, console: Console | None = None):
    """(update, close): a progress bar over the replay's steps on a terminal (or `console`),
    nothing elsewhere."""
    if quiet or (console is None and not _is_terminal(sys.stderr)):
        return None, lambda: None
    bar = Progress(
        TextColumn("[bold]replay"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("steps"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )
    bar.start()
    task = bar.add_task("replay", total=None)

    def update(step: int, steps: int) -> None:
        bar.update(task, completed=step, total=steps)

    return update, bar.stop


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _counts_text(step: int, counts: dict[str, Any]) -> str:
    safety = f", {counts['collisions']} collisions" if "collisions" in counts else ""
    if "emergency_brakes" in counts:  # SUMO's
        safety += f", {counts['emergency_brakes']} e-brakes"
    done = (
        f"{counts['finished']} goals reached"  # kiva: a goal stream without end
        if counts["total"] is None
        else f"{counts['finished']}/{counts['total']} tasks finished"
    )
    waiting, lost = counts["waiting"], counts["lost"]
    return f"step {step}: {done}, {waiting} waiting, {lost} disconnected{safety}"


class RunBar(NoProgress):
    """A rich bar over finished tasks, with what the run is doing before its first step."""

    def __init__(self, name: str, console: Console) -> None:
        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn(
                "{task.fields[doing]}step {task.fields[step]} waiting {task.fields[waiting]} "
                "disconnected {task.fields[lost]}{task.fields[safety]}"
            ),
            TimeElapsedColumn(),
            console=console,
            transient=True,
        )
        self.task = self.bar.add_task(
            name, total=None, step=0, waiting=0, lost=0, safety="", doing="starting... "
        )
        self.bar.start()
        self.last: dict[str, Any] = {}

    def stage(self, text: str) -> None:
        self.bar.update(self.task, doing=f"{text}... ")

    def _show(self, step: int, counts: dict[str, Any]) -> None:
        safety = f" collisions {counts['collisions']}" if "collisions" in counts else ""
        if "emergency_brakes" in counts:  # SUMO's
            safety += f" e-brakes {counts['emergency_brakes']}"
        self.bar.update(
            self.task,
            completed=counts["finished"],
            total=counts["total"],
            step=step,
            waiting=counts["waiting"],
            lost=counts["lost"],
            safety=safety,
            doing="",
        )

    def step(self, step: int, counts: dict[str, Any]) -> None:
        first = not self.last
        self.last = {"step": step, "counts": counts}
        if first or step % 5 == 0 or counts["finished"] == counts["total"]:
            self._show(step, counts)

    def close(self) -> None:
        if self.last:  # the final counts, not those of the last multiple of 5 steps
            self._show(self.last["step"], self.last["counts"])
            self.bar.refresh()
        self.bar.stop()


class _Lines(NoProgress):
    """Plain lines on a stream that may go away (a closed pipe ends the lines, not the work)."""

    def __init__(self, stream: IO[str], clock: Callable[[], float] = time.monotonic) -> None:
        self.stream: IO[str] | None = stream
        self.clock = clock
        self.started = clock()

    def say(self, text: str) -> None:
        if self.stream is None:
            return
        try:
            print(f"{text} ({self.clock() - self.started:.1f} s)", file=self.stream, flush=True)
        except (OSError, ValueError):
            self.stream = None


class RunLines(_Lines):
    """A run's progress as a line every `every` steps (when None: chosen after ~10 s of
    stepping, so a line comes about every 20 s; the first step is always told)."""

    def __init__(
        self,
        name: str,
        stream: IO[str],
        every: int | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(stream, clock)
        self.name = name
        self.every = every
        self.stepping_since: float | None = None
        self.first_step = 0
        self.doing: str | None = None
        self.last: tuple[int, dict[str, Any]] | None = None
        self.told = -1

    def stage(self, text: str) -> None:
        # Told when done: a stage that fails leaves the error as the only line (bad input).
        self._stage_done()
        self.doing = text

    def _stage_done(self) -> None:
        if self.doing is not None:
            self.say(f"{self.name}: {self.doing}: done")
            self.doing = None

    def step(self, step: int, counts: dict[str, Any]) -> None:
        self.last = (step, counts)
        now = self.clock()
        if self.stepping_since is None:
            self.doing = None  # "first control step": the step's own line says it
            self.stepping_since, self.first_step = now, step
            self._tell(step, counts)
            return
        if self.every is None and now - self.stepping_since >= MEASURE_SECONDS:
            per_second = (step - self.first_step) / (now - self.stepping_since)
            self.every = round_steps(per_second * LINE_SECONDS)
            self.say(f"{self.name}: a line every {self.every} steps")
        if self.every is not None and step % self.every == 0:
            self._tell(step, counts)

    def _tell(self, step: int, counts: dict[str, Any]) -> None:
        self.told = step
        self.say(f"{self.name}: {_counts_text(step, counts)}")

    def close(self) -> None:
        if self.last is not None and self.last[0] != self.told:
            self._tell(*self.last)


def round_steps(steps: float) -> int:
    """A round number of steps near `steps` (1, 2, 5, 10, 20, 50, ...), at least 1."""
    scale = 1
    while True:
        for factor in (1, 2, 5):
            if factor * scale * 1.5 >= steps:
                return factor * scale
        scale *= 10


class SweepBar(NoProgress):
    """A rich bar over a sweep's runs."""

    def __init__(self, console: Console) -> None:
        self.bar = Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[last]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        )
        self.bar.start()
        self.task = self.bar.add_task("runs", total=None, last="")

    def run_done(self, done: int, total: int, label: str) -> None:
        self.bar.update(self.task, completed=done, total=total, last=label)

    def close(self) -> None:
        self.bar.stop()


class SweepLines(_Lines):
    """A line per finished run of a sweep."""

    def run_done(self, done: int, total: int, label: str) -> None:
        if not label:  # the sweep's start: what is done already
            self.say(f"sweep: {total} runs, {done} complete already")
            return
        self.say(f"sweep: {done}/{total} runs done, last {label}")
