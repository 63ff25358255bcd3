"""Closed-loop speed: simulated seconds per wall-clock second, per controller (not a test).

Runs the tripod walk at 0.1 m/s on flat ground for each controller, with the optimiser every
physics step and every 4th step, in one process (one core), and writes a JSON table. A short
untimed walk per controller first pays the one-time costs of the process (loading compiled
kernels, first imports), which would otherwise land in whichever walk comes first.

Usage: python benchmarks/bench_walker.py [--seconds 5] [--out benchmarks/results/walker.json]
"""

from __future__ import annotations

import argparse
import time

from common import write_json
from tqdm import tqdm

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig


def measure(controller: str, qp_every: int, seconds: float, dynamics: str = "mujoco") -> dict:
    walker = Walker(
        PlannerConfig(speed=0.1),
        WalkerConfig(controller=controller, qp_every=qp_every, dynamics=dynamics, record=False),
    )
    start = time.perf_counter()
    res = walker.run(seconds)
    wall = time.perf_counter() - start
    return {
        "controller": controller,
        "qp_every": qp_every,
        "dynamics": dynamics,
        "simulated_s": res.duration,
        "wall_s": wall,
        "realtime_factor": res.duration / wall,
        "us_per_step": wall / (res.duration / walker.dt) * 1e6,
        "stop_reason": res.stop_reason,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    parser.add_argument("--out", default="benchmarks/results/walker.json")
    args = parser.parse_args(argv)
    runs = [(c, q, "mujoco") for c in ("energy", "torque", "pinv", "pd") for q in (1, 4)]
    runs += [("energy", 1, "pinocchio"), ("energy", 4, "pinocchio")]
    for c, q, dyn in runs:  # warm-up, untimed
        measure(c, q, 0.02, dyn)
    rows = [measure(c, q, args.seconds, dyn) for c, q, dyn in tqdm(runs, desc="walks")]
    print(
        f"{'controller':10s} {'dynamics':10s} {'qp_every':>8s} {'x real time':>11s} {'us/step':>8s}"
    )
    for r in rows:
        print(
            f"{r['controller']:10s} {r['dynamics']:10s} {r['qp_every']:8d}"
            f" {r['realtime_factor']:11.2f} {r['us_per_step']:8.1f} {r['stop_reason']}"
        )
    write_json(rows, args.out, reference=True)


if __name__ == "__main__":
    main()
