"""League of Robot Runners (LoRR) problem files, read as published: the problem JSON, the map,
agent and task files it names, and its `delayConfig` mapped onto whsumo's delay fault models.

A problem file is one JSON object; every path in it is relative to the JSON file's folder:
- `mapFile`: a MovingAI map (`whsumo.layout.gridmap`). A LoRR location is `row*width + col`
  (row 0 the first grid line). LoRR blocks `@` and `T` and drives on every other symbol;
  whsumo reads the map with its symbol table (`DEFAULT_SYMBOLS` also blocks `O` and `W`, which
  no LoRR map has) and checks every start and errand against it: on the map, not on a
  blocked cell, one robot per start cell, no more robots than free cells.
- `agentFile`: the robots' start locations. `taskFile`: the tasks, each an ordered list of
  errand locations. Both are read by Start-Kit's `read_int_vec`: lines end at a newline (a
  trailing carriage return is dropped here), a line starting with `#` is a comment (the
  2026 files begin with `# version for LoRR 2026`), the first other line is the count, then
  one entry per line with its values separated by commas. LoRR reads the first `teamSize`
  starts (the count must be at least that) and ignores lines after the count's. Older task
  files have one errand per line; the same reader reads both.
- `teamSize` (a whole number), `numTasksReveal` (a number, default 1): LoRR keeps
  `int(numTasksReveal * teamSize)` tasks revealed in its open pool and reveals the next task
  of the file (in file order, starting over at the first when the file is used up) each time
  one finishes; so 1.5 means half again as many revealed tasks as robots. (The 2023 runtime
  read it as a whole number of tasks per robot, queued per robot.) `agentSize` (default 1.0)
  is the robot's size in cells.
- `delayConfig`: LoRR's motion delays (Start-Kit's `DelayGenerator`). Each step, robots not
  already delayed start a delay with probability `pDelay` each (`eventModel` "bernoulli"), or
  a Poisson number of them, picked at random, start one ("poisson"): the mean is
  `poissonLambda` in one Start-Kit version and `teamSize * pDelay` in another, which has no
  such key; whsumo takes `poissonLambda` when given. A delay lasts a whole number of steps in
  [`minDelay`, `maxDelay`]: uniform, or ("gaussian") normal with mean `minDelay + span *
  gaussMeanRatio` and standard deviation `span * gaussStdRatio` (span = maxDelay - minDelay),
  rounded and clamped to the range; so the ratios place the mean and spread inside the range,
  0.5 being its middle. A delayed robot only waits. `seed` seeds LoRR's own delay stream.
  `uncertainty_table` maps this onto `[uncertainty]` (a LoRR step as one control step) and
  says what differs.
- Keys whsumo does not model are kept in `LorrProblem.unmodelled` with their values:
  `agentCounter` / `maxCounter` (LoRR's executor ticks per action), `version`, and any other.

Bad input is one `InputError(file, key or "line L", reason)`: the problem file and its key for
JSON errors and a missing file, the agent or task file and its line for their contents.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from whsumo.config import DEFAULT_SYMBOLS, MAX_STEPS
from whsumo.errors import InputError
from whsumo.inputs import read_text_file, shown_path, whole_number
from whsumo.layout.gridmap import MAX_FILE_BYTES, GridMap, passable, read_map

MAX_PROBLEM_BYTES = 1024 * 1024  # a problem file is a few hundred bytes
MAX_DELAY_RATE = 50.0  # uncertainty.delay_p's bound
_BOM = "\ufeff"  # a byte-order mark some editors write first: not part of the text
MODELLED_KEYS = (
    "mapFile",
    "agentFile",
    "taskFile",
    "teamSize",
    "numTasksReveal",
    "agentSize",
    "delayConfig",
)
DELAY_KEYS = (
    "seed",
    "minDelay",
    "maxDelay",
    "eventModel",
    "pDelay",
    "poissonLambda",
    "durationModel",
    "gaussMeanRatio",
    "gaussStdRatio",
)


@dataclass(frozen=True)
class LorrDelays:
    """A problem's `delayConfig` as LoRR reads it (see the module docstring)."""

    seed: int
    min_delay: int
    max_delay: int
    event_model: str  # "bernoulli" or "poisson"
    p_delay: float
    poisson_lambda: float | None  # None: not given (the runtime then takes teamSize * pDelay)
    duration_model: str  # "uniform" or "gaussian"
    gauss_mean_ratio: float
    gauss_std_ratio: float


