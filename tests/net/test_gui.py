"""The export opens in the real sumo-gui (under Xvfb) and a snapshot shows the floor."""

from __future__ import annotations

import shutil
import struct
import subprocess

import pytest

from whsumo.layout import build_layout
from whsumo.net import export_scenario, sumo_binary
from whsumo.net.sumocfg import write_gui_settings


@pytest.mark.sumo
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed")
def test_sumo_gui_writes_a_snapshot(lab_scenario, tmp_path):
    result = export_scenario(lab_scenario, tmp_path / "lab")
    picture = tmp_path / "lab.png"
    settings = tmp_path / "snapshot.gui.xml"
    write_gui_settings(build_layout(lab_scenario), settings, snapshot=(1.0, str(picture)))
    done = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1280x900x24", str(sumo_binary("sumo-gui")),
         "-c", str(result.sumocfg), "--gui-settings-file", str(settings), "--start",
         "--quit-on-end", "--end", "2", "--window-size", "800,600"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    data = picture.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 200 and height > 200
