"""Sweep the energy QP's Joule floor ``min_joule`` over the ideal-motor replays (not a test).

With the paper's ideal drives (R = 0, Table 3's numerical study) the energy QP's Hessian is
only the floor ``min_joule`` on r (:data:`hexapod_env.control.energy_qp.MIN_JOULE`): too small
and DAQP meets an ill-conditioned problem and falls back, too large and the floor biases the
optimum towards small torques. For each value this replays the numerical study's cases
(``hexapod_env/experiments/paper.py``: 0.1–0.5 m/s on 0° and 20°, quasi-static and full
dynamics with
continuous trunk motion, 6 phases) plus the case of issue 20 (0.3 m/s on 5°, quasi-static) and
reports the calls that did not solve the full QP (in all, and in excess of the case's fewest
over the values: those fail whatever the value, being infeasible) and the average power against
the old default 1e-8 (issue 20: no fallback the value causes, the same power within noise).

Usage: python benchmarks/min_joule_sweep.py [--values 1e-9,1e-8,...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from common import write_json

from hexapod_env.experiments.replay import replay
from hexapod_env.model.motors import IDEAL_MOTORS
from hexapod_env.planner import PlannerConfig

VALUES = (1e-9, 1e-8, 1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 1e-4)
"""Joule floors swept [W/(N·m)²]; 1e-8 was the default before issue 20."""
BASELINE = 1e-8
"""The value the power changes are measured against [W/(N·m)²]."""


def cases() -> list[tuple[str, PlannerConfig, bool]]:
    """(label, planner configuration, quasi-static) of every replay of the sweep."""
    out = [("issue20 0.3m/s 5deg qs", PlannerConfig(speed=0.3, slope_deg=5.0), True)]
    for v, slope, qs in itertools.product((0.1, 0.2, 0.3, 0.4, 0.5), (0.0, 20.0), (True, False)):
        motion = "stop_and_go" if qs else "continuous"
        cfg = PlannerConfig(speed=v, slope_deg=slope, body_motion=motion)
        out.append((f"{v}m/s {slope:g}deg {'qs' if qs else 'dyn'}", cfg, qs))
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--values", default=",".join(f"{v:g}" for v in VALUES))
    parser.add_argument("--phases", type=int, default=6, help="gait phases per replay")
    parser.add_argument("--out", default="benchmarks/results/min_joule_sweep.json")
    args = parser.parse_args(argv)
    values = [float(v) for v in args.values.split(",")]
    if BASELINE not in values:
        values.insert(0, BASELINE)
    rows = []
    for label, cfg, qs in cases():
        for value in values:
            res = replay(
                cfg,
                "energy",
                args.phases,
                IDEAL_MOTORS,
                quasi_static=qs,
                controller_options={"min_joule": value},
            )
            calls = sum(res.solver_status.values())
            rows.append(
                {
                    "case": label,
                    "min_joule": value,
                    "not_solved": calls - res.solver_status.get("solved", 0),
                    "status": res.solver_status,
                    "average_power_w": res.average_power,
                }
            )
            print(f"{label:26s} {value:8.0e} {rows[-1]['not_solved']:4d} {res.average_power:10.4f}")
    base = {r["case"]: r["average_power_w"] for r in rows if r["min_joule"] == BASELINE}
    # Steps that fail at every value are infeasible problems (a conic solver agrees, issue 20);
    # the excess over a case's fewest failures is what the value itself costs.
    floor = {}
    for r in rows:
        floor[r["case"]] = min(floor.get(r["case"], r["not_solved"]), r["not_solved"])
    summary = []
    print(
        f"\n{'min_joule':>9s} {'not solved':>10s} {'excess':>7s} {'max |dP| %':>11s}"
        f" {'mean dP %':>10s}"
    )
    for value in values:
        sel = [r for r in rows if r["min_joule"] == value]
        rel = np.array([100.0 * (r["average_power_w"] / base[r["case"]] - 1.0) for r in sel])
        excess = [r["not_solved"] - floor[r["case"]] for r in sel]
        row = {
            "min_joule": value,
            "not_solved": int(sum(r["not_solved"] for r in sel)),
            "excess_not_solved": int(sum(excess)),
            "cases_with_excess": [r["case"] for r, e in zip(sel, excess, strict=True) if e],
            "max_abs_power_change_pct": float(np.abs(rel).max()),
            "mean_power_change_pct": float(rel.mean()),
        }
        summary.append(row)
        print(
            f"{value:9.0e} {row['not_solved']:10d} {row['excess_not_solved']:7d}"
            f" {row['max_abs_power_change_pct']:11.4f} {row['mean_power_change_pct']:10.4f}"
        )
    write_json(
        {"baseline": BASELINE, "phases": args.phases, "summary": summary, "rows": rows}, args.out
    )


if __name__ == "__main__":
    main()
