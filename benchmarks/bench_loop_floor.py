"""A walk's physics step split into MuJoCo, its kernels and Python, with its floor (not a test).

The walker's Python loop (``WalkerConfig(native=False)``) calls MuJoCo through its Python
bindings and the compiled kernels through numba's dispatch. This script splits that loop's
cost per physics step into MuJoCo, the kernels and the rest, to bound what a loop compiled
as a whole could reach, and times the walker's compiled loop (:mod:`hexapod_env.walker.native`,
which still calls the solve kernel from Python) over the same steps. It walks the tripod at
0.1 m/s with the energy QP on the fast solve step for ``--seconds``, recording each step's
controls and whether it solved, and then times per physics step, in interleaved rounds (the
order rotates):

- ``walk``: the walker's Python loop (:meth:`~hexapod_env.walker.Walker.advance` with
  ``native=False``) over those steps, and ``walk_compiled``: its compiled loop over them;
- ``mujoco``: the same steps replayed through MuJoCo from the same state, from a Python loop
  that writes the recorded controls, then calls ``mj_step1``, ``mj_fullM`` and ``mj_step2`` on
  a solve step and ``mj_step`` on a held one (so the figure includes that loop's own Python,
  about 1.3 µs per step, and the cost of the split call);
- ``mujoco+kernels``: that replay with the solve kernel after ``mj_fullM`` and the
  meter-and-check kernel after every step, called from Python as the walker calls them; the
  solve kernel gets the arguments of one recorded solve step (the walker's arenas it reads,
  its state arena holding the copy of MjData of the walk's last solve step, and the recorded
  step's plan phase and warm guess; the replay does not refresh that copy, whose cost the
  ``walk`` figures include);
- ``solve kernel`` and ``meter kernel``: each kernel alone, per call, inside a compiled loop
  (no dispatch) and from Python (with it);
- a bare ``mj_step`` of the walking robot.

The Python glue is ``walk`` − ``mujoco+kernels``; the kernels' cost inside the loop is
``mujoco+kernels`` − ``mujoco``. The *floor* of a compiled loop is ``mujoco`` + (share of
solve steps) × the solve kernel alone + the meter kernel alone: optimistic in that a kernel
run between MuJoCo's calls finds less of its data in cache than one run in a loop, and
pessimistic by the replay loop's own Python, which a compiled loop would not have.

Usage: python benchmarks/bench_loop_floor.py [--rounds 5] [--seconds 0.5] [--qp-every 1 4]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import mujoco
import numba
import numpy as np
from common import write_json
from tqdm import tqdm

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig, fast
from hexapod_env.walker.config import meter_and_check

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""The MuJoCo state a replay starts from (with the warm start: replays repeat exactly)."""


@numba.njit(cache=False)
def _solve_loop(n, sampling, tau, phase, state, walk, stance, warm):
    """The solve kernel ``n`` times in compiled code (no dispatch per call)."""
    total = 0.0
    for _ in range(n):
        total += fast.solve_kernel(sampling, tau, phase, state, walk, stance, warm)[1]
    return total


@numba.njit(cache=False)
def _meter_loop(n, meter, qvel_before, applied, dt, checks):
    """The meter-and-check kernel ``n`` times in compiled code."""
    total = 0
    for _ in range(n):
        total += meter_and_check(meter, qvel_before, applied, dt, checks)
    return total