@dataclass(frozen=True)
class LorrProblem:
    """A LoRR problem file read with the files it names; locations are LoRR's `row*width+col`."""

    source: str  # the problem file as messages name it
    grid: GridMap
    map_file: str
    agent_file: str
    task_file: str
    team_size: int
    starts: tuple[int, ...]  # the first team_size starts of the agent file
    tasks: tuple[tuple[int, ...], ...]  # each task's errand locations, in order
    reveal: float  # numTasksReveal
    agent_size: float
    free_cells: int  # map cells a robot may stand on
    delays: LorrDelays | None
    unmodelled: dict[str, Any] = field(default_factory=dict)

    @property
    def revealed_tasks(self) -> int:
        """How many tasks LoRR keeps revealed at once: int(numTasksReveal * teamSize)."""
        return int(self.reveal * self.team_size)

    def position(self, location: int) -> tuple[int, int]:
        """The map position (row, col) of a LoRR location."""
        return divmod(location, self.grid.width)


class UncertaintyMapping(NamedTuple):
    """`table`: the `[uncertainty]` keys for a problem's delays; `unmapped`: one line for each
    thing of LoRR's model whsumo does not reproduce."""

    table: dict[str, Any]
    unmapped: tuple[str, ...]


def read_problem(path: str | Path, symbols: Mapping[str, str] | None = None) -> LorrProblem:
    """Read the LoRR problem file `path` and the map, agent and task files it names, each
    checked against the map read with `symbols` (default `DEFAULT_SYMBOLS`)."""
    source = shown_path(path)
    text = read_text_file(path, "problem file", MAX_PROBLEM_BYTES).removeprefix(_BOM)
    raw = _parse_json(text, source)
    folder = Path(path).parent
    files = {key: folder / _text(raw, key, source) for key in ("mapFile", "agentFile", "taskFile")}
    team_size = _whole(raw, "teamSize", source, minimum=1)
    reveal = _number(raw, "numTasksReveal", source, default=1.0)
    if int(reveal * team_size) < 1:
        raise InputError(
            source,
            "numTasksReveal",
            f"reveals no task: int(numTasksReveal x teamSize) = int({reveal:g} x {team_size}) is 0",
        )
    agent_size = _number(raw, "agentSize", source, default=1.0)
    delays, unknown_delay_keys = _delays(raw.get("delayConfig"), source)
    for key, file in files.items():
        if not file.is_file():
            what = {"mapFile": "map", "agentFile": "agent", "taskFile": "task"}[key]
            raise InputError(source, key, f"no such {what} file: {shown_path(file)}")
    grid = read_map(files["mapFile"])
    free = passable(grid, DEFAULT_SYMBOLS if symbols is None else symbols)
    if team_size > free.sum():
        raise InputError(
            source,
            "teamSize",
            f"{team_size} robots do not fit the {int(free.sum())} free cells of {grid.source}",
        )
    starts = read_agent_file(files["agentFile"], grid, free, team_size)
    tasks = read_task_file(files["taskFile"], grid, free)
    unmodelled = {k: v for k, v in raw.items() if k not in MODELLED_KEYS}
    unmodelled.update(unknown_delay_keys)
    return LorrProblem(
        source=source,
        grid=grid,
        map_file=shown_path(files["mapFile"]),
        agent_file=shown_path(files["agentFile"]),
        task_file=shown_path(files["taskFile"]),
        team_size=team_size,
        starts=starts[:team_size],
        tasks=tasks,
        reveal=reveal,
        agent_size=agent_size,
        free_cells=int(free.sum()),
        delays=delays,
        unmodelled=unmodelled,
    )


