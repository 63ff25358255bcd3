"""Many physics steps of a plain plan in one compiled call: solve steps and held steps alike.

:mod:`hexapod_env.walker.warm_step` runs one solve step (and the held steps of its block) per call,
with the plan sample, the controller's objective and the walker's bookkeeping done in Python
in between: about as much time again as the compiled work. Where the plan needs no modulator
and its phase is *plain* (:attr:`~hexapod_env.planner.kernel.PhaseKernel.plain`), all of
that is compiled too, so :func:`warm_run` walks on until the stance set changes, a warm
step is refused, the walk stops or the step budget is spent, exactly as the Python step
would: for each solve step the plan sample
(:func:`~hexapod_env.planner.sampling.plain_sample`), ω and the energy objective
(:func:`~hexapod_env.control.energy_qp._energy_objective`), the warm step
(:func:`~hexapod_env.walker.warm_step.solve_step`) with the active sets alternating between two
buffers as :meth:`QPController.accept_warm` alternates them; for each held step the block's
next control row; after every step the energy meter, the state check and, every
:data:`~hexapod_env.walker.compiled.SLIP_EVERY` steps, the slip and tracking-error samples.
The walker then settles the controller, its counts and its last output from what the call
returns (:meth:`~hexapod_env.walker.compiled.CompiledSteps._warm_run`).
"""

from __future__ import annotations

from hexapod_env.control.energy_qp import _energy_objective
from hexapod_env.control.qp_controller import OBJECTIVE_ENERGY
from hexapod_env.energy import meter_step
from hexapod_env.jit import kernel
from hexapod_env.planner.sampling import plain_sample
from hexapod_env.walker.config import slip_sample, state_check, tracking_error
from hexapod_env.walker.held_steps import call_void
from hexapod_env.walker.warm_step import REFUSED, solve_step
from hexapod_env.walker.warm_tables import stance_views, walk_views

DONE, REFUSED_STEP, STOPPED = 0, 1, 2
"""Exit codes of :func:`warm_run`: the budget is spent or the stance set changes next
(:data:`DONE`); a solve step's warm step was refused after ``mj_step1`` (Python finishes
that step); a step's state check stopped the walk."""


