"""Where the shipped files are: `scenarios/` and `sumo_net/` at the top of the repo.

A wheel carries them as the packages whsumo.scenarios and whsumo.sumo_net (pyproject maps them);
an editable install or a plain checkout finds them beside the package. No SUMO_HOME involved.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def asset_dir(name: str) -> Path:
    """The folder of shipped asset set `name` ("scenarios" or "sumo_net")."""
    beside = Path(__file__).resolve().parent.parent / name
    if beside.is_dir():
        return beside
    try:
        return Path(str(resources.files(f"whsumo.{name}")))
    except ModuleNotFoundError:
        raise FileNotFoundError(f"whsumo is installed without its {name}/ folder") from None