def read_agent_file(
    path: str | Path,
    grid: GridMap | None = None,
    free: np.ndarray | None = None,
    team_size: int | None = None,
) -> tuple[int, ...]:
    """The start locations of LoRR agent file `path` (count line, then one location a line):
    all `count` of them. With `grid` each must be on the map and on a free cell (`free`, as
    `passable` gives it; default: `DEFAULT_SYMBOLS`) and no two alike; with `team_size` the
    count must be at least that, and only the first `team_size` starts are checked."""
    source = shown_path(path)
    count, count_line, entries = _entries(path, "agent file")
    if team_size is not None and count < team_size:
        raise InputError(
            source,
            f"line {count_line}",
            f"holds {count} starts, fewer than the problem's teamSize of {team_size}",
        )
    starts = []
    for line, text in entries:
        values = text.split(",")
        if len(values) != 1:
            raise InputError(
                source, f"line {line}", f"a start is one location, got {len(values)} values"
            )
        starts.append(_location(values[0], source, line, "the start"))
    if grid is not None:
        checked = starts if team_size is None else starts[:team_size]
        _on_free_cells(checked, entries, grid, free, source, "start")
        seen: dict[int, int] = {}
        for (line, _), start in zip(entries, checked, strict=False):
            if start in seen:
                raise InputError(
                    source,
                    f"line {line}",
                    f"start {start} is also line {seen[start]}'s: one robot per cell",
                )
            seen[start] = line
    return tuple(starts)


def read_task_file(
    path: str | Path, grid: GridMap | None = None, free: np.ndarray | None = None
) -> tuple[tuple[int, ...], ...]:
    """The tasks of LoRR task file `path` (count line, then one task a line: its errand
    locations in order, comma separated). With `grid` every errand must be on the map and on a
    free cell (`free` as for `read_agent_file`)."""
    source = shown_path(path)
    count, count_line, entries = _entries(path, "task file")
    if count == 0:
        raise InputError(source, f"line {count_line}", "holds no tasks")
    tasks = []
    for line, text in entries:
        if _LOCATIONS.fullmatch(text):  # the usual line, read at once
            tasks.append(tuple(map(int, text.split(","))))
            continue
        values = text.split(",")
        if not any(v.strip() for v in values):
            raise InputError(source, f"line {line}", "a task needs at least one errand location")
        tasks.append(
            tuple(
                _location(v, source, line, f"errand {k + 1} of the task")
                for k, v in enumerate(values)
            )
        )
    if grid is not None:
        flat = [
            (line, k, loc)
            for (line, _), task in zip(entries, tasks, strict=True)
            for k, loc in enumerate(task)
        ]
        _on_free_cells(
            [f[2] for f in flat], [(f[0], f[1]) for f in flat], grid, free, source, "errand"
        )
    return tuple(tasks)


