"""Helpers of the tests that keep the docs true: what a page shows as console output."""

from __future__ import annotations

from pathlib import Path


def console_block(page: Path) -> list[str]:
    """The lines of the first ```console block of a Markdown page."""
    return page.read_text().split("```console\n", 1)[1].split("```", 1)[0].splitlines()
