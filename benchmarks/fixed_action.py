"""One fixed gait action, given by its physical values, over the held-out evaluation seeds.

An experiment, not a test: it checks a fixed action found by hand against the policy and
the tuned constant of ``evaluate.py compare`` (same seeds, same default env settings).
Unnamed parameters stay at the nominal plan.

Usage:
    python benchmarks/fixed_action.py --speed 0.1 --slopes 0 10 --episodes 20 \\
        --set swing_fraction=0.7 step_length=0.14 step_height=0.04 body_height=0.6
    python benchmarks/fixed_action.py --env hexapod_env/ElSpiderGait-v1 --speed 0.1 \\
        --set swing_fraction=0.7 step_length=0.18 step_height=0.03 body_height=0.75
"""

from __future__ import annotations

import argparse
from multiprocessing import Pool

import gymnasium as gym
import numpy as np
from common import write_json

from hexapod_env.rl.episodes import HELD_OUT_SEED, ConstantAgent, Setting, run_episode


def to_action(ranges, values: dict[str, float]) -> np.ndarray:
    """The action in [-1, 1] whose mapped physical values are ``values`` (others nominal)."""
    names = {r.name for r in ranges}
    if set(values) - names:
        raise SystemExit(f"--set: unknown parameters {sorted(set(values) - names)}, use {names}")
    try:
        action = [r.normalised(values.get(r.name, r.nominal)) for r in ranges]
    except ValueError as e:
        raise SystemExit(f"--set {e}") from None
    return np.array(action, np.float32)


def job(args) -> dict:
    env_id, action, speed, slope, episode = args
    res = run_episode(
        env_id, ConstantAgent(action), Setting(speed, slope), HELD_OUT_SEED + episode, {}
    )
    return {
        "slope": slope,
        "episode": episode,
        **{k: res[k] for k in ("cot", "achieved_speed")},
        "fell": bool(res["fell"]),
    }


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="hexapod_env/ElSpiderGait-v0", help="a gait env id")
    p.add_argument("--speed", type=float, default=0.1, help="commanded speed [m/s]")
    p.add_argument("--slopes", type=float, nargs="+", default=[0.0, 10.0], help="[deg]")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="benchmarks/results/fixed_action.json")
    args = p.parse_args(argv)
    values = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
    env = gym.make(args.env)
    action = to_action(env.unwrapped.action_ranges, values)
    env.close()
    jobs = [(args.env, action, args.speed, s, e) for s in args.slopes for e in range(args.episodes)]
    with Pool(args.workers) as pool:
        rows = pool.map(job, jobs)
    summary = []
    for s in args.slopes:
        rs = [r for r in rows if r["slope"] == s]
        summary.append(
            {
                "speed": args.speed,
                "slope": s,
                "episodes": len(rs),
                "cot": float(np.mean([r["cot"] for r in rs])),
                "achieved_speed": float(np.mean([r["achieved_speed"] for r in rs])),
                "falls": sum(r["fell"] for r in rs),
            }
        )
        print(summary[-1])
    write_json(
        {"env": args.env, "values": values, "action": action.tolist(), "summary": summary}, args.out
    )


if __name__ == "__main__":
    main()
