"""The compiled loop, the Python loop, the reference: interleaved walks in one process (not a
test).

Three modes of one walk: ``fast``, the default, runs the physics steps in the compiled loop
(``WalkerConfig.native``, :mod:`hexapod_env.walker.native`) and takes each solve step whose
warm QP step is accepted through the fast solve step (``WalkerConfig.fast``,
:mod:`hexapod_env.walker.fast`); ``python-loop`` takes the same fast solve steps from the
Python loop; ``python`` solves every step through the layers' Python APIs (the reference).
This VM's speed swings by up to 2× within minutes, more than the
differences measured here, so separate benchmark runs cannot show them: the script
interleaves short walks of the two modes in one process (the order rotates every round),
each round also timing a bare ``mj_step`` of the walking robot, and
reports per mode the median CPU time per physics step, its real-time factor and the per-round
speed-up over Python stepping.

Usage: python benchmarks/bench_compiled.py [--rounds 12] [--seconds 1] [--qp-every 1 4]
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
from common import write_json
from tqdm import tqdm

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

MODES = {
    "python": {"fast": False},
    "python-loop": {"fast": True, "native": False},
    "fast": {"fast": True},
}
"""The walker settings compared, by name."""


def cpu_us_per_step(mode: str, qp_every: int, seconds: float) -> float:
    """CPU time per physics step [µs] of the energy-QP tripod walk at 0.1 m/s, flat ground."""
    config = WalkerConfig(qp_every=qp_every, record=False, **MODES[mode])
    walker = Walker(PlannerConfig(speed=0.1), config)
    start = time.process_time()
    res = walker.run(seconds)
    if res.stop_reason:
        raise RuntimeError(f"the benchmark walk stopped: {res.stop_reason}")
    return (time.process_time() - start) / (res.duration / walker.dt) * 1e6


def bare_step_us(steps: int = 1000) -> float:
    """CPU time of one bare ``mj_step`` [µs] from a state of the walk (feet on the ground)."""
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    walker.advance(300)
    model, data = walker.model, walker.data
    start = time.process_time()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return (time.process_time() - start) / steps * 1e6


def summarise(rounds: list[dict], qp_every: int) -> dict:
    """Medians per mode and the per-round speed-up over Python stepping."""
    out = {
        "qp_every": qp_every,
        "median_bare_mj_step_us": statistics.median(r["bare"] for r in rounds),
    }
    for mode in MODES:
        us = statistics.median(r[mode] for r in rounds)
        speedups = sorted(r["python"] / r[mode] for r in rounds)
        q = statistics.quantiles(speedups, n=4)
        out[mode] = {
            "median_us_per_step": us,
            "realtime_factor": 1e3 / us,
            "bare_steps_per_step": statistics.median(r[mode] / r["bare"] for r in rounds),
            "median_speedup_over_python": statistics.median(speedups),
            "speedup_quartiles": [q[0], q[2]],
        }
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=12, help="rounds of one walk per mode")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated seconds per walk")
    parser.add_argument("--qp-every", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--out", default="benchmarks/results/compiled.json")
    args = parser.parse_args(argv)
    names = list(MODES)
    summaries = []
    for qp_every in args.qp_every:
        for mode in names:  # warm-up, untimed: compiled kernels, first imports
            cpu_us_per_step(mode, qp_every, 0.05)
        rounds = []
        for i in tqdm(range(args.rounds), desc=f"qp_every={qp_every}"):
            order = names[i % len(names) :] + names[: i % len(names)]
            row = {mode: cpu_us_per_step(mode, qp_every, args.seconds) for mode in order}
            row["bare"] = bare_step_us()
            rounds.append(row)
        summary = summarise(rounds, qp_every)
        summary["rounds"] = rounds
        summaries.append(summary)
        print(f"qp_every={qp_every}, bare mj_step {summary['median_bare_mj_step_us']:.1f} us:")
        for mode in names:
            s = summary[mode]
            print(
                f"  {mode:11s} {s['median_us_per_step']:6.1f} us/step  {s['realtime_factor']:5.1f}x"
                f" real time  {s['bare_steps_per_step']:.2f} bare steps  "
                f"{s['median_speedup_over_python']:.3f}x over python"
            )
    write_json(summaries, args.out, reference=True)


if __name__ == "__main__":
    main()
