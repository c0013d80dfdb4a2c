"""The one reader of map and task files: regular files only (a FIFO does not block, a device
is not read), a size cap counted while reading, UTF-8, ASCII digits only; every refusal is one
`InputError` naming the file."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from whsumo.errors import InputError
from whsumo.inputs import read_text_file, shown_path, whole_number


def refusal(path, max_bytes: int = 1000) -> InputError:
    with pytest.raises(InputError) as info:
        read_text_file(path, "map file", max_bytes)
    assert "\n" not in str(info.value)
    return info.value


def test_a_regular_file_is_read(tmp_path: Path) -> None:
    path = tmp_path / "m.map"
    path.write_text("@.@\n", encoding="utf-8")
    assert read_text_file(path, "map file", 4) == "@.@\n"  # exactly the cap is fine


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path: Path) -> None:
    fifo = tmp_path / "m.map"
    os.mkfifo(fifo)
    error = refusal(fifo)  # opening it for reading would block until someone writes
    assert error.source == str(fifo) and "not a regular file (a FIFO)" in error.reason


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero here")
def test_a_device_is_refused_not_read_until_memory_runs_out() -> None:
    assert "a character device" in refusal("/dev/zero").reason


def test_a_folder_and_a_missing_file_are_named(tmp_path: Path) -> None:
    assert "not a regular file (a folder)" in refusal(tmp_path).reason
    assert refusal(tmp_path / "none.map").reason == "no such map file"


def test_the_cap_counts_what_is_read(tmp_path: Path) -> None:
    path = tmp_path / "m.map"
    path.write_bytes(b"@" * 1001)
    assert "of more than 1000 bytes is too large" in refusal(path).reason


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="no /proc here")
def test_the_cap_holds_where_st_size_says_nothing() -> None:
    path = Path("/proc/self/status")
    assert path.stat().st_size == 0 and len(path.read_bytes()) > 100
    assert "too large" in refusal(path, max_bytes=100).reason


def test_text_that_is_not_utf8_is_named(tmp_path: Path) -> None:
    path = tmp_path / "m.map"
    path.write_bytes(b"@@\xff@\n")
    assert refusal(path).reason == "not a text map file: byte 2 is not UTF-8"


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("12", 12),
        (" 7 ", 7),
        ("0", 0),
        ("²", None),
        ("٣", None),
        ("1²", None),
        ("-1", None),
        ("+1", None),
        ("", None),
        ("1" * 18, int("1" * 18)),
        ("1" * 19, None),
        ("9" * 5000, None),
    ],
)
def test_whole_numbers_are_ascii_digits(text: str, value: int | None) -> None:
    assert whole_number(text) == value
    assert "²".isdigit() and "٣".isdigit()  # the trap: str.isdigit takes both


def test_a_path_that_is_not_utf8_prints(tmp_path: Path) -> None:
    folder = tmp_path / os.fsdecode(b"d\xff")
    assert shown_path(folder / "m.map") == f"{tmp_path}/d\\xff/m.map"
    shown_path(folder).encode("utf-8")  # what a message prints encodes, strictly
    folder.mkdir()
    (folder / "m.map").write_text("@\n", encoding="utf-8")
    assert read_text_file(folder / "m.map", "map file", 10) == "@\n"
    assert refusal(folder / "none.map").source == f"{tmp_path}/d\\xff/none.map"


def test_a_scenario_that_is_not_a_regular_file_is_refused_unread(tmp_path):
    from whsumo.config import load_scenario

    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file \\(a FIFO\\); a scenario file is one"):
        load_scenario(fifo)
    with pytest.raises(InputError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.toml")
    if Path("/dev/zero").exists():
        with pytest.raises(InputError, match="a character device"):
            load_scenario("/dev/zero")
