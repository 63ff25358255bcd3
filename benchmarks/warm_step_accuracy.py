"""How exactly the warm active-set step meets DAQP's active rows under random actions (not a test).

A seeded random-action walk of the gait env at 0.1 m/s sends every solve to DAQP (its warm
step off) and keeps each solved QP with the active set DAQP found optimal. The warm step
(:func:`hexapod_env.control.qp.solve_on_active_set`) then solves each of those QPs on that
very active set, as it would where the previous step's active set is still optimal. Reported:
the share it accepts at the backend's tolerances, the largest miss of an active row (median,
99th percentile, max) for the warm step and for DAQP, the largest difference from DAQP's
solution, and the time per warm step (median of rounds over all problems).

Usage: python benchmarks/warm_step_accuracy.py [--steps 4] [--seed 0] [--rounds 15]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
from common import write_json

import hexapod_env
from hexapod_env.control.qp import ACCEPTED, DaqpBackend, solve_on_active_set


class RecordingDaqp(DaqpBackend):
    """DAQP without the warm step, keeping each solved QP and its optimal active set."""

    def __init__(self):
        super().__init__(warm_active_set=False)
        self.problems: list[tuple] = []

    def _daqp_solve(self, qp, key, update_h, start):
        res = super()._daqp_solve(qp, key, update_h, start)
        if res.ok:
            data = tuple(a.copy() for a in (qp.H, qp.f, qp.C, qp.lower, qp.upper))
            self.problems.append((*data, qp.n_eq, self._sides[key].copy(), res.x.copy()))
        return res


def record(steps: int, seed: int) -> tuple[list[tuple], tuple[float, float]]:
    """The QPs of ``steps`` env steps of uniform random actions, each with DAQP's answer, and
    the env's backend's (primal_tol, dual_tol)."""
    env = gym.make(hexapod_env.GAIT_V1_ENV_ID, speed=0.1, disable_env_checker=True)
    env.reset(seed=seed)
    controller = env.unwrapped.walker.controller
    tolerances = controller.backend.settings["primal_tol"], controller.backend.dual_tol
    controller.backend = recorder = RecordingDaqp()
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return recorder.problems, tolerances


def active_miss(H, C, lower, upper, n_eq, side, x) -> float:
    """Largest |row − its active bound| over the active rows of C [row units]."""
    n = H.shape[0]
    rows = side[n:] != 0
    rows[:n_eq] = True
    bound = np.where(side[n:] < 0, lower[n:], upper[n:])
    return float(np.max(np.abs(C[rows] @ x - bound[rows]), initial=0.0))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4, help="env steps of the walk")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=15, help="timing rounds")
    parser.add_argument("--out", default="benchmarks/results/warm_step_accuracy.json")
    args = parser.parse_args(argv)

    problems, (tol, dual_tol) = record(args.steps, args.seed)
    calls = []
    for H, f, C, lower, upper, n_eq, side, _ in problems:
        x, new_side = np.empty(H.shape[0]), np.empty_like(side)
        calls.append((H, f, C, lower, upper, n_eq, side, tol, dual_tol, x, new_side))
    accepted, warm_miss, daqp_miss, diff = 0, [], [], []
    for call, problem in zip(calls, problems, strict=True):
        accepted += solve_on_active_set(*call) == ACCEPTED
        H, _, C, lower, upper, n_eq, side, x_daqp = problem
        warm_miss.append(active_miss(H, C, lower, upper, n_eq, side, call[9]))
        daqp_miss.append(active_miss(H, C, lower, upper, n_eq, side, x_daqp))
        diff.append(float(np.max(np.abs(call[9] - x_daqp))))
    per_round = []
    for _ in range(args.rounds):
        start = time.perf_counter()
        for call in calls:
            solve_on_active_set(*call)
        per_round.append((time.perf_counter() - start) / len(calls) * 1e6)

    def spread(values):
        return {q: float(np.percentile(values, p)) for q, p in (("median", 50), ("p99", 99))} | {
            "max": float(np.max(values))
        }

    out = {
        "problems": len(problems),
        "accepted_share": accepted / len(problems),
        "warm_active_row_miss": spread(warm_miss),
        "daqp_active_row_miss": spread(daqp_miss),
        "max_abs_difference_from_daqp": spread(diff),
        "warm_step_us": statistics.median(per_round),
        "primal_tol": tol,
    }
    print(
        f"{len(problems)} QPs of a random-action gait-v1 walk: the warm step on DAQP's active set "
        f"is accepted for {out['accepted_share']:.1%}; active-row miss median / p99 / max: warm "
        + " / ".join(f"{v:.1e}" for v in out["warm_active_row_miss"].values())
        + ", DAQP "
        + " / ".join(f"{v:.1e}" for v in out["daqp_active_row_miss"].values())
        + f" (tolerance {tol:.0e}); |x - x_DAQP| max "
        f"{out['max_abs_difference_from_daqp']['max']:.1e}; "
        f"{out['warm_step_us']:.1f} us per warm step"
    )
    write_json(out, args.out)


if __name__ == "__main__":
    main()
