"""Eq. (41) inside MuJoCo's actuators, so that its PD term runs at the physics rate in C.

    τ = Opt + K_P (q_d − q) + K_D (q̇_d − q̇)                                          (41)

splits into a part known when the optimiser runs and a part that needs the state of every
physics step:

    τ = u − K_P q − K_D q̇,      u = Opt + K_P q_d + K_D q̇_d.

Each joint motor becomes an affine actuator, force = u + b₁ q + b₂ q̇ with b₁ = −K_P and
b₂ = −K_D, clamped to the motor's torque limit (``forcerange``, eq. 33); the walker writes
only the control u. MuJoCo evaluates that at every step from the measured q, q̇ (explicitly:
the Euler integrator does not treat actuator velocity terms implicitly), so with the planner
sampled every step this is eq. (41) exactly, up to rounding.

Between two optimiser solves (``qp_every`` > 1) the joint references follow the second-order
expansion of the plan sample taken at the solve,

    q_d(t₀ + s) ≈ q_d + s q̇_d + ½ s² q̈_d,     q̇_d(t₀ + s) ≈ q̇_d + s q̈_d,

whose error over a few milliseconds is ⅙ s³ q⃛_d (below 1e-6 rad for s ≤ 3 ms here), so
the planner, like the optimiser, runs once per solve instead of once per physics step.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hexapod_env.jit import kernel


def use_pd_actuators(model: mujoco.MjModel, kp, kd, tau_limit) -> None:
    """Turn the model's joint motors into the affine actuators of eq. (41), in place.

    Args:
        model: Model whose actuators are the 18 joint motors (gear 1), in joint order.
        kp, kd: PD gains per joint [N·m/rad, N·m·s/rad].
        tau_limit: Symmetric torque limit per joint [N·m]; the applied force is clamped to it.
    """
    n = model.nu
    kp, kd, tau_limit = (np.broadcast_to(np.asarray(a, float), (n,)) for a in (kp, kd, tau_limit))
    if not np.all(model.actuator_gear[:, 0] == 1.0):
        raise ValueError("use_pd_actuators needs joint motors with gear 1")
    model.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
    model.actuator_gainprm[:, :] = 0.0
    model.actuator_gainprm[:, 0] = 1.0
    model.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_biasprm[:, :] = 0.0
    model.actuator_biasprm[:, 1] = -kp
    model.actuator_biasprm[:, 2] = -kd
    model.actuator_ctrllimited[:] = 0
    model.actuator_forcelimited[:] = 1
    model.actuator_forcerange[:, 0] = -tau_limit
    model.actuator_forcerange[:, 1] = tau_limit


@kernel
def reference_controls(tau_opt, kp, kd, q, qd, qdd, dt, controls, q_ref) -> bool:
    """Controls u of the next ``len(controls)`` physics steps, and their position references.

    Row i is ``Opt + K_P q_d(s) + K_D q̇_d(s)`` at s = i·dt along the second-order expansion
    of the plan sample (q, qd, qdd) (module docstring); ``q_ref[i]`` is that q_d(s).

    Returns:
        False if any control is not finite (the caller must not apply them).
    """
    finite = True
    for i in range(controls.shape[0]):
        s = i * dt
        for j in range(q.shape[0]):
            q_d = q[j] + s * qd[j] + 0.5 * s * s * qdd[j]
            qd_d = qd[j] + s * qdd[j]
            u = tau_opt[j] + kp[j] * q_d + kd[j] * qd_d
            finite = finite and math.isfinite(u)
            controls[i, j] = u
            q_ref[i, j] = q_d
    return finite


@kernel
def torque_control(tau, kp, kd, q, qd, control) -> bool:
    """The control u under which the affine actuators apply exactly ``tau`` at state (q, q̇).

    Returns:
        False if it is not finite.
    """
    finite = True
    for j in range(tau.shape[0]):
        u = tau[j] + kp[j] * q[j] + kd[j] * qd[j]
        finite = finite and math.isfinite(u)
        control[j] = u
    return finite
