"""A walk over a seeded terrain course, piece by piece, with and without regeneration (not a
test).

Draws a course from ``numpy.random.default_rng(seed)`` within the default
:class:`~hexapod_env.model.terrain.CourseRanges` (or walks ``--segments``), walks it with the
zero-action plan (tripod, stop and go) at the commanded speed until the trunk is 1 m onto the
flat run-out, and reports for the whole walk and for each piece (the flat lead-in, every
segment, the run-out) the distance along x, the metered electrical energy and CoT, and the
share of the joints' mechanical work that is negative (ω τ < 0: what a regenerating drive can
take back). Each κ given walks the same course once (the energy QP plans with κ too), so the
downhill pieces show what regeneration saves there.

``--rough AMPLITUDE`` walks rough ground instead (:class:`~hexapod_env.model.terrain.
RoughGround` of that RMS height [m], ``--wavelength`` [m], seeded by ``--seed``) for
``--distance`` metres, as one piece.

Usage: PYTHONPATH=$PWD python benchmarks/course_walk.py [--seed 5] [--speed 0.1]
       [--kappa 0 1] [--segments 3,10 3,-10] [--json out.json]
       PYTHONPATH=$PWD python benchmarks/course_walk.py --rough 0.02 [--wavelength 0.6]
       [--distance 8] [--seed 5] [--kappa 0 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import write_json

from hexapod_env.energy import STANDARD_GRAVITY
from hexapod_env.model.terrain import Course, RoughGround, random_course
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig


def walk(course, speed: float, kappa: float, controller: str, end: float) -> dict:
    """One walk over ``course`` (a Course or RoughGround) until the trunk passes x = ``end``
    [m]; totals and per-piece figures (a rough ground is one piece)."""
    walker = Walker(
        PlannerConfig(speed=speed, terrain=course),
        WalkerConfig(controller=controller, kappa=kappa, record=False),
    )
    d, mass = walker.data, walker.mass
    segments = course.segments if isinstance(course, Course) else ()
    n_pieces = len(segments) + 2 if segments else 1
    energy, work_pos, work_neg = (np.zeros(n_pieces) for _ in range(3))
    x_in, x_out = np.full(n_pieces, np.nan), np.full(n_pieces, np.nan)
    limit = walker.steps_until(end / speed * 1.5)
    start, begin = walker.trunk_advance(), time.perf_counter()
    for _ in range(limit):
        x = float(d.qpos[0])
        piece = int(course.segment_index(x)) + 1 if segments else 0
        omega = d.qvel[6:].copy()
        e0 = walker.meter.energy
        if not walker.step():
            break
        power = omega * d.actuator_force  # the meter's convention: velocity before the step
        energy[piece] += walker.meter.energy - e0
        work_pos[piece] += power[power > 0].sum() * walker.dt
        work_neg[piece] -= power[power < 0].sum() * walker.dt
        x_in[piece] = x if np.isnan(x_in[piece]) else x_in[piece]
        x_out[piece] = float(d.qpos[0])
        if x > end:
            break
    result = walker.result()
    slopes = [0.0, *(s.slope_deg for s in segments), 0.0] if segments else [0.0]
    pieces = []
    for i in range(n_pieces):
        dist = x_out[i] - x_in[i] if not np.isnan(x_in[i]) else 0.0
        pieces.append(
            {
                "slope_deg": slopes[i],
                "distance": dist,
                "energy": energy[i],
                "cot": energy[i] / (mass * STANDARD_GRAVITY * dist) if dist > 0 else float("nan"),
                "negative_work_share": work_neg[i] / max(work_pos[i] + work_neg[i], 1e-12),
            }
        )
    return {
        "kappa": kappa,
        "distance": result.distance,
        "covered": float(d.qpos[0]) > end,
        "duration": result.duration,
        "average_speed": result.average_speed,
        "energy": result.energy,
        "average_power": result.average_power,
        "cot": result.cot,
        "stop_reason": result.stop_reason,
        "solver_status": result.solver_status,
        "max_slip": result.max_slip,
        "start_x": start,
        "negative_work_share": work_neg.sum() / max(work_pos.sum() + work_neg.sum(), 1e-12),
        "wall_s": time.perf_counter() - begin,
        "pieces": pieces,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--speed", type=float, default=0.1)
    parser.add_argument("--kappa", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--controller", default="energy")
    parser.add_argument(
        "--segments", nargs="*", help="length,slope pairs [m,deg] instead of a random course"
    )
    parser.add_argument("--rough", type=float, default=None, help="RMS height [m]")
    parser.add_argument("--wavelength", type=float, default=0.6)
    parser.add_argument("--distance", type=float, default=8.0)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    if args.rough is not None:
        course = RoughGround(args.rough, args.wavelength, args.seed)
        end = course.start + args.distance
        print(f"rough ground: {course}")
    elif args.segments:
        pairs = [tuple(float(v) for v in s.split(",")) for s in args.segments]
        course = Course.from_list(pairs, start=1.5)
    else:
        course = random_course(np.random.default_rng(args.seed))
    if isinstance(course, Course):
        end = course.end + 1.0
        print(f"course (seed {args.seed}): start {course.start} m, end {course.end:.2f} m")
        for i, s in enumerate(course.segments, 1):
            print(f"  segment {i}: {s.length:.2f} m at {s.slope_deg:+.2f} deg")
    runs = []
    for kappa in args.kappa:
        run = walk(course, args.speed, kappa, args.controller, end)
        runs.append(run)
        print(
            f"kappa {kappa:g}: distance {run['distance']:.3f} m (course covered: "
            f"{run['covered']}), {run['duration']:.1f} s, v {run['average_speed']:.4f} m/s, "
            f"E {run['energy']:.0f} J, P {run['average_power']:.1f} W, CoT {run['cot']:.4f}, "
            f"negative work {100 * run['negative_work_share']:.1f} %, stop "
            f"{run['stop_reason'] or 'none'}, max slip {1000 * run['max_slip']:.1f} mm, "
            f"solver {run['solver_status']}, wall {run['wall_s']:.0f} s"
        )
        for i, p in enumerate(run["pieces"]):
            last = len(run["pieces"]) - 1
            name = "lead-in" if i == 0 else ("run-out" if i == last else f"seg {i}")
            name = "all" if last == 0 else name
            print(
                f"  {name:8s} {p['slope_deg']:+6.2f} deg: {p['distance']:.2f} m, "
                f"E {p['energy']:.0f} J, CoT {p['cot']:.4f}, negative work "
                f"{100 * p['negative_work_share']:.1f} %"
            )
    if len(runs) > 1:
        base = runs[0]
        for run in runs[1:]:
            print(f"kappa {run['kappa']:g} vs {base['kappa']:g}, CoT by piece:")
            for i, (p, q) in enumerate(zip(base["pieces"], run["pieces"], strict=True)):
                change = 100 * (q["cot"] / p["cot"] - 1) if p["cot"] > 0 else float("nan")
                print(f"  piece {i} ({p['slope_deg']:+.2f} deg): {change:+.1f} %")
    if args.json:
        write_json({"course": repr(course), "runs": runs}, args.json)


if __name__ == "__main__":
    main()