def uncertainty_table(
    delays: LorrDelays | None, team_size: int, source: str = "<memory>"
) -> UncertaintyMapping:
    """LoRR's delays as a scenario's `[uncertainty]` table (whsumo.engine.faults), and what of
    LoRR's model it does not reproduce. A LoRR step is a whsumo control step; LoRR has no
    radio link loss, so the table keeps links up (level 0: f_c = 1). `source` names the
    problem file when a rate is beyond whsumo's bound."""
    if delays is None:
        return UncertaintyMapping({"level": 0}, ("no delayConfig: no delays",))
    unmapped = [
        f"seed {delays.seed}: LoRR's own delay stream; whsumo draws delays from the run's seed "
        "(sim.seed), so the events are LoRR's in distribution, not one for one"
    ]
    table: dict[str, Any] = {"level": 0, "model": delays.event_model}
    if delays.event_model == "poisson":
        rate = delays.poisson_lambda
        if rate is None:
            rate = team_size * delays.p_delay
        if rate / team_size > MAX_DELAY_RATE:
            raise InputError(
                source,
                "delayConfig.poissonLambda",
                f"{rate:g} delays a step for {team_size} robots is more than whsumo's "
                f"{MAX_DELAY_RATE:g} per robot",
            )
        table["delay_p"] = rate / team_size
        unmapped.append(
            f"poisson: LoRR delays a Poisson({rate:g}) number of distinct robots a step; whsumo "
            f"starts delays on each robot at rate {rate / team_size:g} (the same mean)"
        )
    else:
        table["delay_p"] = delays.p_delay
    unmapped.append(
        "LoRR starts delays only on robots not already delayed; whsumo adds a new delay's "
        "steps to a delayed robot's"
    )
    span = delays.max_delay - delays.min_delay
    if delays.duration_model == "gaussian" and span > 0:
        table["delay_duration"] = "gaussian"
        table["delay_mean"] = delays.min_delay + span * delays.gauss_mean_ratio
        table["delay_sd"] = span * delays.gauss_std_ratio
        unmapped.append(
            f"gaussian: LoRR clamps a delay to {delays.min_delay}-{delays.max_delay} steps; "
            "whsumo rounds it and takes at least 1 step, with no upper bound"
        )
    else:  # uniform, or a range of one value (LoRR then always takes minDelay)
        table["delay_duration"] = "uniform"
        table["delay_min"] = delays.min_delay
        table["delay_max"] = delays.max_delay
    return UncertaintyMapping(table, tuple(unmapped))


def problem_summary(problem: LorrProblem) -> list[str]:
    """The lines `whsumo import` prints for a problem: map, fleet, tasks, delays, and the keys
    whsumo does not model."""
    grid, free = problem.grid, problem.free_cells
    errands = [len(t) for t in problem.tasks]
    mapping = uncertainty_table(problem.delays, problem.team_size, problem.source)
    table = ", ".join(f"{k} = {_toml(v)}" for k, v in mapping.table.items())
    lines = [
        f"map: {problem.map_file}, {grid.height} x {grid.width}, {free} free cells",
        f"robots: {problem.team_size} (starts from {problem.agent_file}), size "
        f"{problem.agent_size:g} cell",
        f"tasks: {len(problem.tasks)} from {problem.task_file}, {min(errands)}-{max(errands)} "
        f"errands per task (mean {sum(errands) / len(errands):.2f})",
        f"revealed at once: {problem.revealed_tasks} tasks (numTasksReveal {problem.reveal:g} "
        f"x {problem.team_size} robots)",
        f"delays: [uncertainty] {table}",
    ]
    lines += [f"  not as in LoRR: {note}" for note in mapping.unmapped]
    if problem.unmodelled:
        named = ", ".join(f"{k} = {json.dumps(v)}" for k, v in problem.unmodelled.items())
        lines.append(f"not modelled by whsumo: {named}")
    return lines


def _toml(value: Any) -> str:
    return json.dumps(value) if isinstance(value, str) else f"{value:g}"


def _parse_json(text: str, source: str) -> dict[str, Any]:
    def no_constant(name: str) -> float:
        raise ValueError(f"{name} is not a JSON number")

    def unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in pairs:
            if key in out:
                raise ValueError(f"key {key!r} given twice")
            out[key] = value
        return out

    try:
        raw = json.loads(text, parse_constant=no_constant, object_pairs_hook=unique)
    except json.JSONDecodeError as exc:
        raise InputError(
            source, f"line {exc.lineno}:col {exc.colno}", f"not JSON: {exc.msg}"
        ) from None
    except (ValueError, RecursionError) as exc:
        raise InputError(source, "", f"not a LoRR problem: {exc}") from None
    if not isinstance(raw, dict):
        raise InputError(source, "", f"a LoRR problem is a JSON object, got {_kind(raw)}")
    return raw


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"the boolean {json.dumps(value)}"
    if isinstance(value, str):
        return f"the string {json.dumps(value)}"
    if value is None:
        return "null"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    return "an array" if isinstance(value, list) else "an object"


