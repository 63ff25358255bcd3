"""A whole physics step with a warm optimiser solve, in one compiled call.

Where the controller's last optimal active set still holds (most steps of a walk, see
:meth:`~hexapod_env.control.qp_controller.QPController.warm_call`), a solve step is a fixed
chain of compiled kernels with Python in between: ``mj_step1``, the target of eq. (41)
(:mod:`hexapod_env.walker.plan_state`), MuJoCo's M, h and J_c (:mod:`hexapod_env.dynamics`),
the warm force distribution (:func:`~hexapod_env.control.qp_controller.warm_distribution`),
eq. (41)'s
output stage, the block's controls (:func:`~hexapod_env.walker.actuation.reference_controls`),
``mj_step2``, the energy meter and the state check. :func:`warm_step` runs that chain in one
call, calling MuJoCo's C functions by address as :mod:`hexapod_env.walker.held_steps` does, so the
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

from hexapod_env.control.base import _finite, eq41_output
from hexapod_env.control.problem import contact_frame, stance_layout
from hexapod_env.control.qp_controller import (
    DYNAMICS_TOL,
    QPController,
    WarmCall,
    warm_distribution,
)
from hexapod_env.dynamics import MujocoDynamics, foot_jacobians
from hexapod_env.energy import meter_step
from hexapod_env.jit import kernel
from hexapod_env.model import robot
from hexapod_env.walker.actuation import reference_controls
from hexapod_env.walker.array_table import pack
from hexapod_env.walker.config import state_check
from hexapod_env.walker.held_steps import AVAILABLE as HELD_AVAILABLE
from hexapod_env.walker.held_steps import call_void, held_steps, mj_address
from hexapod_env.walker.plan_state import _target_acceleration
from hexapod_env.walker.warm_tables import STANCE, WALK, stance_views, walk_views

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
def solve_step(pointers, walk_arrays, walk_scalars, stance_arrays, stance_scalars, plan, warm):
    """The solve step of :func:`warm_step` on its unpacked tables: ``mj_step1`` through the
    state check, or a refusal right after ``mj_step1``.

    Args:
        pointers, walk_scalars, stance_scalars, plan: As for :func:`warm_step`.
        walk_arrays, stance_arrays: The tables read back
            (:func:`~hexapod_env.walker.warm_tables.walk_views`, ``stance_views``).
        warm: ``(side, omega, out, outputs, warnings)``: :func:`warm_step`'s ``warm`` with its
            ``outputs`` (τ, forces) before the warning counts.

    Returns:
        (solve code, state code, predicted power [W]).
    """
    step1, step2, full_m = pointers[0], pointers[1], pointers[2]
    model_ptr, data_ptr, m_ptr = pointers[4], pointers[5], pointers[6]
    w, s = walk_arrays, stance_arrays
    xmat, qdd, M, h, qpos, qvel, normal = (
        w.trunk_xmat,
        w.qdd,
        w.M,
        w.qfrc_bias,
        w.qpos,
        w.qvel,
        w.normal,
    )
    controls, q_refs, ctrl, kp, kd, limit = w.controls, w.q_refs, w.ctrl, w.kp, w.kd, w.tau_limit
    dt, tol, fall_height, cos_tilt = (
        walk_scalars[0],
        walk_scalars[1],
        walk_scalars[2],
        walk_scalars[3],
    )
    Jc, n_eq, normal_min = s.Jc, int(stance_scalars[0]), stance_scalars[1]
    static = (
        s.sj,
        s.problem,
        s.friction,
        normal_min,
        s.tau_limit,
        (s.H, s.f, s.C, s.lower, s.upper, n_eq),
        (stance_scalars[2], stance_scalars[3]),
        (s.power_c, s.power_r, s.power_regen),
        s.kind_starts,
    )
    linear, angular, q, qd, qdd_joints = plan
    side, omega, out, outputs, warnings = warm
    tau, forces = outputs
    call_void(step1, (model_ptr, data_ptr))
    _target_acceleration(linear, angular, qdd_joints, xmat, qdd)
    call_void(full_m, (model_ptr, data_ptr, m_ptr))
    foot_jacobians(w.cdof, w.subtree_com, w.site_xpos, s.sites, s.legs, w.chains, w.roots, Jc)
    inputs_finite = _finite(q) and _finite(qd) and _finite(qdd) and _finite(normal)
    state_finite = _finite(qpos) and _finite(qvel) and _finite(M) and _finite(h)
    if not (inputs_finite and state_finite and _finite(Jc)):
        return REFUSED, 0, 0.0
    code, residual, predicted = warm_distribution((M, h, Jc), qdd, w.rot, static, side, omega, out)
    if code != 0 or not residual <= tol:
        return REFUSED, 0, 0.0
    tau_opt, world = out[2], out[3]
    joint_q, joint_qd = qpos[7:], qvel[6:]
    if eq41_output(
        tau_opt, world, s.flat_index, kp, kd, q, joint_q, qd, joint_qd, limit, tau, forces
    ):
        return REFUSED, 0, 0.0
    if not reference_controls(tau_opt, kp, kd, q, qd, qdd_joints, dt, controls, q_refs):
        return REFUSED, 0, 0.0
    row = controls[0]
    for j in range(ctrl.shape[0]):
        ctrl[j] = row[j]
    call_void(step2, (model_ptr, data_ptr))
    meter_step(
        w.meter_acc, w.meter_c, w.meter_r, w.meter_regen, w.qvel_before, w.actuator_force, dt
    )
    return (
        ACCEPTED,
        state_check(qpos, qvel, xmat, normal, fall_height, cos_tilt, warnings),
        predicted,
    )


@kernel
def warm_step(pointers, walk, walk_scalars, stance, stance_scalars, plan, warm, outputs, held):
    """One physics step whose optimiser term comes from the warm step, or a refusal; then
    up to ``held`` held steps of the new block.

    Args:
        pointers: int64 ``(mj_step1, mj_step2, mj_fullM, mj_step, model, data, M)``: the four
            functions' addresses (:data:`FUNCTIONS`), the bindings' ``mjModel`` / ``mjData``
            and the (24, 24) buffer ``M`` of the walk table.
        walk, walk_scalars: The walk's :data:`~hexapod_env.walker.warm_tables.WALK` table and
            :data:`~hexapod_env.walker.warm_tables.WALK_SCALARS`.
        stance, stance_scalars: The stance set's
            :data:`~hexapod_env.walker.warm_tables.STANCE` table and ``STANCE_SCALARS``.
        plan: ``(linear, angular, q, qd, qdd)``: the plan sample's trunk acceleration
            (world) [m/s²], angular acceleration (world) [rad/s²] and joint targets
            [rad, rad/s, rad/s²].
        warm: ``(side, omega, out, warnings)``: the guessed active set, the objective's ω and
            the output buffers of :func:`warm_distribution`
            (:class:`~hexapod_env.control.qp_controller.WarmCall`), and MjData's warning
            counts (a strided view, so not in the table).
        outputs: ``(tau, forces)``: eq. (41)'s τ (18,) and forces (6, 3) (zeros off the
            stance feet), written.
        held: Rows 1 .. ``held`` of the new block to run after the solve step (as
            :func:`~hexapod_env.walker.held_steps.held_steps`), unless the solve step stops the
            walk.

    Returns:
        (solve code, state code, predicted power [W], held steps run): :data:`REFUSED` leaves
        the step after ``mj_step1`` for Python to finish; on :data:`ACCEPTED` the steps are
        done, metered and checked (the state code of the last, as :func:`state_check`).
    """
    w = walk_views(walk)
    side, omega, out, warnings = warm
    solved, code, predicted = solve_step(
        pointers,
        w,
        walk_scalars,
        stance_views(stance),
        stance_scalars,
        plan,
        (side, omega, out, outputs, warnings),
    )
    if solved == REFUSED or code != 0 or held == 0:
        return solved, code, predicted, 0
    dt, fall_height, cos_tilt = walk_scalars[0], walk_scalars[2], walk_scalars[3]
    checks = (w.qpos, w.qvel, w.trunk_xmat, w.normal, fall_height, cos_tilt, warnings)
    block = (w.controls, 1, held, w.ctrl, w.qvel[6:], w.qvel_before)
    meter = (w.meter_acc, w.meter_c, w.meter_r, w.meter_regen, w.actuator_force, dt)
    ran, code = held_steps(pointers[3], pointers[4], pointers[5], block, checks, meter)
    return ACCEPTED, code, predicted, ran


class WarmStep:
    """:func:`warm_step` for one walker: its fixed arguments, built once per reset.

    Args:
        model, data: The walk's MuJoCo model and data (their buffers stay put).
        controller: A QP controller. dynamics: The MuJoCo dynamics backend.
        normal: Terrain normal (3,). dt: Physics step [s].
        block: ``(controls, q_refs)``, the walker's block buffers (:func:`reference_controls`).
        checks: The arguments of :func:`state_check`.
        meter: ``(acc, c, r, regen, qvel_before, applied)``: the energy meter's accumulator
            and power coefficients, the joint velocity before the step and ``actuator_force``
            (:func:`energy.meter_step`).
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
        qpos, qvel, trunk_xmat, check_normal, fall_height, cos_tilt, warnings = checks
        gains = controller.gains
        # Everything the table points to is held here, for as long as the table is used.
        self._walk_arrays = (
            trunk_xmat,
            self._qdd,
            self._M,
            data.qfrc_bias,
            data.cdof,
            data.subtree_com,
            data.site_xpos,
            contact_frame(normal),
            gains.kp,
            gains.kd,
            controller.tau_limit,
            *block,
            data.ctrl,
            qpos,
            qvel,
            check_normal,
            *meter,
            *dynamics.jacobian_args(())[2:],  # the foot chains and tree roots
        )
        self._walk = pack(WALK, self._walk_arrays)
        self._walk_scalars = np.array([dt, DYNAMICS_TOL**2, fall_height, cos_tilt])
        self._pointers = np.array(
            (*FUNCTIONS, model._address, data._address, self._M.ctypes.data), dtype=np.int64
        )
        self._warnings = warnings
        self._stances: dict[tuple, tuple] = {}

    def __call__(self, plan, legs: tuple[int, ...], call: WarmCall, omega: np.ndarray, held=0):
        """Run the step for a plan sample whose stance legs are ``legs``, then up to ``held``
        held steps.

        Returns:
            (solve code, state code, predicted power [W], held steps run, τ (18,),
            forces (6, 3)).
        """
        pointers, walk, walk_scalars, stance, stance_scalars, warnings = self.run_args(legs, call)
        tau, forces = np.empty(robot.N_JOINTS), np.zeros((robot.N_LEGS, 3))
        solved, code, predicted, ran = warm_step(
            pointers,
            walk,
            walk_scalars,
            stance,
            stance_scalars,
            (
                plan.body_acceleration,
                plan.body_angular_acceleration,
                plan.q,
                plan.qd,
                plan.qdd,
            ),
            (call.side, omega, call.out, warnings),
            (tau, forces),
            held,
        )
        return solved, code, predicted, ran, tau, forces

    def run_args(self, legs: tuple[int, ...], call: WarmCall) -> tuple:
        """``(pointers, walk, walk_scalars, stance, stance_scalars, warnings)``: the fixed
        arguments of :func:`warm_step` (and :func:`~hexapod_env.walker.warm_run.warm_run`) for a
        stance set and the controller's warm call."""
        args = self._stances.get(legs)
        if args is None or args[0] is not call.static:
            args = self._stances[legs] = self._stance_args(legs, call.static)
        return self._pointers, self._walk, self._walk_scalars, args[2], args[3], self._warnings

    def _stance_args(self, legs: tuple[int, ...], static: tuple) -> tuple:
        """``(static, arrays, table, scalars)`` of a stance set and the controller's warm-step
        statics (:meth:`QPController.warm_call`), built once for each such pair."""
        sj, problem, friction, normal_min, tau_limit, qp, tols, power, starts = static
        H, f, C, lower, upper, n_eq = qp
        sites, leg_array = self.dynamics.jacobian_args(legs)[:2]
        jc = np.empty((3 * len(legs), self._M.shape[0]))
        arrays = (jc, sites, leg_array, stance_layout(legs), sj, problem, friction, tau_limit)
        arrays += (H, f, C, lower, upper, *power, starts)
        scalars = np.array([float(n_eq), normal_min, *tols])
        return static, arrays, pack(STANCE, arrays), scalars


__all__ = [
    "ACCEPTED",
    "AVAILABLE",
    "FUNCTIONS",
    "REFUSED",
    "WarmStep",
    "warm_step",
]
