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

Fourth part (``frames``, point 5 continued): the friction pyramid (eqs. 34-36) written with
world z as its normal instead of the slope's, footholds shifted along the slope (centred under
the centre of mass projected along gravity, or uphill), a larger friction coefficient, and
their combinations; 0.1 m/s and, for the first rows, 0.3 m/s.

Fifth part (``closed``, point 6 continued): the closed-loop walk of Fig. 17 (energy QP, flat
and 10°, 0.133 m/s, the default drives) stepped by hand to take apart its F_t/F_n: measured
against planned contact forces, the PD term's share of the applied torque, the tracking error
and the slip, against the same plan replayed quasi-statically and with the full dynamics with
the default drives (the objective alone) and closed loop with nearly ideal drives.

Sixth part (``meter``, point 6): the full-dynamics replay of the closed-loop plan with the
QP's drives of a smaller winding resistance than the metered ones (``replay(meter_motors=...)``):
power and F_t/F_n when the objective's Joule weight is smaller than the copper loss metered.

Usage: PYTHONPATH=. python benchmarks/paper_differences.py [--phases 2]
[--parts slope,ratio,floor,frames,closed,meter] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from common import write_json

from hexapod_env.control import ForceLimits
from hexapod_env.control.problem import contact_frame
from hexapod_env.experiments.replay import replay
from hexapod_env.model.motors import DEFAULT_MOTORS, IDEAL_MOTORS
from hexapod_env.model.robot import GEOMETRY, terrain_normal
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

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


GRAVITY_SHIFT = -GEOMETRY.home_height * math.tan(math.radians(20.0))
"""Stance shift along the slope that centres the support polygon under the centre of mass
projected along gravity on 20° [m] (negative: downhill)."""
FRAMES = {
    "ours (terrain-frame pyramid, feet centred along the normal)": ({}, {}),
    "pyramid in the world frame (normal = world z)": ({}, {"friction_frame": "world"}),
    f"stance centred under the CoM along gravity (shift {GRAVITY_SHIFT:+.3f} m)": (
        {"stance_shift": GRAVITY_SHIFT},
        {},
    ),
    "stance shifted 0.1 m downhill": ({"stance_shift": -0.1}, {}),
    "stance shifted 0.1 m uphill": ({"stance_shift": 0.1}, {}),
    "stance shifted 0.2 m uphill": ({"stance_shift": 0.2}, {}),
    "world-frame pyramid + stance centred along gravity": (
        {"stance_shift": GRAVITY_SHIFT},
        {"friction_frame": "world"},
    ),
    "friction coefficient 0.8 instead of 0.6": ({}, {"limits": ForceLimits(friction=0.8)}),
    "friction coefficient 1.0 instead of 0.6": ({}, {"limits": ForceLimits(friction=1.0)}),
}
FAST_ROWS = 3
"""The first rows of :data:`FRAMES` also replayed at 0.3 m/s."""


def _saturation(res, normal: np.ndarray, mu: float) -> float:
    """Share of loaded stance samples on which a row of the friction pyramid (36) binds
    (|F_x| + |F_y| within 1 % of μ F_n in the frame of ``normal``, the QP's) [-]."""
    f = res.forces @ contact_frame(normal)
    mask = res.stance & (f[..., 2] > 1.0)
    edge = (np.abs(f[..., 0]) + np.abs(f[..., 1])) / np.where(mask, f[..., 2], 1.0)
    return float(np.mean(edge[mask] > 0.99 * mu))


