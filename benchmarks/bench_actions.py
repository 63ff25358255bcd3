"""Env throughput under zero and random actions, gait and body env, interleaved (not a test).

Training sends random-looking actions, not the zero action the other env benchmarks use. Each
round times one short episode per (env id, action kind, ``qp_every``) in one process, in an
order that rotates every round, and reports per case the median simulated seconds per CPU
second and the ratio of the zero action's speed to the random actions' (the median of the
rounds' ratios; 1.0: random actions cost no more), with the share of solves that the warm QP
step did not answer (DAQP, or a fallback that skips it: the normal-floor check) and, under
random actions, the share that ended in a fallback (relaxed QP, pseudo-inverse, swing torque limit).

``--fallbacks`` instead walks one seeded random-action body-env episode step by step and
reports, per solver status, the planned trunk acceleration along the terrain normal and the
planned angular acceleration: whether the fallbacks are infeasible QPs (a trunk pulled down
faster than gravity) or a defect. Each case also reports the env's own work (observation,
reward, planning and checks around the walk: the CPU time outside ``Walker.advance``) per
physics step under the zero action.

Usage: python benchmarks/bench_actions.py [--rounds 6] [--steps-gait 4] [--steps-body 40]
       python benchmarks/bench_actions.py --fallbacks [--steps-body 40]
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
from hexapod_env.envs.body import ACTION_PERIOD, BODY_ACTIONS
from hexapod_env.envs.ranges import map_action

ENV_IDS = (hexapod_env.GAIT_V1_ENV_ID, hexapod_env.BODY_ENV_ID, hexapod_env.BODY_V1_ENV_ID)
"""The envs timed: the gait env and both body envs."""

CASES = [
    (env_id, kind, qp_every)
    for env_id in ENV_IDS
    for qp_every in (1, 4)
    for kind in ("zero", "random")
]


def episode(env_id: str, kind: str, qp_every: int, steps: int, seed: int) -> dict:
    """Simulated s per CPU s of ``steps`` env steps at 0.1 m/s on flat ground, the shares
    of solves off the warm step and in a fallback, and the env's own CPU time outside
    ``Walker.advance`` per physics step [µs] (``env_us_per_step``)."""
    env = gym.make(env_id, speed=0.1, qp_every=qp_every, disable_env_checker=True)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    walker = env.unwrapped.walker
    walked, advance = 0.0, walker.advance

    def timed_advance(n: int) -> bool:
        """``Walker.advance``, adding its CPU time [s] to ``walked`` (the walk's own time,
        apart from the env's work around it)."""
        nonlocal walked
        begin = time.process_time()
        try:
            return advance(n)
        finally:
            walked += time.process_time() - begin

    walker.advance = timed_advance
    start_sim, start = walker.time, time.process_time()
    for _ in range(steps):
        shape = env.action_space.shape
        a = np.zeros(shape, np.float32) if kind == "zero" else rng.uniform(-1, 1, shape)
        _, _, terminated, truncated, _ = env.step(a.astype(np.float32))
        if terminated or truncated:
            break
    cpu = time.process_time() - start
    physics_steps = max(round((walker.time - start_sim) / walker.dt), 1)
    counts = walker.status_counts
    solves = sum(n for s, n in counts.items() if s != "held")
    fallbacks = sum(n for s, n in counts.items() if s.startswith("fallback"))
    warm = walker.controller.backend.warm_hits if hasattr(walker.controller, "backend") else 0
    env.close()
    return {
        "sim_per_cpu": (walker.time - start_sim) / cpu,
        "env_us_per_step": (cpu - walked) / physics_steps * 1e6,
        "off_warm_share": 1.0 - warm / solves if solves else 0.0,
        "fallback_share": fallbacks / solves if solves else 0.0,
    }


def fallback_accelerations(steps: int, seed: int = 1) -> None:
    """Planned trunk accelerations on each solve step of a random-action body episode, by
    status (the walker stepped one physics step at a time under the env's modulator)."""
    env = gym.make(hexapod_env.BODY_ENV_ID, speed=0.1, qp_every=1, disable_env_checker=True)
    env.reset(seed=seed)
    body, rng = env.unwrapped, np.random.default_rng(seed)
    walker = body.walker
    rows: dict[str, list] = {}
    for k in range(steps):
        values = map_action(BODY_ACTIONS, rng.uniform(-1, 1, len(BODY_ACTIONS)))
        body.modulator.set_target(walker.time, np.array([values[a.name] for a in BODY_ACTIONS]))
        for _ in range(walker.steps_until((k + 1) * ACTION_PERIOD)):
            before = dict(walker.status_counts)
            if not walker.step():
                break
            status = next(s for s, n in walker.status_counts.items() if n != before.get(s, 0))
            if status != "held":
                plan = walker.last_plan
                normal = float(plan.body_acceleration @ walker.normal)
                angular = float(np.linalg.norm(plan.body_angular_acceleration))
                rows.setdefault(status, []).append((normal, angular))
    env.close()
    g = 9.81
    for status, values in sorted(rows.items()):
        a = np.array(values)
        print(
            f"{status:22s} {len(a):5d} steps: trunk acceleration along the normal "
            f"{a[:, 0].min():6.1f} / {np.median(a[:, 0]):6.1f} / {a[:, 0].max():6.1f} m/s^2 "
            f"(min / median / max), below -g on {np.mean(a[:, 0] < -g):.0%}; angular "
            f"{np.median(a[:, 1]):5.1f} / {a[:, 1].max():5.1f} rad/s^2 (median / max)"
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--steps-gait", type=int, default=4, help="env steps, gait env")
    parser.add_argument("--steps-body", type=int, default=40, help="env steps, body env")
    parser.add_argument("--out", default="benchmarks/results/actions.json")
    parser.add_argument("--fallbacks", action="store_true", help="see the module docstring")
    args = parser.parse_args(argv)
    if args.fallbacks:
        fallback_accelerations(args.steps_body)
        return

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
    for env_id in ENV_IDS:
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
                "zero_off_warm_share": statistics.median(x["off_warm_share"] for x in zero),
                "random_off_warm_share": statistics.median(x["off_warm_share"] for x in rand),
                "random_fallback_share": statistics.median(x["fallback_share"] for x in rand),
                "zero_env_us_per_step": statistics.median(x["env_us_per_step"] for x in zero),
            }
            out.append(row)
            print(
                f"{env_id} qp_every={qp_every}: zero {z:5.1f}x, random {q:5.1f}x real time "
                f"per CPU, random costs {ratio:.2f}x; off the warm step "
                f"{row['zero_off_warm_share']:.1%} / {row['random_off_warm_share']:.1%} of solves; "
                "random: fallbacks on "
                f"{row['random_fallback_share']:.1%}; the env's own work (zero action) "
                f"{row['zero_env_us_per_step']:.1f} us per physics step"
            )
    write_json(out, args.out, reference=True)


if __name__ == "__main__":
    main()