def _text(raw: dict[str, Any], key: str, source: str) -> str:
    if key not in raw:
        raise InputError(source, key, "missing: a LoRR problem names its map, agent and task files")
    value = raw[key]
    if not isinstance(value, str) or not value.strip():
        raise InputError(source, key, f"must be a file path (a string), got {_kind(value)}")
    return value


def _whole(
    raw: dict[str, Any], key: str, source: str, minimum: int, default: int | None = None
) -> int:
    if key not in raw:
        if default is None:
            raise InputError(source, key, "missing")
        return default
    value = raw[key]
    if isinstance(value, float) and value.is_integer():
        value = int(value)  # JSON has one number type: 200.0 is 200
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(source, key, f"must be a whole number, got {_kind(value)}")
    if value < minimum:
        raise InputError(source, key, f"must be >= {minimum}, got {value}")
    return value


def _number(
    raw: dict[str, Any], key: str, source: str, default: float, positive: bool = True
) -> float:
    if key not in raw:
        return default
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, key, f"must be a number, got {_kind(value)}")
    if not math.isfinite(value) or (value <= 0 if positive else value < 0):
        raise InputError(source, key, f"must be {'> 0' if positive else '>= 0'}, got {value!r}")
    return float(value)


def _choice(raw: dict[str, Any], key: str, source: str, options: tuple[str, ...]) -> str:
    if key not in raw:
        raise InputError(source, key, f"missing: one of {', '.join(options)}")
    value = raw[key]
    if value not in options:
        raise InputError(source, key, f"must be one of {', '.join(options)}, got {_kind(value)}")
    return value


def _delays(raw: Any, source: str) -> tuple[LorrDelays | None, dict[str, Any]]:
    """The `delayConfig` object (None when absent) and its keys whsumo does not know."""
    if raw is None:
        return None, {}
    if not isinstance(raw, dict):
        raise InputError(source, "delayConfig", f"must be an object, got {_kind(raw)}")
    flat = {_DELAY + k: v for k, v in raw.items()}
    low = _whole(flat, _DELAY + "minDelay", source, minimum=1)
    high = _whole(flat, _DELAY + "maxDelay", source, minimum=low)
    if high > MAX_STEPS:
        raise InputError(source, _DELAY + "maxDelay", f"must be <= {MAX_STEPS} steps, got {high}")
    event = _choice(flat, _DELAY + "eventModel", source, ("bernoulli", "poisson"))
    duration = _choice(flat, _DELAY + "durationModel", source, ("uniform", "gaussian"))
    p_delay, rate = _event_rates(flat, event, source)
    if duration == "gaussian":
        _needed(flat, ("gaussMeanRatio", "gaussStdRatio"), 'durationModel "gaussian"', source)
    mean_ratio = _number(flat, _DELAY + "gaussMeanRatio", source, default=0.5, positive=False)
    std_ratio = _number(flat, _DELAY + "gaussStdRatio", source, default=0.0, positive=False)
    if mean_ratio > 1.0:
        raise InputError(
            source, _DELAY + "gaussMeanRatio", f"must be in [0, 1], got {mean_ratio!r}"
        )
    seed = _whole(flat, _DELAY + "seed", source, minimum=0, default=0)
    delays = LorrDelays(seed, low, high, event, p_delay, rate, duration, mean_ratio, std_ratio)
    unknown = {_DELAY + k: v for k, v in raw.items() if k not in DELAY_KEYS}
    return delays, unknown


_DELAY = "delayConfig."
_LOCATIONS = re.compile(r"[0-9]{1,18}(?:,[0-9]{1,18})*")  # ASCII digits: \d takes others


