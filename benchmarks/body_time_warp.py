"""Scripted clock warping in the body env: faster in three-leg support, slower on six legs.

An experiment, not a test. In the holding-dominated regime (0.1 m/s) the Joule cost of
carrying the trunk on three legs is about twice that on six, so spending less of each phase
on three legs might save energy. The script drives ``ElSpiderBody-v0`` with a speed-scale
action of ``--fast`` while any leg of the plan swings 0.05 s ahead and ``--slow`` while all six
stand (the other actions at zero), and reports the episode's CoT and speed per setting.

Usage:
    python benchmarks/body_time_warp.py --pairs 1.0,1.0 1.3,0.6 1.4,0.6 1.2,0.8 --slopes 0 10
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from common import write_json

import hexapod_env
from hexapod_env.energy import cost_of_transport
from hexapod_env.envs.body import BODY_ACTIONS

LOOK_AHEAD = 0.05
"""How far ahead of the clock the plan's stance set is read [s] (half an action period)."""


def episode(fast: float, slow: float, speed: float, slope: float, seed: int) -> dict:
    """One 100-step episode under the scripted speed scale; CoT and average speed."""
    env = gym.make(hexapod_env.BODY_ENV_ID, speed=speed, slope_deg=slope, qp_every=4)
    env.reset(seed=seed)
    body = env.unwrapped
    walker, scale = body.walker, BODY_ACTIONS[0]
    energy = distance = 0.0
    reason = ""
    for _ in range(100):
        tau = body.modulator.planner_time(walker.time + LOOK_AHEAD)
        six_legs = bool(walker.planner.stance_mask(tau).all())
        action = np.zeros(len(BODY_ACTIONS))
        action[0] = scale.normalised(slow if six_legs else fast)
        _, _, terminated, _, info = env.step(action)
        energy += info["energy"]
        distance += info["distance"]
        if terminated:
            reason = info["termination_reason"]
            break
    env.close()
    return {
        "fast": fast,
        "slow": slow,
        "speed": speed,
        "slope": slope,
        "seed": seed,
        "cot": cost_of_transport(energy, body.mass, distance),
        "achieved_speed": distance / walker.time,
        "stop_reason": reason,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--pairs",
        nargs="+",
        default=["1.0,1.0", "1.3,0.6", "1.4,0.6", "1.2,0.8"],
        help="fast,slow speed scales (0.6-1.4); 1.0,1.0 is the zero action",
    )
    parser.add_argument("--speed", type=float, default=0.1)
    parser.add_argument("--slopes", type=float, nargs="+", default=[0.0, 10.0])
    parser.add_argument("--seed", type=int, default=101)
    parser.add_argument("--out", default="benchmarks/results/body_time_warp.json")
    args = parser.parse_args(argv)
    rows = []
    for pair in args.pairs:
        fast, slow = (float(v) for v in pair.split(","))
        for slope in args.slopes:
            row = episode(fast, slow, args.speed, slope, args.seed)
            rows.append(row)
            print(
                f"fast {fast:.2f} slow {slow:.2f} slope {slope:4.1f}: CoT {row['cot']:.4f}, "
                f"speed {row['achieved_speed']:.4f} m/s {row['stop_reason']}"
            )
    write_json(rows, args.out)


if __name__ == "__main__":
    main()
