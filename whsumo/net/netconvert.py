"""Running netconvert: a .netccfg beside the plain XML (so the net can be rebuilt by hand with
`netconvert -c`), then the program itself with its failure reported as one line.

The options keep the geometry exact at any cell size: junction radius 0 and rectangular lane
cuts make every junction the square of its 2x2 cells and every lane end at the junction's edge;
net coordinates stay floor metres (no offset normalisation); U-turns and internal links are
built because the planner uses them; turning speeds are not limited (robots are slow and the
planner assumes one cell per control step everywhere).
"""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
import xml.sax
from pathlib import Path

from whsumo.errors import InputError
from whsumo.net.binaries import sumo_binary
from whsumo.net.xmlio import num, write_xml

# (option, value) pairs; cell-size dependent ones are added by `write_netccfg`.
NETCONVERT_OPTIONS: list[tuple[str, str]] = [
    ("offset.disable-normalization", "true"),
    ("no-turnarounds", "false"),
    ("no-turnarounds.geometry", "false"),  # corners look like bends to netconvert
    ("no-internal-links", "false"),
    ("default.junctions.radius", "0"),
    ("junctions.corner-detail", "0"),
    ("rectangular-lane-cut", "true"),
    ("junctions.limit-turn-speed", "-1"),
    ("default.junctions.type", "right_before_left"),
    ("precision", "3"),
]

# netconvert's config sections are cosmetic: it accepts any option in any section.
_SECTION = "processing"


def write_netccfg(
    path: Path,
    *,
    nodes: Path,
    edges: Path,
    types: Path,
    net: Path,
    cell_m: float,
    connections: Path | None = None,
    options: list[tuple[str, str]] | None = None,
) -> None:
    """A netconvert configuration file reading the plain XML (and `connections`, when given)
    and writing `net` (names relative to `path`'s folder); `options` replace
    `NETCONVERT_OPTIONS` (another floor kind's)."""
    root = ET.Element("configuration")
    inputs = ET.SubElement(root, "input")
    ET.SubElement(inputs, "node-files", value=nodes.name)
    ET.SubElement(inputs, "edge-files", value=edges.name)
    if connections is not None:
        ET.SubElement(inputs, "connection-files", value=connections.name)
    ET.SubElement(inputs, "type-files", value=types.name)
    output = ET.SubElement(root, "output")
    ET.SubElement(output, "output-file", value=net.name)
    section = ET.SubElement(root, _SECTION)
    chosen = NETCONVERT_OPTIONS if options is None else options
    for option, value in [*chosen, ("default.lanewidth", num(cell_m))]:
        ET.SubElement(section, option, value=value)
    write_xml(root, path, "whsumo: rebuild the net with `netconvert -c` on this file")


def run_netconvert(config: Path) -> str:
    """Run netconvert on `config` in its folder; returns its warnings (stderr), raises
    `InputError` with netconvert's first error line when it fails."""
    binary = sumo_binary("netconvert")
    try:
        done = subprocess.run(
            [str(binary), "-c", config.name],
            cwd=config.parent,
            capture_output=True,
            text=True,
            check=True,
        )
    except FileNotFoundError as exc:
        raise InputError(str(binary), "", f"cannot run netconvert: {exc.strerror}") from None
    except subprocess.CalledProcessError as exc:
        raise InputError(
            str(config.name),
            "netconvert",
            f"failed with exit code {exc.returncode}: {_first_error(exc.stderr)}",
        ) from None
    return done.stderr


def build_net(config: Path, net_file: Path):
    """Run netconvert on `config` and read the network it wrote to `net_file` with sumolib:
    (netconvert's warning lines, the net). netconvert exits 0 when its disk fills up, so a
    network that does not parse is an `InputError` naming it."""
    import sumolib  # on first use: a command that builds no network never loads it

    stderr = run_netconvert(config)
    warnings = [line.strip() for line in stderr.splitlines() if line.startswith("Warning")]
    try:
        net = sumolib.net.readNet(str(net_file))
    except xml.sax.SAXParseException as exc:
        raise InputError(
            net_file.name,
            "",
            f"netconvert wrote an incomplete network ({exc.getMessage()} at line "
            f"{exc.getLineNumber()}): is the disk full?",
        ) from None
    return warnings, net


def _first_error(stderr: str | None) -> str:
    lines = [line.strip() for line in (stderr or "").splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("Error")]
    chosen = errors or lines or ["(no message)"]
    return " / ".join(chosen[:2])
