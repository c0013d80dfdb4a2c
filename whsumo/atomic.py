"""Outputs that never look whole when they are not, and never destroy a whole one.

- Files: `atomic_open` / `write_atomic` write under a temporary name beside the target and
  rename into place only when complete (an interrupted run, a full disk, a crash leave the old
  file or no file, never a truncated one), with the usual permissions (0666 less the umask,
  not the 0600 of a temporary file).
- Folders (a run, an export): the whole folder is built as a hidden sibling
  `.<name>.<pid>-<token>.tmp` (`work_dir`) and swapped in by `replace_dir` only when
  everything is written; until then the target is what it was. A process killed half-way
  leaves its sibling behind; the next `work_dir` for the same target removes the siblings of
  processes that are gone (`remove_stale`), and puts back a previous result a process
  killed between the two renames of `replace_dir` left as a `.old` sibling.
- A write that fails (a full disk, a read-only folder) raises `OSError` naming the target, not
  its temporary name; `check_writable` refuses a folder that cannot take files before any work.
- `safe_name`: a scenario name made safe as one path component (no separators, no leading dot).
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from whsumo.errors import InputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


FILE_MODE = 0o666 & ~_umask()  # what open() would have given a new file
# A place that cannot take what is written: full, over quota or a file-size limit, read-only.
WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM}
)


@contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """Open `path` for writing ("w" text with newline="" as csv wants, or "wb") atomically."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise _naming(exc, path) from None
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, mode, newline=None if "b" in mode else "") as handle:
            yield handle
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _naming(exc, path) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _naming(exc: OSError, path: Path) -> OSError:
    """`exc` as the failure to write `path` (the user's name, not the temporary file's)."""
    if exc.errno is None:
        return exc
    return OSError(exc.errno, exc.strerror, str(path))


def check_writable(folder: str | Path, option: str = "") -> None:
    """Create `folder` (and its parents) and check a file can be made in it; `InputError`
    (naming `option`, if any) when it cannot, before anything is computed."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder, prefix=".write-test."):
            pass
    except OSError as exc:
        raise InputError(str(folder), option, f"cannot write here: {exc.strerror or exc}") from None


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write `data` (text or bytes) to `path` atomically; returns the path."""
    with atomic_open(path, "wb" if isinstance(data, bytes) else "w") as handle:
        handle.write(data)
    return Path(path)


def sibling(target: Path, kind: str) -> Path:
    """A fresh hidden name beside `target` (same file system, so renames are atomic), carrying
    this process's id so a later process can tell a dead one's leftovers."""
    return target.parent / f".{target.name}.{os.getpid()}-{secrets.token_hex(4)}.{kind}"


def check_target(target: Path, is_ours: Callable[[Path], bool], what: str) -> None:
    """Refuse a target that is a file, or a non-empty folder that `is_ours` does not
    recognise (a user's folder is never replaced); `what` names what would be written."""
    if target.exists() and not target.is_dir():
        raise InputError(str(target), "", "exists and is not a folder")
    try:
        full = target.is_dir() and any(target.iterdir())
    except OSError as exc:
        raise InputError(str(target), "", f"cannot read it: {exc.strerror or exc}") from None
    if full and not is_ours(target):
        raise InputError(
            str(target),
            "",
            f"is a non-empty folder that is not {what}; "
            "refusing to replace it (choose a new or empty folder)",
        )


def work_dir(target: Path) -> Path:
    """Create the folder a new version of `target` is built in (see module doc); the parent
    folders are created as needed. `InputError` when the place cannot be written."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        _recover(target)
        remove_stale(target.parent, rf"\.{re.escape(target.name)}\.(\d+)-[0-9a-f]+\.(tmp|old)")
        work = sibling(target, "tmp")
        work.mkdir()  # not mkdtemp: the folder gets the user's usual permissions
        probe = work / ".write-test"
        probe.write_bytes(b"")  # some file systems (e.g. /proc) accept mkdir-like calls only
        probe.unlink()
    except OSError as exc:
        raise InputError(str(target), "", f"cannot write here: {exc.strerror or exc}") from None
    return work


def replace_dir(
    work: Path,
    target: Path,
    is_ours: Callable[[Path], bool] | None = None,
    what: str = "",
    keep: Callable[[str], bool] | None = None,
) -> list[str]:
    """Move the finished `work` folder to `target`, replacing an old one only now (and, with
    `is_ours`, only when the target is still one of ours: a run can take hours). The old
    folder's entries that `work` lacks and `keep(name)` accepts (files a user added) move into
    the new folder; returns their names, so the caller can say so."""
    if is_ours is not None:
        check_target(target, is_ours, what)
    old = None
    kept: list[str] = []
    try:
        if keep is not None and target.is_dir():
            for entry in sorted(target.iterdir()):
                if keep(entry.name) and not (work / entry.name).exists():
                    os.replace(entry, work / entry.name)
                    kept.append(entry.name)
        if target.exists():
            old = sibling(target, "old")
            os.replace(target, old)
        os.replace(work, target)
    except OSError as exc:
        if old is not None and old.exists() and not target.exists():
            os.replace(old, target)  # the previous result goes back where it was
        for name in kept:
            if (work / name).exists() and target.is_dir():
                os.replace(work / name, target / name)
        raise InputError(str(target), "", f"cannot write: {exc.strerror or exc}") from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return kept


def _recover(target: Path) -> None:
    """A process killed between the two renames of `replace_dir` left the previous result as
    a hidden `.old` sibling and no target: put it back before anything else."""
    if target.exists():
        return
    pattern = re.compile(rf"\.{re.escape(target.name)}\.(\d+)-[0-9a-f]+\.old")
    for entry in sorted(target.parent.iterdir()):
        match = pattern.fullmatch(entry.name)
        if match and entry.is_dir() and not _alive(int(match.group(1))):
            os.replace(entry, target)
            return


def remove_stale(folder: Path, pattern: str) -> list[Path]:
    """Remove the entries of `folder` whose name matches `pattern` (its first group: the id
    of the process that made them) when that process is gone; returns what was removed."""
    removed: list[Path] = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for entry in entries:
        match = re.fullmatch(pattern, entry.name)
        if match is None or _alive(int(match.group(1))):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    return True


def safe_name(name: str) -> str:
    """`name` as one safe path component: other characters than letters, digits, "-", "_"
    and "." become "_", leading and trailing dots go ("../../x" -> "_.._x")."""
    cleaned = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name).strip(".")
    return cleaned or "scenario"
