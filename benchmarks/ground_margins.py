"""How far ordinary walks stay from the lost-ground bounds and the reward clips (not a test).

Walks each env under the zero action, uniform random actions and random corner actions
(±1) at several speeds, slopes and gaits, and prints per episode its length, the largest
stance-foot slip (``info["max_foot_slip"]``), the range of the per-step speed ratio v̄ / v*
and the largest per-step |CoT|, with the termination reason. A body-env step is one 0.1 s
ground-check window, so its ratios give the window speed errors the bound
``MAX_SPEED_ERROR`` is set against; a gait-env step is a whole phase. The figures in
``hexapod_env.envs.base`` (MAX_SPEED_ERROR, MAX_FOOT_SLIP, COT_BOUND) come from this script.

Usage: python benchmarks/ground_margins.py [--envs body gait-v1] [--qp-every 4]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import hexapod_env

ENVS = {
    "body": hexapod_env.BODY_ENV_ID,
    "gait-v0": hexapod_env.GAIT_ENV_ID,
    "gait-v1": hexapod_env.GAIT_V1_ENV_ID,
}
CASES = (  # speed [m/s], slope [deg], gait, body motion
    (0.05, 0.0, "tripod", "stop_and_go"),
    (0.1, 0.0, "tripod", "stop_and_go"),
    (0.3, 0.0, "tripod", "stop_and_go"),
    (0.1, 0.0, "quadruped", "stop_and_go"),
    (0.5, 0.0, "tripod", "continuous"),
    (0.1, 20.0, "tripod", "stop_and_go"),
    (0.1, 30.0, "tripod", "stop_and_go"),
)
POLICIES = ("zero", "uniform", "corners")


def action(policy: str, rng: np.random.Generator, shape) -> np.ndarray:
    if policy == "zero":
        return np.zeros(shape, np.float32)
    if policy == "uniform":
        return rng.uniform(-1, 1, shape).astype(np.float32)
    return rng.choice([-1.0, 1.0], shape).astype(np.float32)


def episode(env_id: str, case: tuple, policy: str, qp_every: int) -> str:
    speed, slope, gait, motion = case
    env = gym.make(
        env_id, speed=speed, slope_deg=slope, gait=gait, body_motion=motion, qp_every=qp_every
    )
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    ratios, cots, n, info = [], [], 0, {}
    while True:
        try:
            _, _, term, trunc, info = env.step(action(policy, rng, env.action_space.shape))
        except ValueError as e:  # a planner refusal the env does not catch: say so
            return f"step {n + 1}: {type(e).__name__}: {str(e)[:80]}"
        n += 1
        ratios.append(info["speed"] / info["commanded_speed"])
        cots.append(abs(info["cot"]))
        if term or trunc:
            break
    return (
        f"n={n:3d} slip={info['max_foot_slip']:.3f} m "
        f"ratio=[{min(ratios):.2f}, {max(ratios):.2f}] |cot|max={max(cots):.1f} "
        f"{info['termination_reason']!r}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["body", "gait-v1"], choices=list(ENVS))
    parser.add_argument("--qp-every", type=int, default=4)
    args = parser.parse_args()
    for name in args.envs:
        for case in CASES:
            for policy in POLICIES:
                line = episode(ENVS[name], case, policy, args.qp_every)
                speed, slope, gait, motion = case
                label = f"{name:8s} v*={speed:<4} slope={slope:<4} {gait:9s} {motion:11s}"
                print(f"{label} {policy:8s} {line}", flush=True)


if __name__ == "__main__":
    main()
