"""Start-up cost of a fresh process with a cold and with a warm kernel cache (not a test).

Each run is a new Python process that imports hexapod_env, makes the gait env, resets it and
takes ``--steps`` zero-action steps (each one gait phase): what a fresh training, evaluation
or Ray worker pays before its first episode. The kernel cache goes into a temporary
``NUMBA_CACHE_DIR`` (so the package's own cache is neither used nor touched): the first run
finds it empty (cold: every kernel is compiled and written), the next ``--warm`` runs find
it filled (warm: kernels are loaded). Each run reports its wall time, the import and the
walk apart, and the cache hits and misses summed over the package's kernels.

Usage: python benchmarks/bench_kernel_cache.py [--warm 2] [--steps 1] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import write_json

CHILD = r"""
import json, sys, time
start = time.perf_counter()
import gymnasium as gym
import numpy as np
import hexapod_env
imported = time.perf_counter()
env = gym.make(hexapod_env.GAIT_ENV_ID)
env.reset(seed=0)
for _ in range(int(sys.argv[1])):
    env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
walked = time.perf_counter()
from numba.core.dispatcher import Dispatcher
kernels = {id(v): v for name, module in list(sys.modules.items())
           if name.startswith("hexapod_env") for v in vars(module).values()
           if isinstance(v, Dispatcher)}
hits = sum(sum(k.stats.cache_hits.values()) for k in kernels.values())
misses = sum(sum(k.stats.cache_misses.values()) for k in kernels.values())
print(json.dumps({"import_s": imported - start, "walk_s": walked - imported,
                  "kernels": len(kernels), "cache_hits": hits, "cache_misses": misses}))
"""


def fresh_process(cache_dir: str, steps: int) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(steps)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    wall = time.perf_counter() - start
    return {"process_wall_s": wall, **json.loads(out.stdout.strip().splitlines()[-1])}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warm", type=int, default=2, help="warm runs after the cold one")
    parser.add_argument("--steps", type=int, default=1, help="env steps (gait phases) per run")
    parser.add_argument("--out", default="benchmarks/results/kernel_cache.json")
    args = parser.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory() as cache_dir:
        for i in range(1 + args.warm):
            run = {"cache": "cold" if i == 0 else "warm", **fresh_process(cache_dir, args.steps)}
            print(json.dumps(run))
            runs.append(run)
    write_json({"steps": args.steps, "runs": runs}, args.out)


if __name__ == "__main__":
    main()
