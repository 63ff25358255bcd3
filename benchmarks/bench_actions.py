"""Env throughput under zero and random actions, gait and body env, interleaved (not a test).

Training sends random-looking actions, not the zero action the other env benchmarks use. Each
round times one short episode per (env id, action kind, ``qp_every``) in one process, in an
order that rotates every round, and reports per case the median simulated seconds per CPU
second and the ratio of the zero action's speed to the random actions' (1.0: random actions
cost no more), with the share of solves that left the warm QP step for DAQP and, under random
actions, the share that ended in a fallback (relaxed QP, pseudo-inverse, swing torque limit).

Usage: python benchmarks/bench_actions.py [--rounds 6] [--steps-gait 4] [--steps-body 40]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
from common import write_json
from tqdm import tqdm

import hexapod_env

CASES = [
    (env_id, kind, qp_every)
    for env_id in (hexapod_env.GAIT_V1_ENV_ID, hexapod_env.BODY_ENV_ID)
    for qp_every in (1, 4)
    for kind in ("zero", "random")
]


def episode(env_id: str, kind: str, qp_every: int, steps: int, seed: int) -> dict:
    """Simulated s per CPU s of ``steps`` env steps at 0.1 m/s on flat ground."""
    env = gym.make(env_id, speed=0.1, qp_every=qp_every, disable_env_checker=True)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    walker = env.unwrapped.walker
    start_sim, start = walker.time, time.process_time()
    for _ in range(steps):
        shape = env.action_space.shape
        a = np.zeros(shape, np.float32) if kind == "zero" else rng.uniform(-1, 1, shape)
        _, _, terminated, truncated, _ = env.step(a.astype(np.float32))
        if terminated or truncated:
            break
    cpu = time.process_time() - start
    counts = walker.status_counts
    solves = sum(n for s, n in counts.items() if s != "held")
    fallbacks = sum(n for s, n in counts.items() if s.startswith("fallback"))
    warm = walker.controller.backend.warm_hits if hasattr(walker.controller, "backend") else 0
    env.close()
    return {
        "sim_per_cpu": (walker.time - start_sim) / cpu,
        "daqp_share": 1.0 - warm / solves if solves else 0.0,
        "fallback_share": fallbacks / solves if solves else 0.0,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--steps-gait", type=int, default=4, help="env steps, gait env")
    parser.add_argument("--steps-body", type=int, default=40, help="env steps, body env")
    parser.add_argument("--out", default="benchmarks/results/actions.json")
    args = parser.parse_args(argv)

    def steps(env_id):
        return args.steps_gait if env_id == hexapod_env.GAIT_V1_ENV_ID else args.steps_body

    for case in CASES:  # warm-up: compiled kernels, first imports
        episode(*case, 1, 0)
    rows = {case: [] for case in CASES}
    for r in tqdm(range(args.rounds), desc="rounds"):
        order = CASES[r % len(CASES) :] + CASES[: r % len(CASES)]
        for case in order:
            env_id, kind, qp_every = case
            rows[case].append(episode(env_id, kind, qp_every, steps(env_id), seed=r))
    out = []
    for env_id in (hexapod_env.GAIT_V1_ENV_ID, hexapod_env.BODY_ENV_ID):
        for qp_every in (1, 4):
            zero, rand = rows[(env_id, "zero", qp_every)], rows[(env_id, "random", qp_every)]
            z = statistics.median(x["sim_per_cpu"] for x in zero)
            q = statistics.median(x["sim_per_cpu"] for x in rand)
            ratio = statistics.median(
                a["sim_per_cpu"] / b["sim_per_cpu"] for a, b in zip(zero, rand, strict=True)
            )
            row = {
                "env_id": env_id,
                "qp_every": qp_every,
                "zero_sim_s_per_cpu_s": z,
                "random_sim_s_per_cpu_s": q,
                "random_cost_over_zero": ratio,
                "zero_daqp_share": statistics.median(x["daqp_share"] for x in zero),
                "random_daqp_share": statistics.median(x["daqp_share"] for x in rand),
                "random_fallback_share": statistics.median(x["fallback_share"] for x in rand),
            }
            out.append(row)
            print(
                f"{env_id} qp_every={qp_every}: zero {z:5.1f}x, random {q:5.1f}x real time "
                f"per CPU, random costs {ratio:.2f}x; DAQP on {row['zero_daqp_share']:.1%} / "
                f"{row['random_daqp_share']:.1%} of solves; random: fallbacks on "
                f"{row['random_fallback_share']:.1%}"
            )
    write_json(out, args.out, reference=True)


if __name__ == "__main__":
    main()
