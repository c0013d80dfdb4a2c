"""Benchmark: what the whsumo controller costs on top of SUMO, and how fast a run goes.

For the paper scenario (1008 robots, frequency 5, level 1) and the same warehouse scaled to
4032 robots on the 4x floor (as in bench_planner.py), in one process:

1. co-simulation: `--steps` control steps of the SUMO engine (plan, command, SUMO, observe),
   wall time measured, every command SUMO received recorded;
2. replay: a fresh SUMO on the same export, given the recorded commands at the same steps and
   nothing else (no planning, no state reads): SUMO alone moving the same fleet along the same
   routes and authorities. The final positions are compared, so the replay is the same motion.

Printed: both wall times, their ratio (controller overhead = co-simulation / SUMO alone), the
real-time factor (simulated seconds per wall second) of the co-simulation, and where the
co-simulation's time went (planning, SUMO stepping, state reads, commands).

    python tools/bench_cosim.py [--steps 600] [--sizes 1008,4032] [--step-length 0.25]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from bench_planner import scaled  # noqa: E402

from whsumo.api import simulation  # noqa: E402
from whsumo.sim import SumoSim  # noqa: E402


class _Timed:
    """Wraps a SumoSim's stepping and bulk reads with a stopwatch each."""

    def __init__(self, sim: SumoSim) -> None:
        self.sumo_s = self.read_s = 0.0
        step, read = sim.step, sim.read_states

        def timed_step(*a, **k):
            t = time.perf_counter()
            out = step(*a, **k)
            self.sumo_s += time.perf_counter() - t
            return out

        def timed_read(*a, **k):
            t = time.perf_counter()
            out = read(*a, **k)
            self.read_s += time.perf_counter() - t
            return out

        sim.step, sim.read_states = timed_step, timed_read


def measure(robots: int, steps: int, step_length: float, workdir: Path) -> dict:
    scenario = scaled(robots)
    scenario = scenario.with_overrides(sim={"step_length_s": step_length})
    out = workdir / f"paper{robots}"
    with simulation(scenario, "sumo", out_dir=out) as run:
        sumo = run.world.sim
        timed = _Timed(sumo)
        sumo.recording = []
        started = time.perf_counter()
        cal = 0.0
        for _ in range(steps):
            cal += run.step().cal_time
        cosim_wall = time.perf_counter() - started
        recording = sumo.recording
        final = sumo.read_states()
        safety = run.world.safety()
        finished = run.controller.board.finished
        moving = int(sum(1 for s in run.controller.fleet.state if s.value != "idle"))
    with SumoSim(out / "sumo") as sim:
        started = time.perf_counter()
        sim.replay(recording, steps)
        replay_wall = time.perf_counter() - started
        again = sim.read_states()
    same = bool(np.array_equal(final.lane, again.lane) and np.allclose(final.pos, again.pos))
    simulated = steps * scenario.sim.control_step_s
    return {
        "robots": robots,
        "steps": steps,
        "cosim": cosim_wall,
        "replay": replay_wall,
        "ratio": cosim_wall / replay_wall,
        "rtf": simulated / cosim_wall,
        "controller": cal,
        "sumo": timed.sumo_s,
        "reads": timed.read_s,
        "commands": len(recording),
        "same": same,
        "finished": finished,
        "busy": moving,
        **safety,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--sizes", default="1008,4032")
    parser.add_argument("--step-length", type=float, default=0.25)
    args = parser.parse_args(argv)
    print(
        f"SUMO engine, frequency 5 per 1008 robots, level 1, {args.steps} control steps of "
        f"1 s, SUMO step {args.step_length:g} s"
    )
    print(
        f"{'robots':>7} {'co-sim s':>9} {'SUMO alone s':>13} {'ratio':>6} {'RTF':>6} "
        f"{'ctrl s':>7} {'SUMO s':>7} {'reads s':>8} {'cmds s':>7} {'commands':>9} {'same':>5} "
        f"{'done':>5} {'busy':>5} {'coll':>5}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for robots in (int(s) for s in args.sizes.split(",")):
            r = measure(robots, args.steps, args.step_length, Path(tmp))
            print(
                f"{r['robots']:>7} {r['cosim']:>9.1f} {r['replay']:>13.1f} "
                f"{r['ratio']:>6.2f} {r['rtf']:>6.1f} {r['controller']:>7.1f} "
                f"{r['sumo']:>7.1f} {r['reads']:>8.1f} "
                f"{r['cosim'] - r['controller'] - r['sumo'] - r['reads']:>7.1f} "
                f"{r['commands']:>9} "
                f"{'yes' if r['same'] else 'NO':>5} {r['finished']:>5} {r['busy']:>5} "
                f"{r['collisions']:>5}",
                flush=True,
            )
    print(
        "ratio = co-simulation wall / SUMO-alone replay wall (controller overhead); "
        "RTF = simulated s / wall s of the co-simulation; ctrl = planning, SUMO = stepping, "
        "reads = bulk state reads, cmds = turning plans into SUMO commands"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
