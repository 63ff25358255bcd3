"""A whole physics step with a warm optimiser solve, in one compiled call.

Where the controller's last optimal active set still holds (most steps of a walk, see
:meth:`~hexapod_env.control.qp_controller.QPController.warm_call`), a solve step is a fixed
chain of compiled kernels with Python in between: ``mj_step1``, the target of eq. (41)
(:mod:`hexapod_env.plan_state`), MuJoCo's M, h and J_c (:mod:`hexapod_env.dynamics`), the warm
force distribution (:func:`~hexapod_env.control.qp_kernels.warm_distribution`), eq. (41)'s
output stage, the block's controls (:func:`~hexapod_env.actuation.reference_controls`),
``mj_step2``, the energy meter and the state check. :func:`warm_step` runs that chain in one
call, calling MuJoCo's C functions by address as :mod:`hexapod_env.held_steps` does, so the
walk is bit-identical to the Python step.

Anything the chain cannot finish (a non-finite input, a refused warm step, a residual over
the tolerance, a non-finite output) returns :data:`REFUSED` right after ``mj_step1``; what it
wrote by then (the warm step's output buffers, rows of the block's controls) the Python solve
of that step writes again before reading it, so the walker then finishes the step from Python
exactly as if the compiled call had not been tried.

Calling MuJoCo by address bypasses the bindings' error handling: an ``mju_error`` inside the
call (MuJoCo's own fatal errors, not the warnings the state check reads) is not turned into a
Python exception.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hexapod_env import robot
from hexapod_env.actuation import reference_controls
from hexapod_env.control.base import _finite, eq41_output
from hexapod_env.control.problem import contact_frame, stance_layout
from hexapod_env.control.qp_controller import DYNAMICS_TOL, QPController, WarmCall
from hexapod_env.control.qp_kernels import warm_distribution
from hexapod_env.dynamics import MujocoDynamics, foot_jacobians
from hexapod_env.energy import meter_step
from hexapod_env.held_steps import AVAILABLE as HELD_AVAILABLE
from hexapod_env.held_steps import call_void, held_steps, mj_address
from hexapod_env.jit import kernel
from hexapod_env.plan_state import _target_acceleration
from hexapod_env.walker_config import state_check

ACCEPTED, REFUSED = 0, 1
"""Solve codes of :func:`warm_step`."""
FUNCTIONS = tuple(mj_address(f) for f in ("mj_step1", "mj_step2", "mj_fullM", "mj_step"))
"""Addresses of MuJoCo's ``mj_step1``, ``mj_step2``, ``mj_fullM`` and ``mj_step`` [-]."""
FULL_M_TAKES_DATA = "d: mujoco._structs.MjData" in (mujoco.mj_fullM.__doc__ or "")
"""Whether the bindings' ``mj_fullM`` is ``(m, d, dst)``, as in the MuJoCo this project needs
(``pyproject.toml``; older releases had ``(m, dst, M)``): a check that the C function called
by address has the arguments the kernel passes."""
AVAILABLE = HELD_AVAILABLE and None not in FUNCTIONS and FULL_M_TAKES_DATA
"""Whether solve steps can run compiled."""


@kernel
def warm_step(pointers, plan, dyn, warm, control, checks, meter, held):
    """One physics step whose optimiser term comes from the warm step, or a refusal; then
    up to ``held`` held steps of the new block.

    Args:
        pointers: ``(mj_step1, mj_step2, mj_fullM, mj_step, model, data, M)`` addresses:
            the four functions (:data:`FUNCTIONS`), the bindings' ``mjModel`` / ``mjData``
            and the (24, 24) buffer ``M`` below.
        plan: ``(linear, angular, q, qd, qdd, trunk_xmat, target_qdd)``: the plan sample's
            trunk acceleration (world) [m/s²], angular acceleration (world) [rad/s²], joint
            targets [rad, rad/s, rad/s²], the live trunk rotation (9,) and a (24,) buffer.
        dyn: ``(M, h, Jc, cdof, subtree_com, site_xpos, (sites, legs, chains, roots))``:
            buffers for M (24, 24) and J_c (3k, 24), the live ``qfrc_bias``, ``cdof``,
            ``subtree_com``, ``site_xpos``, and :meth:`MujocoDynamics.jacobian_args`.
        warm: ``(rot, static, side, omega, out, tol)``: contact frame, the arguments of
            :func:`warm_distribution` (:class:`~hexapod_env.control.qp_controller.WarmCall`)
            and the largest accepted squared base residual.
        control: ``(flat_index, kp, kd, limit, tau, forces, dt, controls, q_refs, ctrl)``:
            eq. (41)'s force layout, gains and torque limit, its outputs τ (18,) and forces
            (6, 3) (zeros off the stance feet), the step [s], the block's control rows and
            references, and the live ``ctrl``.
        checks: As for :func:`~hexapod_env.held_steps.held_steps`.
        meter: ``(acc, c, r, regen, qvel_before, applied, dt)``: the energy meter's
            accumulator and power coefficients, the joint velocity before the step,
            ``actuator_force`` and the step [s] (:func:`energy.meter_step`).
        held: Rows 1 .. ``held`` of the new block to run after the solve step (as
            :func:`~hexapod_env.held_steps.held_steps`), unless the solve step stops the walk.

    Returns:
        (solve code, state code, predicted power [W], held steps run): :data:`REFUSED` leaves
        the step after ``mj_step1`` for Python to finish; on :data:`ACCEPTED` the steps are
        done, metered and checked (the state code of the last, as :func:`state_check`).
    """
    step1, step2, full_m, mj_step, model_ptr, data_ptr, m_ptr = pointers
    linear, angular, q, qd, qdd_joints, xmat, qdd = plan
    M, h, Jc, cdof, com, xpos, jac_args = dyn
    rot, static, side, omega, out, tol = warm
    flat_index, kp, kd, limit, tau, forces, dt, controls, q_refs, ctrl = control
    qpos, qvel = checks[0], checks[1]
    call_void(step1, (model_ptr, data_ptr))
    _target_acceleration(linear, angular, qdd_joints, xmat, qdd)
    call_void(full_m, (model_ptr, data_ptr, m_ptr))
    sites, legs, chains, roots = jac_args
    foot_jacobians(cdof, com, xpos, sites, legs, chains, roots, Jc)
    inputs_finite = _finite(q) and _finite(qd) and _finite(qdd) and _finite(checks[3])
    state_finite = _finite(qpos) and _finite(qvel) and _finite(M) and _finite(h)
    if not (inputs_finite and state_finite and _finite(Jc)):
        return REFUSED, 0, 0.0, 0
    code, residual, predicted = warm_distribution((M, h, Jc), qdd, rot, static, side, omega, out)
    if code != 0 or not residual <= tol:
        return REFUSED, 0, 0.0, 0
    tau_opt, world = out[2], out[3]
    joint_q, joint_qd = qpos[7:], qvel[6:]
    if eq41_output(
        tau_opt, world, flat_index, kp, kd, q, joint_q, qd, joint_qd, limit, tau, forces
    ):
        return REFUSED, 0, 0.0, 0
    if not reference_controls(tau_opt, kp, kd, q, qd, qdd_joints, dt, controls, q_refs):
        return REFUSED, 0, 0.0, 0
    row = controls[0]
    for j in range(ctrl.shape[0]):
        ctrl[j] = row[j]
    call_void(step2, (model_ptr, data_ptr))
    acc, c, r, regen, qvel_before, applied, step = meter
    meter_step(acc, c, r, regen, qvel_before, applied, step)
    code = state_check(*checks)
    if code != 0 or held == 0:
        return ACCEPTED, code, predicted, 0
    block = (controls, 1, held, ctrl, qvel[6:], qvel_before)
    ran, code = held_steps(
        mj_step, model_ptr, data_ptr, block, checks, (acc, c, r, regen, applied, step)
    )
    return ACCEPTED, code, predicted, ran