@kernel
def warm_run(pointers, walk, walk_scalars, stance, stance_scalars, phase, solver, slip, state):
    """Physics steps from time ``state[0]`` until a solve step is refused, the walk stops,
    the stance set changes or ``limit`` steps have run; the first step is a solve step.

    Args:
        pointers, walk, walk_scalars, stance, stance_scalars: As for
            :func:`~hexapod_env.walker.warm_step.warm_step`.
        phase: ``(params, coef, swing, basis, start, end, swing_duration, in_swing)``: the
            phase's :func:`plain_sample` arguments, its start and the next phase's start [s],
            its swing duration [s] and whether the stance set is that of the swing.
        solver: ``(sides, parity, objective, measured, out, outputs, last, plan, warnings)``:
            the two active-set buffers (the current guess is ``sides[parity]``), the
            objective (:attr:`QPController.warm_objective`), whether ω is the measured joint
            velocity (else q̇_d), the buffers ``(x, tau_opt, world, counts)`` of the warm
            step and ``(tau, forces)`` of eq. (41), ``last``: ``(tau_opt, counts, tau,
            forces)`` of the last accepted solve (a refused one leaves partial values in the
            working buffers),
            ``(joints, vectors)`` of the plan sample, and MjData's warning counts.
        slip: ``(site_xpos, foot_site, stance_mask, was_stance, anchor, maxima)``: the slip
            sample's arguments (:func:`slip_sample`) and ``[max slip, max tracking error]``,
            updated.
        state: ``(t, steps, qp_every, limit, slip_every, slip_first)``: the clock [s], the
            walker's step count, the block length, the step budget, the steps between slip
            samples and whether the first step samples slip whatever the count (the stance
            set changed since the last sample, ``was_stance``). Neither mask is written.

    Returns:
        (exit code, state code, steps run, solves, block row, block left, predicted power of
        the last solve [W], time of the last solve [s], parity, whether slip was sampled,
        clock before the last step run [s]).
    """
    w = walk_views(walk)
    s = stance_views(stance)
    q_refs, controls, ctrl, qvel_before = w.q_refs, w.controls, w.ctrl, w.qvel_before
    qpos, qvel, xmat, normal = w.qpos, w.qvel, w.trunk_xmat, w.normal
    meter = (w.meter_acc, w.meter_c, w.meter_r, w.meter_regen, qvel_before, w.actuator_force)
    dt, fall_height, cos_tilt = walk_scalars[0], walk_scalars[2], walk_scalars[3]
    params, coef, swing, basis, start, end, swing_duration, in_swing = phase
    sides, parity, objective, measured, out, outputs, last, plan, warnings = solver
    x, tau_opt, world, counts = out
    joints, vectors = plan
    site_xpos, foot_site, mask, was_stance, anchor, maxima = slip
    t, steps, qp_every, limit, slip_every, slip_first = state
    joint_qvel = qvel[6:]
    ran = solves = row = left = 0
    predicted, t_solve, t_before, sampled = 0.0, t, t, False
    exit_code, code = DONE, 0
    while ran < limit:
        tau = t - start
        if ran > 0 and (t >= end or (tau < swing_duration) != in_swing):
            break  # the plan's stance set changes: a new block starts there
        for j in range(joint_qvel.shape[0]):
            qvel_before[j] = joint_qvel[j]
        if left == 0:
            plain_sample(tau, params, coef, swing, basis, joints, vectors)
            omega = joint_qvel if measured else joints[1]
            if objective == OBJECTIVE_ENERGY:
                _energy_objective(s.power_c, s.power_regen, omega, s.sj, s.f)
            side, new_side = (sides[0], sides[1]) if parity == 0 else (sides[1], sides[0])
            warm = (side, omega, (x, new_side, tau_opt, world, counts), outputs, warnings)
            target = (vectors[2], vectors[4], joints[0], joints[1], joints[2])
            solved, code, power = solve_step(
                pointers, w, walk_scalars, s, stance_scalars, target, warm
            )
            if solved == REFUSED:
                exit_code = REFUSED_STEP
                break
            parity, solves, predicted, t_solve = 1 - parity, solves + 1, power, t
            _keep((tau_opt, counts, outputs[0], outputs[1]), last)
            row, left = 1, qp_every - 1
            q_ref = q_refs[0]
        else:
            for j in range(ctrl.shape[0]):
                ctrl[j] = controls[row, j]
            call_void(pointers[3], (pointers[4], pointers[5]))
            meter_step(*meter, dt)
            code = state_check(qpos, qvel, xmat, normal, fall_height, cos_tilt, warnings)
            q_ref = q_refs[row]
            row, left = row + 1, left - 1
        ran, steps, t_before, t = ran + 1, steps + 1, t, t + dt
        if code != 0:
            exit_code = STOPPED
            break
        if steps % slip_every == 0 or (slip_first and not sampled):
            before = mask if sampled else was_stance  # the stance set of the last sample
            drift = slip_sample(site_xpos, foot_site, mask, before, anchor, normal)
            maxima[0] = max(maxima[0], drift)
            maxima[1] = max(maxima[1], tracking_error(q_ref, qpos))
            sampled = True
    if exit_code != STOPPED:
        code = 0
    return exit_code, code, ran, solves, row, left, predicted, t_solve, parity, sampled, t_before


@kernel
def _keep(values, copies) -> None:
    """Copy τ_opt, the active counts, τ and the forces of a solve step into ``copies``."""
    _copy(values[0], copies[0])
    _copy(values[1], copies[1])
    _copy(values[2], copies[2])
    _copy(values[3], copies[3])


@kernel
def _copy(src, dst) -> None:
    flat_src, flat_dst = src.ravel(), dst.ravel()
    for j in range(flat_src.shape[0]):
        flat_dst[j] = flat_src[j]


__all__ = ["DONE", "REFUSED_STEP", "STOPPED", "warm_run"]