def frame_variants(phases: int) -> list[dict]:
    """Part 4: friction-pyramid frame, footholds and friction on 20°, quasi-static, ideal."""
    rows = []
    for k, (label, (plan, opts)) in enumerate(FRAMES.items()):
        for speed in (0.1, 0.3) if k < FAST_ROWS else (0.1,):
            cfg = PlannerConfig(speed=speed, slope_deg=20.0, **plan)
            res = {c: replay(cfg, c, phases, IDEAL_MOTORS, quasi_static=True, **opts) for c in QP}
            power = {c: r.average_power for c, r in res.items()}
            e = res["energy"]
            mass = e.energy / (e.cot * G * e.distance)
            mu = opts.get("limits", ForceLimits()).friction
            world = opts.get("friction_frame") == "world"
            normal = np.array([0.0, 0.0, 1.0]) if world else terrain_normal(20.0)
            row = {
                "plan": label,
                "speed": speed,
                **{f"power_{c}_W": p for c, p in power.items()},
                "cot_energy": e.cot,
                "cot_energy_330kg": e.cot * mass / 330.0,
                "saving_vs_torque_pct": 100.0 * (1.0 - power["energy"] / power["torque"]),
                "saving_vs_pinv_pct": 100.0 * (1.0 - power["energy"] / power["pinv"]),
                "ft_fn_LF": _ratio(e, LEGS["LF"], 20.0),
                "ft_fn_RH": _ratio(e, LEGS["RH"], 20.0),
                "ft_fn_LF_RH_by_controller": {
                    c: [_ratio(r, LEGS["LF"], 20.0), _ratio(r, LEGS["RH"], 20.0)]
                    for c, r in res.items()
                },
                "friction_bound_share": {c: _saturation(r, normal, mu) for c, r in res.items()},
                "not_solved": {
                    c: sum(r.solver_status.values()) - r.solver_status.get("solved", 0)
                    for c, r in res.items()
                },
            }
            rows.append(row)
            print(
                f"{label:62s} {speed:.1f} m/s P {power['energy']:7.1f} / {power['torque']:7.1f}"
                f" / {power['pinv']:7.1f} W  CoT {row['cot_energy']:.3f} (330 kg:"
                f" {row['cot_energy_330kg']:.3f})  saving {row['saving_vs_torque_pct']:+.2f} %"
                f" / {row['saving_vs_pinv_pct']:+.2f} %  F_t/F_n LF/RH (e, t, p) "
                + ", ".join(
                    f"{a:.3f}/{b:.3f}" for a, b in row["ft_fn_LF_RH_by_controller"].values()
                )
                + "  bound "
                + " / ".join(f"{v:.2f}" for v in row["friction_bound_share"].values())
                + f"  not solved {row['not_solved']}",
                flush=True,
            )
    return rows


R_SCALES = (0.3, 0.1, 0.03)
"""Further winding-resistance factors of the closed-loop energy QP on flat ground [-]."""
CLOSED_SPEED = 0.133
"""Commanded speed of the closed-loop study (CampaignConfig.closed_speed) [m/s]."""


def _leg_ratios(
    forces: np.ndarray, mask: np.ndarray, rot: np.ndarray, form: str = "mean"
) -> dict[str, float]:
    """F_t/F_n of LF and RH over ``mask`` (n, 6) with F_n > 1 N, contact frame: the mean of
    the ratios (``"mean"``, the campaign's), their median or the ratio of the means."""
    out = {}
    for name, leg in LEGS.items():
        f = forces[:, leg] @ rot
        m = mask[:, leg] & (f[:, 2] > 1.0)
        ft, fn = np.hypot(f[m, 0], f[m, 1]), f[m, 2]
        value = {"mean": np.mean(ft / fn), "median": np.median(ft / fn)}.get(form)
        out[name] = float(ft.mean() / fn.mean() if value is None else value)
    return out


def closed_walk(slope: float, phases: int, controller: str = "energy", motors=DEFAULT_MOTORS):
    """One closed-loop walk stepped by hand: traces plus each step's optimiser torque."""
    walker = Walker(
        PlannerConfig(speed=CLOSED_SPEED, slope_deg=slope),
        WalkerConfig(controller=controller, motors=motors, record=True),
    )
    n = int(round(phases * walker.planner.phase_duration / walker.dt))
    tau_opt = np.zeros((n, 18))
    for i in range(n):
        if not walker.step():
            tau_opt = tau_opt[:i]
            break
        tau_opt[i] = walker.last_output.tau_opt
    return walker, walker.result(), tau_opt


