"""`export_scenario`: the whole SUMO scenario of a whsumo scenario, written atomically.

Everything is written into a temporary folder beside the target and renamed into place only
when all of it, netconvert included, succeeded; a previous export in the target is replaced only
then. A target that is a non-empty folder without our manifest (`whsumo-export.json`) is refused,
so a user's folder is never deleted. Bad targets and netconvert failures are `InputError`s.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from whsumo._version import __version__
from whsumo.atomic import check_target, replace_dir, safe_name, work_dir
from whsumo.config import Scenario, to_dict
from whsumo.errors import InputError
from whsumo.layout import build_layout
from whsumo.layout.floor import Layout
from whsumo.net.additional import write_additional
from whsumo.net.binaries import sumo_version
from whsumo.net.cellmap import CELLMAP_FILE, CellMap, cell_map, write_cell_map
from whsumo.net.demand import write_routes, write_vtype
from whsumo.net.netconvert import build_net, write_netccfg
from whsumo.net.plainxml import write_edges, write_nodes
from whsumo.net.sumocfg import end_time_s, write_gui_settings, write_sumocfg
from whsumo.net.twoway_export import FLOOR as TWO_WAY
from whsumo.net.twoway_export import is_two_way, write_two_way_files
from whsumo.net.xmlio import template, write_xml

MANIFEST_FILE = "whsumo-export.json"
TYPES_FILE = "whsumo.typ.xml"


@dataclass(frozen=True)
class ExportFiles:
    """The file names of an export of scenario `name` (all inside one folder)."""

    name: str

    @property
    def nodes(self) -> str:
        return f"{self.name}.nod.xml"

    @property
    def edges(self) -> str:
        return f"{self.name}.edg.xml"

    @property
    def types(self) -> str:
        return TYPES_FILE

    @property
    def netccfg(self) -> str:
        return f"{self.name}.netccfg"

    @property
    def net(self) -> str:
        return f"{self.name}.net.xml"

    @property
    def additional(self) -> str:
        return f"{self.name}.add.xml"

    @property
    def vtype(self) -> str:
        return f"{self.name}.vtype.xml"

    @property
    def routes(self) -> str:
        return f"{self.name}.rou.xml"

    @property
    def gui(self) -> str:
        return f"{self.name}.gui.xml"

    @property
    def sumocfg(self) -> str:
        return f"{self.name}.sumocfg"


@dataclass(frozen=True)
class ExportResult:
    """What `export_scenario` wrote: the folder, the time it took and what the net holds."""

    directory: Path
    seconds: float
    edges: int
    junctions: int
    stations: int
    sectors: int
    sumocfg: Path
    net_file: Path
    cellmap_file: Path
    netconvert_warnings: tuple[str, ...] = ()


def export_scenario(
    scenario: Scenario, out_dir: Path, layout: Layout | None = None
) -> ExportResult:
    """Write the self-contained SUMO scenario of `scenario` into `out_dir` (see module doc).

    `layout` saves rebuilding the floor when the caller already has it.
    """
    started = time.perf_counter()
    out_dir = Path(out_dir).absolute()
    check_target(out_dir, is_export_dir, "a whsumo export")
    layout = layout if layout is not None else build_layout(scenario)
    work = work_dir(out_dir)
    try:
        files = ExportFiles(safe_name(scenario.name))
        if is_two_way(layout):
            warnings, counts = write_two_way_files(scenario, layout, work, files)
            floor = TWO_WAY
        else:
            warnings, _, counts = _write_all(scenario, layout, work, files)
            floor = "one-way"
        _write_manifest(scenario, files, counts, floor, work / MANIFEST_FILE)
        replace_dir(work, out_dir)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return ExportResult(
        directory=out_dir,
        seconds=time.perf_counter() - started,
        edges=counts["edges"],
        junctions=counts["junctions"],
        stations=len(layout.stations),
        sectors=len(layout.sectors),
        sumocfg=out_dir / files.sumocfg,
        net_file=out_dir / files.net,
        cellmap_file=out_dir / CELLMAP_FILE,
        netconvert_warnings=tuple(warnings),
    )


def _write_all(
    scenario: Scenario, layout: Layout, work: Path, files: ExportFiles
) -> tuple[list[str], CellMap, dict[str, int]]:
    try:
        write_nodes(layout, work / files.nodes)
        write_edges(layout, scenario, work / files.edges)
        write_xml(template(TYPES_FILE), work / files.types, "whsumo edge types")
        write_netccfg(
            work / files.netccfg,
            nodes=work / files.nodes,
            edges=work / files.edges,
            types=work / files.types,
            net=work / files.net,
            cell_m=layout.cell_m,
        )
    except OSError as exc:
        raise InputError(str(work), "", f"cannot write: {exc.strerror or exc}") from None
    warnings, net = build_net(work / files.netccfg, work / files.net)
    counts = {"edges": len(net.getEdges()), "junctions": len(net.getNodes())}
    cells = cell_map(layout, net)
    write_cell_map(cells, work / CELLMAP_FILE)
    write_additional(layout, cells, work / files.additional)
    write_vtype(scenario, layout.cell_m, work / files.vtype)
    end = end_time_s(scenario)
    write_routes(layout, scenario, end + scenario.sim.control_step_s, work / files.routes)
    write_gui_settings(layout, work / files.gui)
    write_sumocfg(
        scenario,
        work / files.sumocfg,
        net=files.net,
        additionals=[files.vtype, files.additional],
        routes=files.routes,
        gui=files.gui,
    )
    return warnings, cells, counts


def _write_manifest(
    scenario: Scenario, files: ExportFiles, counts: dict[str, int], floor: str, path: Path
) -> None:
    manifest = {
        "whsumo_export": 1,
        "floor": floor,
        "whsumo": __version__,
        "sumo": sumo_version(),
        "scenario": scenario.name,
        "source": scenario.source,
        "sumocfg": files.sumocfg,
        "net": files.net,
        "cellmap": CELLMAP_FILE,
        **counts,
        "config": to_dict(scenario),
    }
    path.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")


def is_export_dir(path: Path) -> bool:
    """Whether `path` is a folder holding a previous whsumo export (it has our manifest)."""
    manifest = path / MANIFEST_FILE
    try:
        return "whsumo_export" in json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError, TypeError):
        return False
