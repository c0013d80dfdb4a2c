"""Benchmark: what the whsumo controller costs on top of SUMO, and how fast a run goes.

For the paper warehouse (1008 robots, frequency 5, level 1) and the same warehouse scaled with
the fleet (floor area, station blocks and task frequency proportional), each size in a fresh
process:

1. co-simulation: `--steps` control steps of the SUMO engine (plan, command, SUMO, observe),
   wall time measured, every command SUMO received recorded;
2. replay: a fresh SUMO on the same export, given the recorded commands at the same steps and
   nothing else (no planning, no state reads): SUMO alone moving the same fleet along the same
   routes and authorities. The final positions are compared (`same`): SUMO's getters are not
   always free of effects on what it does next, so now and then a replay without the reads
   ends elsewhere (once so far, at 10,080 robots); `whsumo replay` reads as the run did.

Printed per size: both wall times, their ratio (controller overhead = co-simulation / SUMO
alone), the real-time factor (simulated seconds per wall second), the per-step split (planning
= the controller's plan and update, commands = turning plans into SUMO commands, reads = bulk
state reads and observation, SUMO = stepping), peak memory; then the cost exponent b of the
controller's time per step (planning + commands + reads) ~ robots**b, fitted over the sizes.
With `--profile N`, N more steps per size run under cProfile (after the timed ones, so they do
not count) and the top functions by own time are printed.

    python tools/bench_cosim.py [--steps 600] [--sizes 1008,2016,4032,10080] [--step-length 0.25]
                                [--planner-workers N] [--profile N]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchhelp import exponent, in_fresh_process, peak_memory_mib, scaled  # noqa: E402

from whsumo.api import simulation  # noqa: E402
from whsumo.sim import SumoSim  # noqa: E402


def measure(robots: int, steps: int, step_length: float, workers: int, profile: int = 0) -> dict:
    """One size: the co-simulation, then SUMO alone replaying its commands (and, with
    `profile`, that many more steps under cProfile)."""
    scenario = scaled(robots).with_overrides(sim={"step_length_s": step_length})
    # (a whsumo from before the world timed itself, or had planning processes, still measures)
    extra = {"planner_workers": workers} if workers > 1 else {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        started = time.perf_counter()
        with simulation(scenario, "sumo", out_dir=out, **extra) as run:
            ready = time.perf_counter() - started  # floor, export, SUMO load, world
            sumo = run.world.sim
            timed = None if hasattr(run.world, "timing") else _Timed(sumo)
            sumo.recording = []
            started = time.perf_counter()
            planning = 0.0
            for _ in range(steps):
                planning += run.step().cal_time
            cosim = time.perf_counter() - started
            recording, final = sumo.recording, sumo.read_states()
            timing = dict(run.world.timing) if timed is None else timed.split(cosim, planning)
            safety = run.world.safety()
            finished = run.books.board.finished
            peak = peak_memory_mib()  # before profiling, which keeps its own tables
            top = _profiled(run, profile) if profile else ""
        with SumoSim(out / "sumo") as alone:
            started = time.perf_counter()
            alone.replay(recording, steps)
            replay = time.perf_counter() - started
            again = alone.read_states()
    same = bool(np.array_equal(final.lane, again.lane) and np.allclose(final.pos, again.pos))
    per = 1000.0 / steps
    return {
        "robots": robots,
        "steps": steps,
        "ready_s": ready,
        "cosim_s": cosim,
        "replay_s": replay,
        "ratio": cosim / replay,
        "rtf": steps / cosim,
        "planning_ms": planning * per,
        "commands_ms": timing["commands"] * per,
        "reads_ms": timing["reads"] * per,
        "sumo_ms": timing["sumo"] * per,
        "controller_ms": (planning + timing["commands"] + timing["reads"]) * per,
        "peak_mib": peak,
        "same": same,
        "finished": finished,
        "commands": len(recording),
        "profile": top,
        **safety,
    }


def _profiled(run, steps: int, rows: int = 25) -> str:
    """`steps` more control steps under cProfile: the top functions by own time."""
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(steps):
        run.step()
    profiler.disable()
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).strip_dirs().sort_stats("tottime").print_stats(rows)
    body = text.getvalue()
    return f"profile of {steps} steps:" + body[body.find("\n   ncalls") :]


class _Timed:
    """A stopwatch around a SumoSim's stepping and bulk reads (for a whsumo whose SUMO world
    does not time itself); commands are what is left of the world's time."""

    def __init__(self, sim: SumoSim) -> None:
        self.sumo = self.reads = 0.0
        step, read = sim.step, sim.read_states

        def timed_step(*a, **k):
            t = time.perf_counter()
            out = step(*a, **k)
            self.sumo += time.perf_counter() - t
            return out

        def timed_read(*a, **k):
            t = time.perf_counter()
            out = read(*a, **k)
            self.reads += time.perf_counter() - t
            return out

        sim.step, sim.read_states = timed_step, timed_read

    def split(self, cosim: float, planning: float) -> dict[str, float]:
        return {
            "sumo": self.sumo,
            "reads": self.reads,
            "commands": cosim - planning - self.sumo - self.reads,
        }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--sizes", default="1008,4032")
    parser.add_argument("--step-length", type=float, default=0.25)
    parser.add_argument("--planner-workers", type=int, default=1)
    parser.add_argument("--profile", type=int, default=0, metavar="N")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # a size, in this process
    args = parser.parse_args(argv)
    if args.one is not None:
        result = measure(args.one, args.steps, args.step_length, args.planner_workers, args.profile)
        print(json.dumps(result))
        return 0
    sizes = [int(s) for s in args.sizes.split(",")]
    print(
        f"SUMO engine, frequency 5 per 1008 robots, level 1, {args.steps} control steps of "
        f"1 s, SUMO step {args.step_length:g} s, {args.planner_workers} planning process(es)"
    )
    print(
        f"{'robots':>7} {'co-sim s':>9} {'alone s':>8} {'ratio':>6} {'RTF':>6} "
        f"{'plan ms':>8} {'cmds ms':>8} {'reads ms':>9} {'SUMO ms':>8} {'ctrl ms':>8} "
        f"{'peak MiB':>9} {'ready s':>8} {'same':>5} {'done':>6} {'coll':>5}"
    )
    rows = []
    extra = [
        "--steps",
        str(args.steps),
        "--step-length",
        str(args.step_length),
        "--planner-workers",
        str(args.planner_workers),
        "--profile",
        str(args.profile),
    ]
    for robots in sizes:
        r = in_fresh_process(Path(__file__), robots, extra)
        rows.append(r)
        print(
            f"{r['robots']:>7} {r['cosim_s']:>9.1f} {r['replay_s']:>8.1f} {r['ratio']:>6.2f} "
            f"{r['rtf']:>6.1f} {r['planning_ms']:>8.1f} {r['commands_ms']:>8.1f} "
            f"{r['reads_ms']:>9.1f} {r['sumo_ms']:>8.1f} {r['controller_ms']:>8.1f} "
            f"{r['peak_mib']:>9.0f} {r['ready_s']:>8.1f} {'yes' if r['same'] else 'NO':>5} "
            f"{r['finished']:>6} {r['collisions']:>5}",
            flush=True,
        )
    print(
        "ratio = co-simulation wall / SUMO-alone replay wall; RTF = simulated s / wall s; "
        "per step: plan = controller (plan + update), cmds = plans -> SUMO commands, reads = "
        "bulk read + observation, SUMO = stepping; ctrl = plan + cmds + reads; ready = floor, "
        "export, SUMO load"
    )
    if len(rows) > 2:
        b = exponent([r["robots"] for r in rows], [r["controller_ms"] for r in rows])
        s = exponent([r["robots"] for r in rows], [r["sumo_ms"] for r in rows])
        print(
            f"cost exponent (controller ms/step ~ robots^b) over {len(rows)} sizes: b = {b:.2f}"
            f" (SUMO stepping: {s:.2f})"
        )
    for r in rows:
        if r.get("profile"):
            print(f"\n{r['robots']} robots, {r['profile']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
