"""How well the wave gait walks at its defaults, by speed and slope (issue 20; not a test).

The wave gait swings one leg per phase, so that leg covers six step lengths in one phase's
swing: its swing accelerations grow with v² / step length. For each speed and slope this
walks the energy QP closed loop at the gait's defaults and reports the stop reason, the
achieved speed, the largest stance-foot slip, the controller's statuses and the largest
optimiser torque of a swing joint over its limit (sampled at every solve).

Usage: python benchmarks/wave_gait_speeds.py [--phases 6] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from common import write_json

from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig


def walk(speed: float, slope: float, phases: int) -> dict:
    """One walk of ``phases`` phases; the swing torques are read after every solve."""
    walker = Walker(
        PlannerConfig(gait="wave", speed=speed, slope_deg=slope),
        WalkerConfig(controller="energy", record=False, fast=False),
    )
    limit = walker.controller.tau_limit
    end = phases * walker.planner.phase_duration
    worst = 0.0
    last = None
    while walker.time < end - 0.5 * walker.dt and walker.step():
        out = walker.last_output
        if out is not None and out is not last:
            swing = ~np.repeat(walker.last_plan.stance, 3)
            ratio = np.abs(out.tau_opt[swing]) / limit[swing]
            worst = max(worst, float(ratio.max(initial=0.0)))
            last = out
    res = walker.result()
    return {
        "speed": speed,
        "slope_deg": slope,
        "stop_reason": res.stop_reason,
        "average_speed": res.average_speed,
        "max_slip_m": res.max_slip,
        "solver_status": res.solver_status,
        "max_swing_torque_over_limit": worst,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=6)
    parser.add_argument("--out", default="benchmarks/results/wave_gait_speeds.json")
    args = parser.parse_args(argv)
    rows = []
    for speed, slope in itertools.product((0.05, 0.1, 0.15, 0.2, 0.3), (0.0, 10.0)):
        row = walk(speed, slope, args.phases)
        rows.append(row)
        print(
            f"{speed:4.2f} m/s {slope:4.0f} deg: stop '{row['stop_reason']}', speed"
            f" {row['average_speed']:.3f} m/s, slip {100 * row['max_slip_m']:.1f} cm, swing"
            f" |tau|/limit {row['max_swing_torque_over_limit']:.2f}, {row['solver_status']}",
            flush=True,
        )
    write_json({"phases": args.phases, "rows": rows}, args.out)


if __name__ == "__main__":
    main()