def closed_variants(phases: int) -> list[dict]:
    """Part 5: what drives the energy QP's closed-loop F_t/F_n (Fig. 17)."""
    rows = []
    for slope in (0.0, 10.0):
        rot = contact_frame(terrain_normal(slope))
        cfg = PlannerConfig(speed=CLOSED_SPEED, slope_deg=slope)
        for label, regime in (("replay quasi-static", True), ("replay full dynamics", False)):
            for motors, mname in ((DEFAULT_MOTORS, "default"), (IDEAL_MOTORS, "ideal")):
                res = replay(cfg, "energy", phases, motors, quasi_static=regime)
                r = _leg_ratios(res.forces, res.stance, rot)
                rows.append({"slope": slope, "case": f"{label}, {mname} drives", **r})
                print(f"{slope:4.0f} deg {label}, {mname} drives: F_t/F_n {r}", flush=True)
        walks = [
            ("energy", DEFAULT_MOTORS, "default"),
            ("energy", DEFAULT_MOTORS.scaled(resistance=1e-3), "R x 1e-3"),
            ("torque", DEFAULT_MOTORS, "default"),
        ]
        if slope == 0.0:
            walks += [
                ("energy", DEFAULT_MOTORS.scaled(resistance=k), f"R x {k:g}") for k in R_SCALES
            ]
        for controller, motors, mname in walks:
            walker, res, tau_opt = closed_walk(slope, phases, controller, motors)
            tr = walker.traces.arrays()
            stance = tr["stance"]
            solved = np.asarray(tr["status"]) == "solved"
            measured = _leg_ratios(tr["contact_forces"], stance, rot)
            planned = _leg_ratios(tr["planned_forces"], stance & solved[:, None], rot)
            # Stance-joint torques: applied (actuator) vs the optimiser's term of eq. (41).
            joint_stance = np.repeat(stance, 3, axis=1)
            tau = tr["tau"][: len(tau_opt)]
            pd = tau - tau_opt
            js = joint_stance[: len(tau_opt)]
            pd_share = float(np.linalg.norm(pd[js]) / np.linalg.norm(tau[js]))
            rel = np.abs(tr["contact_forces"] - tr["planned_forces"])[stance & solved[:, None]]
            row = {
                "slope": slope,
                "case": f"closed loop {controller}, {mname} drives",
                "measured": measured,
                "measured_median": _leg_ratios(tr["contact_forces"], stance, rot, "median"),
                "measured_ratio_of_means": _leg_ratios(tr["contact_forces"], stance, rot, "ratio"),
                "planned": planned,
                "pd_share_stance_rms": pd_share,
                "mean_abs_force_error_N": float(rel.mean()),
                "mean_tracking_error_rad": float(np.mean(tr["tracking_error"])),
                "max_tracking_error_rad": res.max_tracking_error,
                "max_slip_m": res.max_slip,
                "average_power_W": res.average_power,
                "stop_reason": res.stop_reason,
            }
            rows.append(row)
            print(
                f"{slope:4.0f} deg {row['case']}: measured {measured} (median"
                f" {row['measured_median']}, ratio of means {row['measured_ratio_of_means']}),"
                f" planned {planned}, PD"
                f" share {pd_share:.3f}, |ΔF| {row['mean_abs_force_error_N']:.1f} N, tracking"
                f" {row['mean_tracking_error_rad']:.4f} / {res.max_tracking_error:.4f} rad,"
                f" slip {res.max_slip:.4f} m, P {res.average_power:.1f} W {res.stop_reason}",
                flush=True,
            )
    return rows


def meter_variants(phases: int) -> list[dict]:
    """Part 6: the QP's Joule weight apart from the metered copper loss (flat, 0.133 m/s, full
    dynamics replay: the forces the closed loop plans, part 5): the QP with drives of R × k,
    the meter with the default drives."""
    rows = []
    rot = contact_frame(terrain_normal(0.0))
    cfg = PlannerConfig(speed=CLOSED_SPEED)
    for k in (1.0, 0.3, 0.1, 0.03, 1e-3):
        qp_motors = DEFAULT_MOTORS if k == 1.0 else DEFAULT_MOTORS.scaled(resistance=k)
        res = replay(cfg, "energy", phases, qp_motors, meter_motors=DEFAULT_MOTORS)
        r = _leg_ratios(res.forces, res.stance, rot)
        row = {"qp_resistance_scale": k, "power_W": res.average_power, "cot": res.cot, **r}
        rows.append(row)
        print(
            f"QP drives R x {k:g}, meter default: P {res.average_power:.1f} W, CoT"
            f" {res.cot:.3f}, F_t/F_n {r['LF']:.3f} / {r['RH']:.3f}  {res.solver_status}",
            flush=True,
        )
    for c in ("torque", "pinv"):
        res = replay(cfg, c, phases, DEFAULT_MOTORS)
        r = _leg_ratios(res.forces, res.stance, rot)
        rows.append({"controller": c, "power_W": res.average_power, "cot": res.cot, **r})
        print(f"{c}, default drives: P {res.average_power:.1f} W, F_t/F_n {r}", flush=True)
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=2, help="gait phases per replay")
    parser.add_argument("--parts", default="slope,ratio,floor,frames,closed,meter")
    parser.add_argument("--out", default="benchmarks/results/paper_differences.json")
    args = parser.parse_args(argv)
    parts = {
        "slope": slope_variants,
        "ratio": ratio_variants,
        "floor": floor_variants,
        "frames": frame_variants,
        "closed": closed_variants,
        "meter": meter_variants,
    }
    chosen = args.parts.split(",")
    results = {name: parts[name](args.phases) for name in chosen}
    write_json({"phases": args.phases, **results}, args.out)


if __name__ == "__main__":
    main()
