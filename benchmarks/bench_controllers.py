"""Time build + solve per control step for each controller and backend (not a test).

States come from a kinematic replay of the planner (tripod, quadruped and wave gaits at
0.1 m/s, flat ground), so stance sets of 3–6 feet appear in the proportions a walk has.
Controllers are interleaved on every state. The energy QP's power is compared with a
high-accuracy Clarabel solve of the paper's full formulation (eqs. 22–37).

Interleaving makes every controller run with caches cooled by the others (an OSQP call
between two DAQP steps roughly doubles a DAQP step's time on a 2-core VM); ``--only`` times
a subset, e.g. ``--only energy/daqp`` for one controller with warm caches, as in a walk.

Usage: python benchmarks/bench_controllers.py [--steps 3000] [--only NAMES] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import platform
import time

import mujoco
import numpy as np
from common import write_json
from tqdm import tqdm

from hexapod_env.control import EnergyQP, PseudoInverse, TorqueQP
from hexapod_env.control.energy_qp import paper_qp
from hexapod_env.control.reference import solve_reference
from hexapod_env.dynamics import MujocoDynamics
from hexapod_env.model import robot
from hexapod_env.planner import Planner, PlannerConfig
from hexapod_env.walker.plan_state import plan_target, set_plan_state


def replay_states(n_steps: int):
    """(dyn, qpos, qvel, target) along replayed walks, cycling through the three gaits."""
    model = robot.load_model(0.0)
    data = mujoco.MjData(model)
    index = robot.RobotIndex(model)
    backend = MujocoDynamics(model)
    normal = robot.terrain_normal(0.0)
    gaits = {"tripod": 0.1, "quadruped": 0.1, "wave": 0.05}  # gait: step length [m]
    planners = [Planner(PlannerConfig(gait=g, step_length=s, speed=0.1)) for g, s in gaits.items()]
    per = n_steps // len(planners) + 1
    states = []
    for planner in planners:
        for i in range(per):
            plan = planner.sample(i * 1e-3)
            set_plan_state(model, data, plan)
            mujoco.mj_forward(model, data)
            target = plan_target(plan, data.xmat[index.trunk_body], normal)
            dyn = backend.compute(data, target.stance, with_jdot=False)
            states.append((dyn, data.qpos.copy(), data.qvel.copy(), target))
    return states[:n_steps]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="control steps (>= 2000)")
    parser.add_argument("--ref-every", type=int, default=10, help="reference solve every N")
    parser.add_argument("--only", default="", help="comma-separated controllers to time")
    parser.add_argument("--out", default="benchmarks/results/controllers.json")
    args = parser.parse_args(argv)
    factories = {
        "energy/daqp": lambda: EnergyQP(solver="daqp"),
        "energy/osqp": lambda: EnergyQP(solver="osqp", solver_settings={"eps": 1e-6}),
        "torque/daqp": lambda: TorqueQP(solver="daqp"),
        "torque/osqp": lambda: TorqueQP(solver="osqp", solver_settings={"eps": 1e-6}),
        "pinv": PseudoInverse,
    }
    names = args.only.split(",") if args.only else list(factories)
    unknown = set(names) - set(factories)
    if unknown:
        parser.error(f"unknown controllers {sorted(unknown)}; choose from {sorted(factories)}")
    controllers = {name: factories[name]() for name in names}
    reference = EnergyQP(solver="daqp")  # builds the reference problems (never timed)
    states = replay_states(args.steps)
    times = {name: {} for name in controllers}
    errors = {name: [] for name in controllers if name.startswith("energy")}
    failures = {name: 0 for name in controllers}
    power = reference.power_model
    for i, (dyn, qpos, qvel, target) in enumerate(tqdm(states, desc="control steps")):
        k = len(dyn.stance)
        outs = {}
        for name, ctrl in controllers.items():
            start = time.perf_counter()
            outs[name] = ctrl.compute(dyn, qpos, qvel, target)
            times[name].setdefault(k, []).append(time.perf_counter() - start)
            failures[name] += outs[name].info.status != "solved"
        if i % args.ref_every == 0 and errors:
            problem = reference.problem(dyn, target)
            ref = solve_reference(paper_qp(problem, power, target.qd))
            p_ref = power.power(target.qd, ref.x[:18] - ref.x[18:36])
            for name in errors:
                p = power.power(target.qd, outs[name].tau_opt)
                errors[name].append(abs(p - p_ref) / max(abs(p_ref), 1.0))
    report = {
        "machine": platform.processor() or platform.machine(),
        "interleaved": list(controllers),
        "steps": len(states),
        "rows": [],
    }
    print(f"{'controller':14s} {'feet':>4s} {'n':>5s} {'median us':>10s} {'p99 us':>8s}")
    for name, by_k in times.items():
        for k in sorted(by_k):
            t = np.array(by_k[k]) * 1e6
            row = {
                "controller": name,
                "feet": k,
                "n": len(t),
                "median_us": float(np.median(t)),
                "p99_us": float(np.percentile(t, 99)),
            }
            report["rows"].append(row)
            print(f"{name:14s} {k:4d} {len(t):5d} {row['median_us']:10.1f} {row['p99_us']:8.1f}")
        all_t = np.concatenate([np.array(v) for v in by_k.values()]) * 1e6
        print(
            f"{name:14s}  all {len(all_t):5d} {np.median(all_t):10.1f}"
            f" {np.percentile(all_t, 99):8.1f}   non-solved: {failures[name]}"
        )
    report["failures"] = failures
    report["power_rel_error"] = {
        name: {"median": float(np.median(e)), "max": float(np.max(e)), "n": len(e)}
        for name, e in errors.items()
    }
    for name, e in report["power_rel_error"].items():
        print(
            f"{name}: power error vs Clarabel reference: median {e['median']:.2e},"
            f" max {e['max']:.2e} over {e['n']} states"
        )
    write_json(report, args.out, reference=True)


if __name__ == "__main__":
    main()
