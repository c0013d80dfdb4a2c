"""`whsumo view` and `whsumo replay`: watching a run after it ran.

`view RUN_DIR` writes RUN_DIR/view.html, a self-contained page that plays the run's
trajectory.npz in a browser (a sweep folder: a page for every run that kept its trajectory).
`replay RUN_DIR` drives SUMO through a SUMO run again from the commands it gave, headless (and
checks every robot ends where the run left it) or in sumo-gui (`--gui`, from `--from` on, at
`--speed`; `--snapshot` saves one picture and stops there), with a progress bar on a terminal.
"""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path

from whsumo.cli.progress import replay_bar
from whsumo.config import SNAPSHOT_SIZE
from whsumo.errors import InputError


def add_parsers(sub) -> None:
    """Register `whsumo view` and `whsumo replay`."""
    view = sub.add_parser(
        "view",
        help="write RUN_DIR/view.html: the run played in a browser (one file, no server needed)",
        description="Write a self-contained page (view.html) that plays a run: the floor to "
        "scale, the robots coloured by state, a time slider, the sector heat, a robot picker. "
        "For a sweep folder, a page for every run that kept its trajectory (--keep "
        "trajectories).",
    )
    view.add_argument("directory", help="a `whsumo run` folder (or a sweep folder)")
    view.add_argument(
        "--out",
        metavar="FILE.html",
        help="write the page here instead of DIRECTORY/view.html (for a run folder one "
        "cannot write into)",
    )
    view.set_defaults(handler=_cmd_view)

    play = sub.add_parser(
        "replay",
        help="drive SUMO through a SUMO run again, headless (checked) or in sumo-gui",
        description="Re-drive SUMO from the commands a SUMO run gave, so the run can be "
        "watched in sumo-gui long after it ran; without --gui, check that every robot ends "
        "where the run left it.",
    )
    play.add_argument("directory", help="a `whsumo run --engine sumo` folder")
    play.add_argument("--gui", action="store_true", help="watch it in sumo-gui (needs a display)")
    play.add_argument(
        "--from",
        dest="from_step",
        type=int,
        metavar="T",
        help="with --gui: go as fast as SUMO can up to control step T, watch from there",
    )
    play.add_argument(
        "--speed",
        type=float,
        metavar="X",
        help="with --gui: X simulated seconds per wall second (default: as fast as it draws)",
    )
    play.add_argument(
        "--snapshot",
        metavar="FILE.png",
        help="with --gui: save sumo-gui's view at step T as a picture, and stop there",
    )
    play.add_argument(
        "--snapshot-size",
        type=_size,
        metavar="WxH",
        help=f"the picture's size in pixels (default {SNAPSHOT_SIZE[0]}x{SNAPSHOT_SIZE[1]})",
    )
    play.add_argument("--quiet", action="store_true", help="no progress bar")
    play.set_defaults(handler=_cmd_replay)


def _size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT in pixels, e.g. 1600x1000; argparse reports anything else in one line."""
    width, sep, height = text.lower().partition("x")
    if not (sep and width.isdigit() and height.isdigit()):
        raise argparse.ArgumentTypeError(f"must be WIDTHxHEIGHT in pixels, got {text!r}")
    return int(width), int(height)


def _cmd_view(args: argparse.Namespace) -> int:
    from whsumo.metrics.trajectory import TRAJECTORY_FILE

    directory = Path(args.directory)
    if not directory.is_dir():
        raise InputError(str(directory), "", "no such folder")
    if (directory / TRAJECTORY_FILE).is_file():
        page = _view(directory, args.out)
        print(f"view: {page} (open it in a browser; it needs no network and no server)")
        return 0
    runs = sorted(p.parent for p in (directory / "runs").glob(f"*/{TRAJECTORY_FILE}"))
    if not runs:
        raise InputError(
            str(directory),
            "",
            f"has no {TRAJECTORY_FILE}: a run made with "
            "--no-trajectory, or a sweep without --keep trajectories",
        )
    if args.out is not None:
        raise InputError("--out", "", "names one page: give it with a run folder, not a sweep")
    for run_dir in runs:
        _view(run_dir)
    print(
        f"view: {len(runs)} pages, {runs[0] / 'view.html'} and the rest (whsumo report "
        f"{directory} links them)"
    )
    return 0


def _view(run_dir: Path, out: str | None = None) -> Path:
    """view.html of one run; a damaged trajectory file or a folder the page cannot be written
    into is bad input, each said as what it is, not a traceback."""
    from whsumo.metrics.trajectory import TRAJECTORY_FILE
    from whsumo.metrics.viewer import VIEW_FILE, read_for_viewer, write_viewer

    page = Path(out) if out is not None else run_dir / VIEW_FILE
    source = run_dir / TRAJECTORY_FILE
    try:
        trajectory = read_for_viewer(source)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(str(source), "", f"cannot be read: {exc}") from None
    try:
        return write_viewer(run_dir, page, trajectory=trajectory)
    except OSError as exc:
        raise InputError(
            str(page),
            "",
            f"cannot be written ({exc.strerror or exc}): write the page elsewhere with "
            "--out FILE.html",
        ) from None


def _cmd_replay(args: argparse.Namespace) -> int:
    from whsumo.api import replay

    update, close = replay_bar(args.quiet)
    try:
        result = replay(
            args.directory,
            gui=args.gui,
            from_step=args.from_step,
            speed=args.speed,
            snapshot=args.snapshot,
            snapshot_size=args.snapshot_size,
            progress=update,
        )
    finally:
        close()
    if result.snapshot is not None:
        print(
            f"replay: step {result.steps - 1} of {args.directory} in sumo-gui saved to "
            f"{result.snapshot}"
        )
        return 0
    verdict = (
        "every robot ended where the run left it"
        if result.identical
        else f"{result.robots - result.same} of {result.robots} robots ended ELSEWHERE than "
        "in the run"
    )
    print(
        f"replay: {result.steps} steps of {args.directory} in {result.seconds:.1f} s; "
        f"{verdict} ({result.same}/{result.robots})"
    )
    return 0 if result.identical else 1
