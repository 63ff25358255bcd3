"""Evaluation-grid wall time against worker count, and the overhead Ray adds per task.

The grid: the energy-QP and PD baselines (zero action) on ElSpiderGait-v0 at 0.1 and 0.2 m/s,
flat ground, with ``--episodes`` episodes of ``--max-steps`` gait phases each, QP every 4th
physics step. After one untimed warm-up grid, it runs in this process, in a 2-process pool,
and on a local Ray instance with 1 and 2 CPUs (Ray's start-up timed apart), twice: on
cold workers (each pays its imports and model loading on its first task), then on warm
ones. Per-task overhead: the median wall time of one short episode as a Ray task on a warm
worker minus the same episode in this process, and the round trip of an empty task.

Usage: python benchmarks/bench_ray.py [--episodes 2] [--max-steps 3] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import ray
from common import write_json

from hexapod_env.experiments.runners import LocalRunner, RayRunner
from hexapod_env.rl.episodes import Setting, ZeroAgent
from hexapod_env.rl.evaluation import EpisodeJob, evaluate, run_job

ENV = "hexapod_env/ElSpiderGait-v0"
KWARGS = {"qp_every": 4}


def grid_time(runner, episodes: int, max_steps: int) -> float:
    agents = {"baseline:energy": ZeroAgent((6,)), "baseline:pd": ZeroAgent((6,))}
    settings = [Setting(0.1, 0.0), Setting(0.2, 0.0)]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        evaluate(ENV, agents, settings, episodes, Path(tmp) / "out", KWARGS, False, runner,
                 max_steps=max_steps)  # fmt: skip
        wall = time.perf_counter() - start
        failures = (Path(tmp) / "out" / "failures.json").read_text()
        if failures.strip() != "[]":
            raise RuntimeError(f"grid jobs failed on {type(runner).__name__}: {failures[:2000]}")
        return wall


def _noop(x):
    return x


def task_overhead(repeats: int, max_steps: int) -> dict:
    job = EpisodeJob(ENV, "baseline:energy", ZeroAgent((6,)), Setting(0.1, 0.0), 0,
                     {**KWARGS, "controller": "energy"}, max_steps)  # fmt: skip
    local = []
    for _ in range(repeats):
        start = time.perf_counter()
        run_job(job)
        local.append(time.perf_counter() - start)
    remote_job, remote_noop = ray.remote(num_cpus=1)(run_job), ray.remote(num_cpus=1)(_noop)
    ray.get(remote_job.remote(job))  # warm the worker (imports, model compile)
    remote, empty = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        ray.get(remote_job.remote(job))
        remote.append(time.perf_counter() - start)
    for _ in range(50):
        start = time.perf_counter()
        ray.get(remote_noop.remote(0))
        empty.append(time.perf_counter() - start)
    med = statistics.median
    return {
        "episode_local_s": med(local),
        "episode_ray_s": med(remote),
        "overhead_per_episode_ms": 1e3 * (med(remote) - med(local)),
        "empty_task_round_trip_ms": 1e3 * med(empty),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2, help="episodes per agent and speed")
    parser.add_argument("--max-steps", type=int, default=3, help="gait phases per episode")
    parser.add_argument("--repeats", type=int, default=5, help="episodes timed for overhead")
    parser.add_argument("--out", default="benchmarks/results/ray.json")
    args = parser.parse_args()
    jobs = 2 * 2 * args.episodes
    grid_time(LocalRunner(1), 1, 1)  # warm-up: imports and first-call costs out of the timings
    rows = []
    for name, make in (
        ("in-process", lambda: LocalRunner(1)),
        ("process pool", lambda: LocalRunner(2)),
    ):
        with make() as runner:
            rows.append({"runner": name, "workers": runner.workers,
                         "grid_s": grid_time(runner, args.episodes, args.max_steps)})  # fmt: skip
    overhead = {}
    for workers in (1, 2):
        start = time.perf_counter()
        with RayRunner(workers=workers) as runner:
            started = time.perf_counter() - start
            cold = grid_time(runner, args.episodes, args.max_steps)  # workers import everything
            warm = grid_time(runner, args.episodes, args.max_steps)
            rows.append({"runner": "ray (cold workers)", "workers": workers, "grid_s": cold,
                         "start_s": started})  # fmt: skip
            rows.append({"runner": "ray (warm workers)", "workers": workers, "grid_s": warm})
            if workers == 2:
                overhead = task_overhead(args.repeats, args.max_steps)
    base = rows[0]["grid_s"]
    print(f"grid: {jobs} episodes of {args.max_steps} gait phases")
    print(
        f"{'runner':18s} {'workers':>7s} {'grid [s]':>9s} {'speed-up':>8s} {'ray start [s]':>13s}"
    )
    for r in rows:
        r["speedup"] = base / r["grid_s"]
        start = f"{r['start_s']:.1f}" if "start_s" in r else "-"
        line = f"{r['runner']:18s} {r['workers']:7d} {r['grid_s']:9.1f} {r['speedup']:8.2f}"
        print(f"{line} {start:>13s}")
    for k, v in overhead.items():
        print(f"{k}: {v:.3f}")
    write_json({"jobs": jobs, "max_steps": args.max_steps, "grid": rows, "overhead": overhead},
               args.out)  # fmt: skip


if __name__ == "__main__":
    main()
