"""Env throughput: env steps/s and simulated s per wall s, 1 process vs 2-worker SubprocVecEnv.

Zero actions (the nominal plan) at 0.1 m/s on flat ground; QP every physics step and every
4th step. Scaling = 2-worker throughput / 1-process throughput. The machine's own ceiling for
that figure is measured too: two independent single-env processes run at the same time, with
no vector env between them (their summed throughput / one process's). On a VM whose two vCPUs
share a physical core, or with other load, that ceiling is well below 2.

Usage: python benchmarks/bench_envs.py [--gait-steps 12] [--body-steps 200] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import write_json
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import hexapod_env

ENV_STEP_SECONDS = {hexapod_env.GAIT_ENV_ID: 1.0, hexapod_env.BODY_ENV_ID: 0.1}
"""Simulated seconds per env step at 0.1 m/s (one 0.1 m phase, or one 0.1 s action)."""


def measure(env_id: str, n_envs: int, qp_every: int, steps: int) -> dict:
    cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
    venv = make_vec_env(
        f"hexapod_env:{env_id}",
        n_envs=n_envs,
        seed=0,
        vec_env_cls=cls,
        env_kwargs={"qp_every": qp_every, "speed": 0.1},
    )
    venv.reset()
    action = np.zeros((n_envs, *venv.action_space.shape), np.float32)
    venv.step(action)  # warm-up (workers compile their models)
    start = time.perf_counter()
    for _ in range(steps):
        venv.step(action)
    wall = time.perf_counter() - start
    venv.close()
    env_steps = steps * n_envs
    return {
        "env_id": env_id,
        "n_envs": n_envs,
        "qp_every": qp_every,
        "env_steps": env_steps,
        "wall_s": wall,
        "env_steps_per_s": env_steps / wall,
        "sim_s_per_wall_s": env_steps * ENV_STEP_SECONDS[env_id] / wall,
    }


def _measure_in_child(args, queue) -> None:
    queue.put(measure(*args))


def ceiling(env_id: str, qp_every: int, steps: int, single: dict) -> float:
    """Summed throughput of two independent 1-env processes running at once / one alone."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_measure_in_child, args=((env_id, 1, qp_every, steps), queue))
        for _ in range(2)
    ]
    for p in procs:
        p.start()
    rates = [queue.get()["env_steps_per_s"] for _ in procs]
    for p in procs:
        p.join()
    return sum(rates) / single["env_steps_per_s"]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gait-steps", type=int, default=12, help="vec steps, gait env")
    parser.add_argument("--body-steps", type=int, default=200, help="vec steps, body env")
    parser.add_argument("--out", default="benchmarks/results/envs.json")
    args = parser.parse_args(argv)
    rows = []
    for env_id, steps in (
        (hexapod_env.GAIT_ENV_ID, args.gait_steps),
        (hexapod_env.BODY_ENV_ID, args.body_steps),
    ):
        for qp_every in (1, 4):
            single = measure(env_id, 1, qp_every, steps)
            double = measure(env_id, 2, qp_every, steps)
            double["scaling"] = double["env_steps_per_s"] / single["env_steps_per_s"]
            double["machine_ceiling"] = ceiling(env_id, qp_every, steps, single)
            rows += [single, double]
            for r in (single, double):
                print(
                    f"{env_id:28s} qp_every {qp_every} envs {r['n_envs']}: "
                    f"{r['env_steps_per_s']:7.2f} env steps/s, "
                    f"{r['sim_s_per_wall_s']:5.2f} sim s/wall s"
                    + (
                        f", scaling {r['scaling']:.2f}x (machine ceiling "
                        f"{r['machine_ceiling']:.2f}x)"
                        if "scaling" in r
                        else ""
                    ),
                    flush=True,
                )
    write_json(rows, args.out, reference=True)


if __name__ == "__main__":
    main()
