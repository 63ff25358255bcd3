"""Where a physics step of the walk spends its time: each call the loop makes, timed (not a test).

Walks in the walker's Python loop (``WalkerConfig(native=False)``; the compiled loop makes
these calls in C++). Wraps MuJoCo's ``mj_step1`` / ``mj_step2`` / ``mj_fullM`` / ``mj_step`` as
the walker calls them, the fast solve kernel, the fast step's Python around it and the
meter-and-check kernel in timers, walks one simulated second of the tripod at 0.1 m/s with
the energy QP, and prints
the time per physics step of each part, of the whole step and of a bare ``mj_step`` from the
walk's own state. Each wrapper adds about 0.3 µs to the part it times.

Usage: python benchmarks/bench_step_parts.py [--qp-every 1] [--seconds 1]
"""

from __future__ import annotations

import argparse
import copy
import time
import types

import mujoco

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig, fast, loop

PARTS = ("mj_step1", "mj_step2", "mj_fullM", "mj_step")
"""MuJoCo's functions the loop calls, timed through a copy of the bindings' namespace."""


def timed(totals: dict, key: str, inner):
    """``inner`` wrapped to add its wall time [s] to ``totals[key]``."""
    totals[key] = 0.0

    def call(*args, **kwargs):
        start = time.perf_counter()
        result = inner(*args, **kwargs)
        totals[key] += time.perf_counter() - start
        return result

    return call


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--qp-every", type=int, default=1)
    parser.add_argument("--seconds", type=float, default=1.0)
    args = parser.parse_args(argv)
    totals: dict[str, float] = {}
    bindings = types.SimpleNamespace(**{n: getattr(mujoco, n) for n in dir(mujoco)})
    for name in PARTS:
        setattr(bindings, name, timed(totals, name, getattr(mujoco, name)))
    loop.mujoco = fast.mujoco = bindings
    fast.solve_kernel = timed(totals, "fast solve kernel", fast.solve_kernel)
    fast.FastSolve.solve = timed(
        totals, "fast step (state copy, mj_fullM, kernel)", fast.FastSolve.solve
    )
    loop.meter_and_check = timed(totals, "meter and check", loop.meter_and_check)
    walker = Walker(
        PlannerConfig(speed=0.1), WalkerConfig(record=False, qp_every=args.qp_every, native=False)
    )
    walker.run(0.3)  # compile and warm up
    totals.update(dict.fromkeys(totals, 0.0))
    n = walker.steps_until(walker.time + args.seconds)
    start = time.perf_counter()
    walker.advance(n)
    total = time.perf_counter() - start
    twin = copy.deepcopy(walker.data)
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(walker.model, twin)
    bare = time.perf_counter() - start
    print(f"qp_every={args.qp_every}: {n} steps, {walker.status_counts}")
    print(f"  whole step          {total / n * 1e6:6.1f} us  ({total / bare:.2f} bare mj_steps)")
    print(f"  bare mj_step        {bare / n * 1e6:6.1f} us")
    for key, value in totals.items():
        print(f"  {key:28s} {value / n * 1e6:6.1f} us per physics step")
    inside = ("fast solve kernel", "mj_fullM")  # both timed within the fast step too
    accounted = sum(value for key, value in totals.items() if key not in inside)
    print(f"  the rest (Python)   {(total - accounted) / n * 1e6:6.1f} us")


if __name__ == "__main__":
    main()
