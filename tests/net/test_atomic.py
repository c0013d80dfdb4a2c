"""Exports are atomic: a failure leaves no folder behind and a previous export untouched; a
user's own folder is never replaced; bad targets are one-line errors with exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from whsumo.cli import main
from whsumo.errors import InputError
from whsumo.net import export_scenario, is_export_dir
from whsumo.net import netconvert as netconvert_module
from whsumo.net.sumocfg import sumo_seed

LAB = str(Path(__file__).resolve().parents[2] / "scenarios" / "lab.toml")


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _no_leftovers(parent: Path) -> bool:
    return not any(p.name.startswith(".") for p in parent.iterdir())


def _break_netconvert(monkeypatch, how: str) -> None:
    if how == "missing binary":
        monkeypatch.setattr(
            netconvert_module, "sumo_binary", lambda name: Path("/nonexistent/bin/netconvert")
        )
    else:
        monkeypatch.setattr(
            netconvert_module,
            "NETCONVERT_OPTIONS",
            [*netconvert_module.NETCONVERT_OPTIONS, ("no-such-option", "1")],
        )


@pytest.mark.sumo
@pytest.mark.parametrize("how", ["missing binary", "invalid option"])
def test_failed_export_leaves_no_folder(lab_scenario, tmp_path, monkeypatch, how):
    _break_netconvert(monkeypatch, how)
    target = tmp_path / "out"
    with pytest.raises(InputError) as info:
        export_scenario(lab_scenario, target)
    assert "\n" not in info.value.one_line()
    assert not target.exists()
    assert _no_leftovers(tmp_path)


@pytest.mark.sumo
def test_failed_export_keeps_the_previous_export(lab_scenario, tmp_path, monkeypatch):
    target = tmp_path / "out"
    export_scenario(lab_scenario, target)
    before = _snapshot(target)
    _break_netconvert(monkeypatch, "invalid option")
    with pytest.raises(InputError, match="no-such-option"):
        export_scenario(lab_scenario.with_overrides(seed=99), target)
    assert _snapshot(target) == before
    assert _no_leftovers(tmp_path)


@pytest.mark.sumo
def test_successful_export_replaces_a_previous_one(lab_scenario, tmp_path):
    target = tmp_path / "out"
    export_scenario(lab_scenario, target)
    (target / "stale.txt").write_text("from an older export")
    export_scenario(lab_scenario.with_overrides(seed=99), target)
    assert not (target / "stale.txt").exists()
    assert f'<seed value="{sumo_seed(99)}"' in (target / "lab.sumocfg").read_text()
    assert is_export_dir(target) and _no_leftovers(tmp_path)


def test_refuses_a_users_folder(lab_scenario, tmp_path):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "thesis.tex").write_text("precious")
    with pytest.raises(InputError, match="not a whsumo export"):
        export_scenario(lab_scenario, target)
    assert (target / "thesis.tex").read_text() == "precious"
    assert sorted(p.name for p in target.iterdir()) == ["thesis.tex"]


@pytest.mark.sumo
def test_an_empty_folder_is_fine(lab_scenario, tmp_path):
    target = tmp_path / "empty"
    target.mkdir()
    assert export_scenario(lab_scenario, target).edges > 0


@pytest.mark.sumo
def test_cli_exit_code_2_with_one_line(tmp_path, monkeypatch, capsys):
    _break_netconvert(monkeypatch, "missing binary")
    assert main(["export", LAB, "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("whsumo: error: ") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_cli_unwritable_target(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["export", LAB, "-o", str(blocker / "out")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert main(["export", LAB, "-o", str(blocker)]) == 2
    assert "not a folder" in capsys.readouterr().err


@pytest.mark.sumo
def test_cli_success(tmp_path, capsys):
    assert main(["export", LAB, "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "34 edges, 12 junctions, 60 stations, 12 sector polygons" in out
    assert (tmp_path / "out" / "lab.sumocfg").is_file()
