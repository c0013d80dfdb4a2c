"""Places that cannot take what is written, for real: a read-only folder and a small disk.

Both are tmpfs mounts when this process may mount (root in a container or CI); a read-only
folder falls back to a folder without write permission for other users, and a test that needs
a full disk is skipped where nothing can be mounted.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


def _mount(folder: Path, options: str) -> bool:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
        capture_output=True,
        check=False,
    )
    return done.returncode == 0


def _unmount(folder: Path) -> None:
    subprocess.run(["umount", str(folder)], capture_output=True, check=False)


@contextmanager
def read_only_folder(tmp_path: Path) -> Iterator[Path]:
    """An existing, empty folder in which no file can be made."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    if _mount(folder, "ro,size=64k"):
        try:
            yield folder
        finally:
            _unmount(folder)
        return
    if os.geteuid() == 0:
        pytest.skip("root that cannot mount: no folder is read-only to it")
    folder.chmod(0o555)
    try:
        yield folder
    finally:
        folder.chmod(0o755)


@contextmanager
def small_disk(tmp_path: Path, size_kib: int) -> Iterator[Path]:
    """A folder on a disk of `size_kib` KiB that really fills."""
    folder = tmp_path / "disk"
    folder.mkdir()
    if not _mount(folder, f"size={size_kib}k"):
        pytest.skip("cannot mount a small disk here")
    try:
        yield folder
    finally:
        _unmount(folder)


def fill(folder: Path, leave_kib: int) -> None:
    """Take all but about `leave_kib` KiB of the disk `folder` is on."""
    free = shutil.disk_usage(folder).free - leave_kib * 1024
    if free > 0:
        (folder / "filler").write_bytes(b"\0" * free)
