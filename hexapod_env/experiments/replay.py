"""The paper's numerical simulation (Sec. III-C, Table 3): a kinematic replay of the plan.

The robot follows the plan exactly (perfect tracking, no physics): at each instant the state
is set from the planner, the controller's optimiser term distributes the forces for the
planned acceleration, and the power model is evaluated at the planned joint velocities. The
paper assumes 100 % mechanical efficiency here; pass ``motors=IDEAL_MOTORS`` for that.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hexapod_env.control import ForceLimits, make_controller
from hexapod_env.dynamics import make_dynamics
from hexapod_env.energy import EnergyMeter, PowerModel, cost_of_transport
from hexapod_env.model import robot
from hexapod_env.model.motors import IDEAL_MOTORS, RobotMotors
from hexapod_env.planner import Planner, PlannerConfig
from hexapod_env.walker.plan_state import plan_target, set_plan_state

FRICTION_FRAMES = ("terrain", "world")
"""Frames of the friction pyramid a replay accepts (``replay(friction_frame=...)``)."""


@dataclass
class ReplayResult:
    """Outcome of a kinematic replay.

    Attributes:
        duration [s], distance [m], energy [J], average_power [W], cot [-],
        solver_status: calls per status name,
        time (n,) [s], power (n,) [W], forces (n, 6, 3) planned contact forces, world [N],
        stance (n, 6).
    """

    duration: float
    distance: float
    energy: float
    average_power: float
    cot: float
    solver_status: dict[str, int]
    time: np.ndarray
    power: np.ndarray
    forces: np.ndarray
    stance: np.ndarray


def replay(
    planner_config: PlannerConfig,
    controller: str = "energy",
    n_phases: int = 10,
    motors: RobotMotors = IDEAL_MOTORS,
    kappa: float = 0.0,
    limits: ForceLimits | None = None,
    dt: float = 1e-3,
    dynamics: str = "mujoco",
    quasi_static: bool = False,
    controller_options: dict | None = None,
    friction_frame: str = "terrain",
    meter_motors: RobotMotors | None = None,
) -> ReplayResult:
    """Replay ``n_phases`` of the plan through ``controller`` (``pd`` is not applicable).

    Args:
        planner_config: Gait, speed, posture and slope.
        controller: ``"energy"``, ``"torque"`` or ``"pinv"``.
        n_phases: Whole phases to replay.
        motors: Motor constants of the power model (default: the paper's ideal drives).
        kappa: Regeneration fraction.
        limits: Friction and normal-force floor of the QPs.
        dt: Sampling step [s].
        dynamics: ``"mujoco"`` or ``"pinocchio"``.
        quasi_static: Distribute gravity alone (q̈_d = 0 and no velocity-dependent forces in
            eq. 1) while the power model still uses the planned joint velocities. Table 3's
            power grows linearly with speed (constant CoT), which is what this regime gives;
            with the full dynamics the swing legs' inertia adds power that grows with v³.
        controller_options: Further keyword arguments of the controller's class (e.g.
            ``{"min_joule": 1e-6}`` for the energy QP, ``{"solver": "osqp"}``).
        friction_frame: Normal of the unilateral constraint and the friction pyramid (eqs.
            34-36): ``"terrain"`` (the default: the slope's normal) or ``"world"`` (world z on
            any slope, a reading of the paper's cone on a slope; issue 20).
        meter_motors: Motor constants of the power meter alone; None (the default) meters with
            ``motors``, the controller's. Other drives here separate the objective's Joule
            weight from the copper loss that is metered (issue 20).
    """
    if controller == "pd":
        raise ValueError("controller must be energy, torque or pinv for a replay (pd has no model)")
    if int(n_phases) != n_phases or n_phases < 1:
        raise ValueError(f"n_phases must be an integer >= 1, got {n_phases!r}")
    model = robot.load_model(planner_config.slope_deg)
    data = mujoco.MjData(model)
    index = robot.RobotIndex(model)
    if friction_frame not in FRICTION_FRAMES:
        raise ValueError(f"friction_frame must be one of {FRICTION_FRAMES}, got {friction_frame!r}")
    if friction_frame == "world":
        normal = np.array([0.0, 0.0, 1.0])
    else:
        normal = robot.terrain_normal(planner_config.slope_deg)
    planner = Planner(planner_config)
    ctrl = make_controller(
        controller,
        motors=motors,
        kappa=kappa,
        limits=limits or ForceLimits(),
        **(controller_options or {}),
    )
    dyn_backend = make_dynamics(dynamics, model)
    if meter_motors is None:
        meter = EnergyMeter(ctrl.power_model)
    elif isinstance(meter_motors, RobotMotors):
        meter = EnergyMeter(PowerModel(meter_motors, kappa))
    else:
        raise TypeError(f"meter_motors must be RobotMotors or None, got {meter_motors!r}")
    n = int(round(n_phases * planner.phase_duration / dt))
    times, powers = np.empty(n), np.empty(n)
    forces, stances = np.zeros((n, robot.N_LEGS, 3)), np.zeros((n, robot.N_LEGS), bool)
    status: dict[str, int] = {}
    x0 = None
    for i in range(n):
        t = i * dt
        plan = planner.sample(t)
        set_plan_state(model, data, plan)
        if quasi_static:
            data.qvel[:] = 0.0
        mujoco.mj_fwdPosition(model, data)
        mujoco.mj_fwdVelocity(model, data)
        target = plan_target(plan, data.xmat[index.trunk_body], normal)
        if quasi_static:
            target.qdd = np.zeros_like(target.qdd)
        dyn = dyn_backend.compute(data, target.stance, with_jdot=False)
        tau, lam, info = ctrl.optimise(dyn, data.qvel, target)
        status[info.status] = status.get(info.status, 0) + 1
        forces[i, list(target.stance)] = lam.reshape(-1, 3)
        powers[i] = meter.update(plan.qd, tau, dt)  # planned velocity: perfect tracking
        times[i], stances[i] = t, plan.stance
        if x0 is None:
            x0 = plan.body_position.copy()
    end = planner.sample(n * dt).body_position
    axis = robot.terrain_rotation(planner_config.slope_deg)[:, 0]
    distance = float((end - x0) @ axis)
    return ReplayResult(
        duration=meter.time,
        distance=distance,
        energy=meter.energy,
        average_power=meter.average_power,
        cot=cost_of_transport(meter.energy, float(model.body_mass.sum()), distance),
        solver_status=status,
        time=times,
        power=powers,
        forces=forces,
        stance=stances,
    )
