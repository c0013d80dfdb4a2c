"""Where the SUMO programs are: the bin/ folder of the installed eclipse-sumo package.

No SUMO_HOME lookup of our own and no sys.path edits: `import sumo` knows its folder (and sets
SUMO_HOME for child processes only when the user has not, which lets SUMO find its XML schemas).
"""

from __future__ import annotations

import os
from pathlib import Path

from whsumo.errors import InputError


def sumo_binary(name: str) -> Path:
    """The path of SUMO program `name` ("netconvert", "sumo", "sumo-gui") from the eclipse-sumo
    package; `InputError` when the package or the program is missing."""
    try:
        import sumo
    except ImportError:
        raise InputError(
            name, "", "the eclipse-sumo package is not installed (pip install eclipse-sumo)"
        ) from None
    exe = name + ".exe" if os.name == "nt" else name
    path = Path(sumo.SUMO_HOME) / "bin" / exe
    if not path.is_file():
        raise InputError(str(path), "", f"{name} is missing from the eclipse-sumo package")
    return path


def sumo_version() -> str:
    """The version of the installed eclipse-sumo package, e.g. "1.28.0"."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("eclipse-sumo")
    except PackageNotFoundError:
        return "unknown"