class WarmStep:
    """:func:`warm_step` for one walker: its fixed arguments, built once per reset.

    Args:
        model, data: The walk's MuJoCo model and data (their buffers stay put).
        controller: A QP controller. dynamics: The MuJoCo dynamics backend.
        normal: Terrain normal (3,). dt: Physics step [s].
        block: ``(controls, q_refs)``, the walker's block buffers (:func:`reference_controls`).
        checks: The arguments of :func:`state_check`.
        meter: ``(acc, c, r, regen, qvel_before, applied)``: see :func:`warm_step`.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        controller: QPController,
        dynamics: MujocoDynamics,
        normal: np.ndarray,
        dt: float,
        block: tuple,
        checks: tuple,
        meter: tuple,
    ):
        self.dynamics, self.data = dynamics, data
        self._M = np.empty((model.nv, model.nv))
        self._qdd = np.empty(model.nv)
        self._rot = contact_frame(normal)
        self._pointers = (*FUNCTIONS, model._address, data._address, self._M.ctypes.data)
        self._trunk_xmat = checks[2]
        gains = controller.gains
        self._control = (gains.kp, gains.kd, controller.tau_limit, dt, *block, data.ctrl)
        self._checks, self._meter = checks, (*meter, dt)
        self._tol = DYNAMICS_TOL**2
        self._stances: dict[tuple, tuple] = {}

    def __call__(self, plan, legs: tuple[int, ...], call: WarmCall, omega: np.ndarray, held=0):
        """Run the step for a plan sample whose stance legs are ``legs``, then up to ``held``
        held steps.

        Returns:
            (solve code, state code, predicted power [W], held steps run, τ (18,),
            forces (6, 3)).
        """
        args = self._stances.get(legs)
        if args is None:
            args = self._stances[legs] = self._stance_args(legs)
        dyn, flat_index = args
        tau, forces = np.empty(robot.N_JOINTS), np.zeros((robot.N_LEGS, 3))
        kp, kd, limit, dt, controls, q_refs, ctrl = self._control
        solved, code, predicted, ran = warm_step(
            self._pointers,
            (
                plan.body_acceleration,
                plan.body_angular_acceleration,
                plan.q,
                plan.qd,
                plan.qdd,
                self._trunk_xmat,
                self._qdd,
            ),
            dyn,
            (self._rot, call.static, call.side, omega, call.out, self._tol),
            (flat_index, kp, kd, limit, tau, forces, dt, controls, q_refs, ctrl),
            self._checks,
            self._meter,
            held,
        )
        return solved, code, predicted, ran, tau, forces

    def _stance_args(self, legs: tuple[int, ...]) -> tuple:
        """The ``dyn`` argument and eq. (41)'s force layout for a stance set, built once."""
        d = self.data
        jc = np.empty((3 * len(legs), self._M.shape[0]))
        jac = self.dynamics.jacobian_args(legs)
        dyn = (self._M, d.qfrc_bias, jc, d.cdof, d.subtree_com, d.site_xpos, jac)
        return dyn, stance_layout(legs)


__all__ = ["ACCEPTED", "AVAILABLE", "FUNCTIONS", "REFUSED", "WarmStep", "warm_step"]