def _event_rates(flat: dict[str, Any], event: str, source: str) -> tuple[float, float | None]:
    """`pDelay` and `poissonLambda` (None when not given) of a `delayConfig`."""
    if event == "bernoulli":
        _needed(flat, ("pDelay",), 'eventModel "bernoulli"', source)
    elif _DELAY + "pDelay" not in flat:
        _needed(flat, ("poissonLambda",), 'eventModel "poisson" without pDelay', source)
    p_delay = _number(flat, _DELAY + "pDelay", source, default=0.0, positive=False)
    if event == "bernoulli" and p_delay > 1.0:
        raise InputError(
            source, _DELAY + "pDelay", f"is a probability: must be <= 1, got {p_delay!r}"
        )
    rate = None
    if _DELAY + "poissonLambda" in flat:
        rate = _number(flat, _DELAY + "poissonLambda", source, default=0.0, positive=False)
    return p_delay, rate


def _needed(flat: dict[str, Any], names: tuple[str, ...], why: str, source: str) -> None:
    for name in names:
        if _DELAY + name not in flat:
            raise InputError(source, _DELAY + name, f"missing: {why} needs it")


def _entries(path: str | Path, what: str) -> tuple[int, int, list[tuple[int, str]]]:
    """The count of a LoRR agent or task file, the line it is on and its `count` entry lines
    (line number, text). Comment lines (`#` first) and blank lines are skipped."""
    source = shown_path(path)
    text = read_text_file(path, what, MAX_FILE_BYTES).removeprefix(_BOM)
    lines = [
        (number, line.rstrip("\r"))
        for number, line in enumerate(text.split("\n"), start=1)
        if line.strip() and not line.startswith("#")
    ]
    if not lines:
        raise InputError(source, "", f"an empty {what}: it starts with a count line")
    count_line, head = lines[0]
    count = whole_number(head.split(",")[0])
    if count is None:
        raise InputError(
            source,
            f"line {count_line}",
            f"the first line of a {what} is its count (a whole number), got {head.strip()!r}",
        )
    entries = lines[1 : count + 1]
    if len(entries) < count:
        raise InputError(
            source,
            f"line {count_line}",
            f"the count says {count} lines follow, the file has {len(entries)}",
        )
    return count, count_line, entries


def _location(text: str, source: str, line: int, what: str) -> int:
    value = whole_number(text)
    if value is None:
        shown = text.strip()
        why = (
            "a negative location"
            if shown.startswith("-") and whole_number(shown[1:]) is not None
            else "not a location"
        )
        raise InputError(
            source,
            f"line {line}",
            f"{what} is {why}: a location is a whole number >= 0 (row*width+col), got {shown!r}",
        )
    return value


def _on_free_cells(
    locations: list[int],
    where: list,
    grid: GridMap,
    free: np.ndarray | None,
    source: str,
    what: str,
) -> None:
    """Every location on the map and on a free cell, else an error at its line (`where[i]`:
    (line, ...) or (line, errand index))."""
    if free is None:
        free = passable(grid, DEFAULT_SYMBOLS)
    size = grid.height * grid.width
    locs = np.asarray(locations, dtype=np.int64)
    off = np.flatnonzero(locs >= size)
    flat_free = free.reshape(-1)
    blocked = np.flatnonzero(~flat_free[np.minimum(locs, size - 1)] & (locs < size))
    bad = sorted(set(off.tolist()) | set(blocked.tolist()))
    if not bad:
        return
    i = bad[0]
    line = where[i][0]
    label = f"{what} {where[i][1] + 1} " if what == "errand" else f"{what} "
    loc = int(locs[i])
    if loc >= size:
        reason = (
            f"{label}{loc} is off the map: the {grid.height} x {grid.width} map has "
            f"locations 0-{size - 1}"
        )
    else:
        row, col = divmod(loc, grid.width)
        reason = f"{label}{loc} (map {row}:{col}) is on a wall ({grid.rows[row][col]!r})"
    more = f" ({len(bad) - 1} more such)" if len(bad) > 1 else ""
    raise InputError(source, f"line {line}", reason + more)
