"""Reading a user's input file safely: the one reader every map and task file goes through.

`read_text_file` reads only regular files (a FIFO would block, a device such as /dev/zero never
ends), never more than a cap counted while reading (a file's st_size may be 0 or wrong, as for
/proc files, or the file may grow), and decodes UTF-8; every refusal is one `InputError` that
names the file. `whole_number` accepts ASCII digits only (`str.isdigit` also accepts "²", which
`int` then refuses with a traceback) and not more of them than a bound. `shown_path` is a path
as a message can print it: a file name that is not UTF-8 (bytes Python holds as surrogates)
shows its bytes as escapes instead of failing to print.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from whsumo.errors import InputError

_CHUNK = 1 << 20
_DIGITS = re.compile(r"[0-9]{1,18}")


def read_text_file(path: str | Path, what: str, max_bytes: int) -> str:
    """The UTF-8 text of the regular file `path` (`what` names it in errors: "map file"),
    refused when it holds more than `max_bytes` bytes."""
    source = shown_path(path)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused just below.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(source, "", f"no such {what}") from None
    except IsADirectoryError:
        raise InputError(source, "", f"is a folder, not a {what}") from None
    except OSError as exc:
        raise InputError(source, "", f"cannot read {what}: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(source, "", f"not a regular file ({_kind(mode)}); a {what} is one")
        os.set_blocking(fd, True)
        handle = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with handle:
        data = _read_capped(handle, source, what, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(source, "", f"not a text {what}: byte {exc.start} is not UTF-8") from None


def _read_capped(handle, source: str, what: str, max_bytes: int) -> bytes:
    chunks, size = [], 0
    try:
        while chunk := handle.read(min(_CHUNK, max_bytes + 1 - size)):
            chunks.append(chunk)
            size += len(chunk)
            if size > max_bytes:
                raise InputError(
                    source,
                    "",
                    f"a {what} of more than {_amount(max_bytes)} is too large for memory",
                )
    except OSError as exc:
        raise InputError(source, "", f"cannot read {what}: {exc.strerror or exc}") from None
    return b"".join(chunks)


def whole_number(text: str) -> int | None:
    """`text` (surrounding blanks allowed) as a whole number >= 0 if it is ASCII digits, at
    most 18 of them; else None."""
    text = text.strip()
    return int(text) if _DIGITS.fullmatch(text) else None


def shown_path(path: str | Path) -> str:
    """`path` as a message prints it: bytes that are not UTF-8 become escapes (\\xff)."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def _kind(mode: int) -> str:
    kinds = (
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISDIR, "a folder"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def _amount(size: int) -> str:
    return f"{size // 2**20} MiB" if size >= 2**20 else f"{size} bytes"
