"""A test that starts SUMO must say so with the `sumo` marker, or it fails.

`-m "not sumo"` (and the fast lane, `-m "not slow"`) are only true if the marker is. This
plugin watches the two ways a test starts SUMO in its own process: libsumo's or traci's
`start`, and a `sumo`, `sumo-gui` or `netconvert` process (seen through Python's audit hook
for `subprocess.Popen`). A test whose setup or body did either without the marker fails,
naming what it started; so does a test using a fixture whose setup started SUMO, even when
an earlier test set that fixture up. SUMO started by a child Python process (`python -m
whsumo.cli run`) is not seen; such tests are marked by hand. tests/conftest.py installs the
hooks.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

import pytest

SUMO_PROGRAMS = frozenset({"sumo", "sumo-gui", "netconvert"})

_started: list[str] = []  # what the running test phase started, in order


def _audit(event: str, args: tuple) -> None:
    if event != "subprocess.Popen":
        return
    executable, argv = args[0], args[1]
    if executable is None:
        if isinstance(argv, str | bytes | os.PathLike):
            argv = os.fsdecode(argv).split()
        executable = argv[0] if argv else ""
    program = Path(os.fsdecode(executable)).name
    if program.removesuffix(".exe") in SUMO_PROGRAMS:
        _started.append(program)


def _watch(module_name: str) -> None:
    """Record every `start` of the SUMO client library `module_name`."""
    module = __import__(module_name)
    original = module.start

    @functools.wraps(original)
    def start(*args, **kwargs):
        _started.append(f"{module_name}.start")
        return original(*args, **kwargs)

    module.start = start


_watching = False


def pytest_configure(config) -> None:
    global _watching
    if not _watching:  # an audit hook cannot be removed: one per process
        sys.addaudithook(_audit)
        _watch("libsumo")
        _watch("traci")
        _watching = True


_sumo_fixtures: set[str] = set()  # fixtures whose setup started SUMO (module-scoped ones too)


@pytest.hookimpl(wrapper=True)
def pytest_fixture_setup(fixturedef, request):
    before = len(_started)
    try:
        return (yield)
    finally:
        if len(_started) > before:
            _sumo_fixtures.add(fixturedef.argname)


def _phase(item: pytest.Item):
    _started.clear()
    try:
        return (yield)
    finally:
        started, _started[:] = list(_started), []
        # a test on a module-scoped SUMO fixture needs SUMO even when another set it up
        started += [f"fixture {name}" for name in sorted(_sumo_fixtures & set(item.fixturenames))]
        if started and item.get_closest_marker("sumo") is None:
            pytest.fail(
                f"{item.nodeid} started SUMO ({', '.join(sorted(set(started)))}) without the "
                "sumo marker: add @pytest.mark.sumo (or pytestmark = pytest.mark.sumo)",
                pytrace=False,
            )


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item):
    return (yield from _phase(item))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item):
    return (yield from _phase(item))
