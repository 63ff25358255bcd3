"""Held steps compiled or stepped from Python: paired walks in one process (not a test).

The walker runs the held steps between two optimiser solves (``qp_every`` > 1) in one compiled
call each (``WalkerConfig.compiled_held``). This VM's speed swings by up to 1.8× within
minutes, more than the difference measured here, so separate benchmark runs cannot show it:
the script alternates short walks with and without the compiled held steps in one process
(the order flips every pair) and reports the per-pair ratio of the CPU time per physics step.

Usage: python benchmarks/bench_held_steps.py [--pairs 20] [--seconds 1] [--qp-every 4]
"""

from __future__ import annotations

import argparse
import statistics
import time

from common import write_json
from tqdm import tqdm

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig


def cpu_us_per_step(compiled: bool, qp_every: int, seconds: float) -> float:
    """CPU time per physics step [µs] of a tripod walk at 0.1 m/s on flat ground."""
    config = WalkerConfig(qp_every=qp_every, record=False, compiled_held=compiled)
    walker = Walker(PlannerConfig(speed=0.1), config)
    start = time.process_time()
    res = walker.run(seconds)
    if res.stop_reason:
        raise RuntimeError(f"the benchmark walk stopped: {res.stop_reason}")
    return (time.process_time() - start) / (res.duration / walker.dt) * 1e6


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20, help="alternating pairs of walks")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated seconds per walk")
    parser.add_argument("--qp-every", type=int, default=4)
    parser.add_argument("--out", default="benchmarks/results/held_steps.json")
    args = parser.parse_args(argv)
    for compiled in (True, False):  # warm-up, untimed: compiled kernels, first imports
        cpu_us_per_step(compiled, args.qp_every, 0.05)
    pairs = []
    for i in tqdm(range(args.pairs), desc="pairs"):
        order = (True, False) if i % 2 == 0 else (False, True)
        times = {c: cpu_us_per_step(c, args.qp_every, args.seconds) for c in order}
        pairs.append({"compiled_us": times[True], "python_us": times[False]})
    ratios = sorted(p["python_us"] / p["compiled_us"] for p in pairs)
    quartiles = statistics.quantiles(ratios, n=4)
    summary = {
        "qp_every": args.qp_every,
        "seconds_per_walk": args.seconds,
        "median_compiled_us": statistics.median(p["compiled_us"] for p in pairs),
        "median_python_us": statistics.median(p["python_us"] for p in pairs),
        "median_speedup": statistics.median(ratios),
        "speedup_quartiles": [quartiles[0], quartiles[2]],
        "pairs": pairs,
    }
    print(
        f"qp_every={args.qp_every}: compiled held steps {summary['median_compiled_us']:.1f} us "
        f"per physics step, from Python {summary['median_python_us']:.1f} us; per pair "
        f"{summary['median_speedup']:.3f}x faster (quartiles {quartiles[0]:.3f}-{quartiles[2]:.3f})"
    )
    write_json(summary, args.out, reference=True)


if __name__ == "__main__":
    main()
