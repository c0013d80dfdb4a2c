"""Where the shipped files are: `scenarios/` and `sumo_net/` at the top of the repo.

A wheel carries them inside the package as whsumo/scenarios and whsumo/sumo_net (pyproject maps
them there); an editable install or a plain checkout finds them beside the package. No
SUMO_HOME involved.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def asset_dir(name: str) -> Path:
    """The folder of shipped asset set `name` ("scenarios" or "sumo_net")."""
    for candidate in (PACKAGE / name, PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"whsumo is installed without its {name}/ folder")
