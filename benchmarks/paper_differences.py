"""Issue 20, points 5 and 6: readings that might explain two gaps to the paper (not a test).

Point 5: on the 20° slope our energy QP saves ~0.9 % against the torque QP and the
pseudo-inverse in the numerical study where the paper has 4–6.5 %, and its CoT is 0.503
against 0.409. Each variant below replays the quasi-static numerical study (ideal drives, as
Table 3) on 20° at 0.1 m/s with the three QPs and reports power, CoT and the savings: the
trunk parallel to the slope (ours) or levelled, a lower or higher trunk, feet placed nearer or
further out, and the robot mass the paper quotes (330 kg instead of Table 2's 319.9 kg).

Point 6: the energy QP's F_t/F_n on flat ground, 0.052 / 0.057 (LF / RH) in the quasi-static
replay against the paper's 0.104 / 0.113 (Fig. 6). The same forces give different averages
depending on how the ratio is formed; this prints several forms for the three QPs.

With the ideal drives (R = 0) the energy objective is linear in τ and its optimum is not
unique: the Joule floor of the objective (``EnergyQP(min_joule=...)``) picks one point of the
optimal set, and with it the forces. The third part replays flat and 20° at 0.1 m/s (6 phases
by default) with larger floors: power (metered without any Joule term) and F_t/F_n.

Usage: python benchmarks/paper_differences.py [--phases 2] [--parts slope,ratio,floor]
[--out FILE.json]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from common import write_json

from hexapod_env.control.problem import contact_frame
from hexapod_env.experiments.replay import replay
from hexapod_env.model.motors import IDEAL_MOTORS
from hexapod_env.model.robot import terrain_normal
from hexapod_env.planner import PlannerConfig

QP = ("energy", "torque", "pinv")
G = 9.81
LEGS = {"LF": 0, "RH": 5}
PLANS = {
    "ours (trunk parallel to the slope)": {},
    "trunk levelled (pitch 20° nose down vs the slope)": {"body_pitch": math.radians(20.0)},
    "trunk half levelled (pitch 10°)": {"body_pitch": math.radians(10.0)},
    "trunk 0.45 m high": {"body_height": 0.45},
    "trunk 0.60 m high": {"body_height": 0.60},
    "feet 0.1 m nearer the trunk": {"stance_width": -0.1},
    "feet 0.1 m further out": {"stance_width": 0.1},
}


def slope_variants(phases: int) -> list[dict]:
    """Point 5: power, CoT and savings of each plan variant on 20° at 0.1 m/s."""
    rows = []
    for label, change in PLANS.items():
        cfg = PlannerConfig(speed=0.1, slope_deg=20.0, **change)
        res = {c: replay(cfg, c, phases, IDEAL_MOTORS, quasi_static=True) for c in QP}
        power = {c: r.average_power for c, r in res.items()}
        mass = res["energy"].energy / (res["energy"].cot * G * res["energy"].distance)
        row = {
            "plan": label,
            **{f"power_{c}_W": p for c, p in power.items()},
            "cot_energy": res["energy"].cot,
            "cot_energy_330kg": res["energy"].cot * mass / 330.0,
            "saving_vs_torque_pct": 100.0 * (1.0 - power["energy"] / power["torque"]),
            "saving_vs_pinv_pct": 100.0 * (1.0 - power["energy"] / power["pinv"]),
            "not_solved": {
                c: sum(r.solver_status.values()) - r.solver_status.get("solved", 0)
                for c, r in res.items()
            },
        }
        rows.append(row)
        print(
            f"{label:50s} P {power['energy']:7.1f} / {power['torque']:7.1f} / "
            f"{power['pinv']:7.1f} W  CoT {row['cot_energy']:.3f} "
            f"(330 kg: {row['cot_energy_330kg']:.3f})  saving vs torque "
            f"{row['saving_vs_torque_pct']:+.2f} %, vs pinv {row['saving_vs_pinv_pct']:+.2f} %"
        )
    return rows


def ratio_forms(forces: np.ndarray, stance: np.ndarray, leg: int) -> dict[str, float]:
    """F_t/F_n of one leg over its loaded stance samples (flat ground: world = contact frame)."""
    f = forces[:, leg]
    mask = stance[:, leg] & (f[:, 2] > 1.0)
    ft2, fn = np.hypot(f[mask, 0], f[mask, 1]), f[mask, 2]
    ft1 = np.abs(f[mask, 0]) + np.abs(f[mask, 1])
    return {
        "mean of ratios (ours)": float(np.mean(ft2 / fn)),
        "ratio of means": float(ft2.mean() / fn.mean()),
        "mean of ratios, |Fx|+|Fy|": float(np.mean(ft1 / fn)),
        "mean |Fx|/Fn": float(np.mean(np.abs(f[mask, 0]) / fn)),
        "median of ratios": float(np.median(ft2 / fn)),
        "mean over samples with Fn > 10 % of the peak": float(
            np.mean((ft2 / fn)[fn > 0.1 * fn.max()])
        ),
    }


def ratio_variants(phases: int) -> list[dict]:
    """Point 6: the forms of F_t/F_n for the three QPs, quasi-static and dynamic, flat."""
    rows = []
    for quasi in (True, False):
        cfg = PlannerConfig(speed=0.1, body_motion="stop_and_go" if quasi else "continuous")
        for c in QP:
            res = replay(cfg, c, phases, IDEAL_MOTORS, quasi_static=quasi)
            for name, leg in LEGS.items():
                forms = ratio_forms(res.forces, res.stance, leg)
                rows.append({"quasi_static": quasi, "controller": c, "leg": name, **forms})
                print(
                    f"{'qs ' if quasi else 'dyn'} {c:6s} {name}: "
                    + ", ".join(f"{k} {v:.3f}" for k, v in forms.items())
                )
    return rows


FLOORS = (1e-8, 1e-6, 1e-5, 3e-5, 1e-4, 3e-4)
"""Joule floors of the third part [W/(N·m)²]; 1e-6 is the default (MIN_JOULE), 1e-8 the old."""


def _ratio(res, leg: int, slope: float) -> float:
    """Mean F_t/F_n of a leg over its loaded stance samples, in the contact frame."""
    f = res.forces[:, leg] @ contact_frame(terrain_normal(slope))
    mask = res.stance[:, leg] & (f[:, 2] > 1.0)
    return float(np.mean(np.hypot(f[mask, 0], f[mask, 1]) / f[mask, 2]))


def floor_variants(phases: int) -> list[dict]:
    """Part 3: the energy QP's power and F_t/F_n against its objective's Joule floor."""
    rows = []
    for slope in (0.0, 20.0):
        cfg = PlannerConfig(speed=0.1, slope_deg=slope)
        ref = {
            c: replay(cfg, c, phases, IDEAL_MOTORS, quasi_static=True) for c in ("torque", "pinv")
        }
        for floor in FLOORS:
            res = replay(
                cfg,
                "energy",
                phases,
                IDEAL_MOTORS,
                quasi_static=True,
                controller_options={"min_joule": floor},
            )
            row = {
                "slope_deg": slope,
                "min_joule": floor,
                "power_W": res.average_power,
                "cot": res.cot,
                "saving_vs_torque_pct": 100.0
                * (1.0 - res.average_power / ref["torque"].average_power),
                "saving_vs_pinv_pct": 100.0 * (1.0 - res.average_power / ref["pinv"].average_power),
                "ft_fn_LF": _ratio(res, LEGS["LF"], slope),
                "ft_fn_RH": _ratio(res, LEGS["RH"], slope),
                "status": res.solver_status,
            }
            rows.append(row)
            print(
                f"{slope:4.0f} deg floor {floor:.0e}: P {row['power_W']:.2f} W,"
                f" CoT {row['cot']:.4f},"
                f" saving vs torque {row['saving_vs_torque_pct']:+.2f} %, vs pinv"
                f" {row['saving_vs_pinv_pct']:+.2f} %, F_t/F_n {row['ft_fn_LF']:.3f} /"
                f" {row['ft_fn_RH']:.3f}",
                flush=True,
            )
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=2, help="gait phases per replay")
    parser.add_argument("--parts", default="slope,ratio,floor")
    parser.add_argument("--out", default="benchmarks/results/paper_differences.json")
    args = parser.parse_args(argv)
    parts = {"slope": slope_variants, "ratio": ratio_variants, "floor": floor_variants}
    chosen = args.parts.split(",")
    results = {name: parts[name](args.phases) for name in chosen}
    write_json({"phases": args.phases, **results}, args.out)


if __name__ == "__main__":
    main()
