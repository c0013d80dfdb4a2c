"""SUMO's own outputs of a run (`whsumo run --sumo-output`) and SUMO options passed through.

`write_output_additional` writes the additional file that asks SUMO for edgeData and laneData
(entered, left, density, occupancy, mean speed, waiting time per interval); `output_options` is
the rest of the command line: FCD (every robot every control step, gzipped), SUMO's collision
output, summary and statistics, and the tripinfo device (whose waiting-time counters the
per-leg tripinfo reads: robots never arrive in SUMO, so SUMO's own tripinfo would hold one
unfinished record per robot). Every path is relative to the export folder: SUMO is started
there, so the file headers name files that exist wherever the run folder moves.

`sumo_options` checks `KEY=VALUE` pairs given by the user: options that would break the run
(its files, clock, seed, teleporting, collision handling, message log, or an output whsumo
writes) are refused, and the rest are checked by sumo itself (`--save-configuration`, which
parses the options and runs nothing), so a typo is one line of bad input, not SUMO's noise at
start.
"""

from __future__ import annotations

import subprocess
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from whsumo.errors import InputError
from whsumo.net.binaries import sumo_binary
from whsumo.net.xmlio import num, write_xml

OUTPUT_ADDITIONAL = "outputs.add.xml"
FCD_FILE = "fcd.xml.gz"
EDGEDATA_FILE = "edgedata.xml"
LANEDATA_FILE = "lanedata.xml"
TRIPINFO_FILE = "tripinfo.xml"  # written by whsumo, one record per leg (see whsumo.metrics)
COLLISIONS_FILE = "collisions.xml"
SUMMARY_FILE = "summary.xml"
STATISTICS_FILE = "statistics.xml"
# Per edge and lane and interval: what the report and SUMO's plotting tools read.
MEASURES = "entered left density occupancy speed waitingTime sampledSeconds"

# Options whsumo sets itself, with why a user's value would break the run.
REFUSED = {
    "configuration-file": "the run's .sumocfg is whsumo's",
    "net-file": "the run's network is whsumo's export",
    "route-files": "the fleet is whsumo's export",
    "additional-files": "the stations and outputs are whsumo's export",
    "begin": "the run's clock is the scenario's (sim.max_steps)",
    "end": "the run's clock is the scenario's (sim.max_steps)",
    "step-length": "use --step-length (sim.step_length_s)",
    "seed": "SUMO's seed derives from the scenario's (--seed)",
    "random": "SUMO's seed derives from the scenario's (--seed)",
    "time-to-teleport": "teleporting is always off (a stuck robot is a deadlock, reported)",
    "collision.action": "collisions are results: they are only reported",
    "collision.check-junctions": "collisions are checked at junctions too",
    "collision.mingap-factor": "only physical contact counts as a collision",
    "error-log": "whsumo reads SUMO's warnings from sumo-messages.log",
    "log": "whsumo reads SUMO's warnings from sumo-messages.log",
    "message-log": "whsumo reads SUMO's warnings from sumo-messages.log",
    "no-warnings": "whsumo reads SUMO's warnings from sumo-messages.log",
    "remote-port": "SUMO runs in-process",
    "num-clients": "SUMO runs in-process",
    "fcd-output": f"--sumo-output writes {FCD_FILE}",
    "summary-output": f"--sumo-output writes {SUMMARY_FILE}",
    "statistic-output": f"--sumo-output writes {STATISTICS_FILE}",
    "collision-output": f"--sumo-output writes {COLLISIONS_FILE}",
    "tripinfo-output": f"whsumo writes {TRIPINFO_FILE} (one record per leg)",
    "device.tripinfo.probability": f"{TRIPINFO_FILE}'s legs read every robot's tripinfo device",
    "save-configuration": "sumo would only save its configuration and not run",
    "save-template": "sumo would only save a template and not run",
}
# Short names (synonyms) of refused options, as sumo --help lists them.
SYNONYMS = {"c": "configuration-file", "n": "net-file", "r": "route-files", "a": "additional-files"}
SYNONYMS |= {"b": "begin", "e": "end", "l": "log", "statistics-output": "statistic-output"}


def write_output_additional(export_dir: Path, interval_s: float) -> str:
    """outputs.add.xml in `export_dir`: edgeData and laneData every `interval_s` seconds.
    Returns its file name (for --additional-files)."""
    root = ET.Element("additional")
    for tag, name, file in (
        ("edgeData", "edges", EDGEDATA_FILE),
        ("laneData", "lanes", LANEDATA_FILE),
    ):
        ET.SubElement(
            root,
            tag,
            id=name,
            file=file,
            period=num(interval_s),
            excludeEmpty="true",
            writeAttributes=MEASURES,
        )
    write_xml(root, export_dir / OUTPUT_ADDITIONAL, "whsumo run, SUMO outputs: edge and lane data")
    return OUTPUT_ADDITIONAL


def output_options(sumocfg: Path, control_step_s: float) -> dict[str, str]:
    """SUMO's outputs as options (relative paths: SUMO runs in the export folder), with the
    additional files of the export's `sumocfg` plus outputs.add.xml."""
    option = ET.parse(sumocfg).getroot().find("input/additional-files")
    additionals = [] if option is None else option.get("value", "").split(",")
    return {
        "additional-files": ",".join([*filter(None, additionals), OUTPUT_ADDITIONAL]),
        "fcd-output": FCD_FILE,
        "device.fcd.period": num(control_step_s),
        "collision-output": COLLISIONS_FILE,
        "summary-output": SUMMARY_FILE,
        "statistic-output": STATISTICS_FILE,
        "device.tripinfo.probability": "1",  # per-robot waiting counters, for the legs
    }


def sumo_options(pairs: Sequence[str]) -> dict[str, str]:
    """The user's `KEY=VALUE` pairs as {key: value} (keys without leading dashes), refused
    where they would break the run and checked by sumo; `InputError` naming the pair."""
    options: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        key = key.strip().lstrip("-")
        if not sep or not key:
            raise InputError("--sumo-option", "", f"must be KEY=VALUE, got {pair!r}")
        canonical = SYNONYMS.get(key, key)
        if canonical in REFUSED or canonical.startswith("time-to-teleport"):
            reason = REFUSED.get(canonical, REFUSED["time-to-teleport"])
            raise InputError("--sumo-option", key, f"cannot be changed: {reason}")
        if canonical in options:
            raise InputError("--sumo-option", key, "is given twice")
        options[canonical] = value
    if options:
        _check_with_sumo(options)
    return options


def _check_with_sumo(options: dict[str, str]) -> None:
    """Let sumo parse `options` (it saves a configuration and runs nothing)."""
    args = as_arguments(options)
    with tempfile.TemporaryDirectory() as tmp:
        done = subprocess.run(
            [str(sumo_binary("sumo")), *args, "--save-configuration", str(Path(tmp) / "x.cfg")],
            capture_output=True,
            text=True,
            check=False,
        )
    if done.returncode != 0:
        lines = [ln.strip() for ln in done.stderr.splitlines() if ln.strip()]
        why = " ".join(ln.removeprefix("Error: ") for ln in lines[:2]) or "refused by sumo"
        raise InputError("--sumo-option", "", f"sumo refuses it: {why}")


def as_arguments(options: dict[str, str]) -> list[str]:
    """{key: value} as sumo's command-line arguments."""
    return [a for key, value in options.items() for a in (f"--{key}", value)]