class Recording:
    """A walk of the fast solve step, recorded for replays: its start state, each step's
    controls and solve flag, and one solve step's kernel arguments."""

    def __init__(self, qp_every: int, seconds: float):
        self.walker = walker = Walker(
            PlannerConfig(speed=0.1), WalkerConfig(qp_every=qp_every, record=False)
        )
        walker.advance(300)  # past the first stance change: feet loaded, warm steps accepted
        model, data = walker.model, walker.data
        self.start = np.empty(mujoco.mj_stateSize(model, STATE))
        mujoco.mj_getState(model, data, self.start, STATE)
        self.steps = int(round(seconds / walker.dt))
        self.controls = np.empty((self.steps, model.nu))
        self.solved = np.zeros(self.steps, dtype=bool)
        captured = []
        kernel = fast.solve_kernel

        def capture(*args):
            result = kernel(*args)
            captured.append((args, result[0]))
            return result

        fast.solve_kernel = capture
        try:
            for i in range(self.steps):
                held = walker.status_counts.get("held", 0)
                walker.advance(1)
                self.controls[i] = data.ctrl
                self.solved[i] = walker.status_counts.get("held", 0) == held
        finally:
            fast.solve_kernel = kernel
        if walker.stop_reason or not captured:
            raise RuntimeError(f"the benchmark walk stopped: {walker.stop_reason!r}")
        accepted = [args for args, code in captured if code == fast.ACCEPTED]
        self.reference_solves = int(self.solved.sum()) - len(accepted)
        """Solve steps the fast step did not answer (the first of a stance set: DAQP); the
        replays time them as fast ones."""
        self.kernel_args = accepted[len(accepted) // 2]
        self.meter_args = (
            walker._meter,
            walker._qvel_before,
            walker._applied,
            walker.dt,
            walker._checks,
        )

    def restart(self) -> None:
        """Back to the recorded start state."""
        mujoco.mj_setState(self.walker.model, self.walker.data, self.start, STATE)


def time_walk(rec: Recording, native: bool) -> float:
    """CPU time per physics step [µs] of the walker's Python loop (``native`` False) or its
    compiled loop over the recorded steps."""
    config = dataclasses.replace(rec.walker.config, native=native)
    walker = Walker(rec.walker.planner_config, config)
    walker.advance(300)
    begin = time.process_time()
    walker.advance(rec.steps)
    return (time.process_time() - begin) / rec.steps * 1e6


def time_replay(rec: Recording, kernels: bool) -> float:
    """CPU time per physics step [µs] of the recorded steps through MuJoCo (and, with
    ``kernels``, the walker's two kernels called from Python)."""
    model, data = rec.walker.model, rec.walker.data
    mass = rec.walker._fast.state["M"]  # the mass matrix the solve kernel reads
    ctrl, controls, solved = data.ctrl, rec.controls, rec.solved
    solve, args = fast.solve_kernel, rec.kernel_args
    meter = rec.meter_args
    rec.restart()
    begin = time.process_time()
    for i in range(rec.steps):
        if solved[i]:
            mujoco.mj_step1(model, data)
            mujoco.mj_fullM(model, data, mass)
            if kernels:
                solve(*args)
            ctrl[:] = controls[i]
            mujoco.mj_step2(model, data)
        else:
            ctrl[:] = controls[i]
            mujoco.mj_step(model, data)
        if kernels:
            meter_and_check(*meter)
    return (time.process_time() - begin) / rec.steps * 1e6


def time_kernels(rec: Recording, calls: int = 2000) -> dict:
    """Per-call CPU time [µs] of each kernel, in a compiled loop and from Python."""
    out = {}
    for name, loop, kernel, args in (
        ("solve", _solve_loop, fast.solve_kernel, rec.kernel_args),
        ("meter", _meter_loop, meter_and_check, rec.meter_args),
    ):
        rec.restart()
        mujoco.mj_forward(rec.walker.model, rec.walker.data)
        loop(1, *args)
        begin = time.process_time()
        loop(calls, *args)
        out[f"{name}_compiled_us"] = (time.process_time() - begin) / calls * 1e6
        begin = time.process_time()
        for _ in range(calls):
            kernel(*args)
        out[f"{name}_python_us"] = (time.process_time() - begin) / calls * 1e6
    return out


def bare_step_us(rec: Recording, steps: int = 1000) -> float:
    """CPU time of one bare ``mj_step`` [µs] from the recorded start state."""
    model, data = rec.walker.model, rec.walker.data
    rec.restart()
    begin = time.process_time()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return (time.process_time() - begin) / steps * 1e6


def one_round(rec: Recording, order: int) -> dict:
    """Every timing once, in a rotated order."""
    jobs = [
        ("walk", lambda: time_walk(rec, native=False)),
        ("walk_compiled", lambda: time_walk(rec, native=True)),
        ("mujoco", lambda: time_replay(rec, kernels=False)),
        ("mujoco_kernels", lambda: time_replay(rec, kernels=True)),
        ("bare", lambda: bare_step_us(rec)),
    ]
    jobs = jobs[order % len(jobs) :] + jobs[: order % len(jobs)]
    row = {name: job() for name, job in jobs}
    row.update(time_kernels(rec))
    return row


def summarise(rounds: list[dict], solve_share: float, qp_every: int) -> dict:
    """Medians over the rounds, in µs and in bare ``mj_step``s per physics step."""
    med = {key: statistics.median(r[key] for r in rounds) for key in rounds[0]}
    floor = med["mujoco"] + solve_share * med["solve_compiled_us"] + med["meter_compiled_us"]
    parts = {
        "walk_compiled_loop": med["walk_compiled"],
        "walk": med["walk"],
        "mujoco": med["mujoco"],
        "kernels_in_loop": med["mujoco_kernels"] - med["mujoco"],
        "python_glue": med["walk"] - med["mujoco_kernels"],
        "compiled_loop_floor": floor,
    }
    return {
        "qp_every": qp_every,
        "solve_share": solve_share,
        "medians_us": med,
        "per_step_us": parts,
        "per_step_bare_steps": {k: v / med["bare"] for k, v in parts.items()},
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated s per timing")
    parser.add_argument("--qp-every", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--out", default="benchmarks/results/loop_floor.json")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    if not args.seconds >= 0.05:
        parser.error(f"--seconds must be >= 0.05 (50 physics steps), got {args.seconds}")
    if any(q < 1 for q in args.qp_every):
        parser.error(f"--qp-every values must be >= 1, got {args.qp_every}")
    summaries = []
    for qp_every in args.qp_every:
        rec = Recording(qp_every, args.seconds)
        one_round(rec, 0)  # warm-up, untimed: compiled kernels, first calls
        rounds = [one_round(rec, i) for i in tqdm(range(args.rounds), desc=f"qp_every={qp_every}")]
        summary = summarise(rounds, float(rec.solved.mean()), qp_every)
        summary["reference_solves"] = rec.reference_solves
        summary["rounds"] = rounds
        summaries.append(summary)
        med = summary["medians_us"]
        print(
            f"qp_every={qp_every}: {summary['solve_share']:.0%} solve steps "
            f"({rec.reference_solves} through the reference), bare mj_step "
            f"{med['bare']:.1f} us; solve kernel {med['solve_compiled_us']:.1f} us compiled, "
            f"{med['solve_python_us']:.1f} us from Python; meter {med['meter_compiled_us']:.2f}"
            f" / {med['meter_python_us']:.2f} us"
        )
        for name, us in summary["per_step_us"].items():
            bare = summary["per_step_bare_steps"][name]
            print(f"  {name:20s} {us:6.1f} us per physics step  {bare:5.2f} bare steps")
    write_json(summaries, args.out, reference=True)


if __name__ == "__main__":
    main()
