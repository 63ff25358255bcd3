"""Stand ElSpider in its home stance under a controller and meter the electrical power.

Usage: ``python -m hexapod_env.experiments.stand --seconds 3 --controller pd``
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import mujoco
import numpy as np

from hexapod_env.control.base import ControlTarget
from hexapod_env.dynamics import MujocoDynamics
from hexapod_env.energy import EnergyMeter, cost_of_transport
from hexapod_env.model import robot


@dataclass
class StandResult:
    """Outcome of a standing run.

    Attributes:
        seconds: Simulated time [s]. energy: Metered energy [J]. average_power: [W].
        min_height, max_height: Trunk-centre height range [m]. warnings: MuJoCo warnings.
        distance: Horizontal trunk displacement [m]. cot: Cost of transport (inf at rest).
    """

    seconds: float
    energy: float
    average_power: float
    min_height: float
    max_height: float
    warnings: int
    distance: float
    cot: float


def stand(controller, seconds: float = 3.0, slope_deg: float = 0.0) -> StandResult:
    """Hold the home stance with all six feet down for ``seconds`` of simulated time."""
    if not np.isfinite(seconds) or seconds <= 0:
        raise ValueError(f"seconds must be > 0, got {seconds!r}")
    model = robot.load_model(slope_deg)
    data = mujoco.MjData(model)
    data.qpos[:] = robot.home_qpos(model, slope_deg)
    dyn = MujocoDynamics(model)
    meter = EnergyMeter(controller.power_model)
    stance = tuple(range(robot.N_LEGS))
    target = ControlTarget(
        stance,
        np.zeros(robot.N_JOINTS),
        np.zeros(robot.N_JOINTS),
        np.zeros(24),
        robot.terrain_normal(slope_deg),
    )
    start = data.qpos[:3].copy()
    heights = []
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step1(model, data)
        out = controller.compute(dyn.compute(data, stance, False), data.qpos, data.qvel, target)
        data.ctrl[:] = out.tau
        meter.update(data.qvel[6:], out.tau, model.opt.timestep)
        mujoco.mj_step2(model, data)
        heights.append(data.qpos[:3] @ robot.terrain_normal(slope_deg))
    distance = float(np.linalg.norm((data.qpos[:3] - start)[:2]))
    return StandResult(
        seconds=meter.time,
        energy=meter.energy,
        average_power=meter.average_power,
        min_height=min(heights),
        max_height=max(heights),
        warnings=int(sum(w.number for w in data.warning)),
        distance=distance,
        cot=cost_of_transport(meter.energy, sum(model.body_mass), distance)
        if distance > 1e-3
        else float("inf"),
    )


def main(argv=None) -> None:
    from hexapod_env.control import make_controller

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated time [s]")
    parser.add_argument("--controller", default="pd", help="pd, energy, torque or pinv")
    parser.add_argument("--slope", type=float, default=0.0, help="terrain slope [deg]")
    args = parser.parse_args(argv)
    res = stand(make_controller(args.controller), args.seconds, args.slope)
    print(f"controller {args.controller}: stood {res.seconds:.2f} s on a {args.slope:g} deg slope")
    print(f"  trunk height {res.min_height:.4f}..{res.max_height:.4f} m, warnings {res.warnings}")
    print(f"  energy {res.energy:.1f} J, average power {res.average_power:.1f} W")
    print(f"  distance {res.distance:.4f} m, CoT {res.cot:.3g} (infinite when standing still)")


if __name__ == "__main__":
    main()
