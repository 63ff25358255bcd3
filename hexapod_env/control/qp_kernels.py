"""Compiled kernels of the QP controllers (:mod:`hexapod_env.control.qp_controller`).

:func:`fill_constraints` assembles the constraints of eqs. (28) and (33)–(36) over the
stance-joint torques from a problem's leg maps and checks eq. (33) on the swing joints
(:func:`swing_within_limits`); :func:`solution` maps the optimum back to
joint torques, world-frame forces, predicted power (eq. 13) and active-set counts;
:func:`warm_distribution` chains them around the warm active-set step for the common case.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.control import force_kernels as fk
from hexapod_env.control.active_set import WARM_UPDATES, solve_on_active_set
from hexapod_env.control.force_kernels import views as problem_views
from hexapod_env.energy import total_power
from hexapod_env.jit import kernel

SWING_LIMIT = 4
"""Code of :func:`warm_distribution` for a swing joint whose torque exceeds its limit."""


@kernel
def swing_within_limits(data, k, sj, tau_limit) -> bool:
    """Eq. (33) on the swing joints: whether |τ_j| ≤ limit_j for every joint not in ``sj``.

    A swing leg's torque is fixed by its own rows of eq. (28), τ_j = b_j (no stance foot's
    force loads it), so no choice of the contact forces changes it: one over its limit makes
    the whole QP infeasible.
    """
    b = problem_views(data, k)[0]
    n_base = b.shape[0] - tau_limit.shape[0]
    for j in range(tau_limit.shape[0]):
        stance = False
        for i in range(sj.shape[0]):
            stance = stance or sj[i] == j
        if not stance and not abs(b[n_base + j]) <= tau_limit[j]:
            return False
    return True


@kernel
def fill_constraints(data, k, friction, normal_min, tau_limit, sj, n, C, lower, upper) -> bool:
    """Rows of eqs. (28), (34)–(36) and bounds (33) over x = [τ_s; …], written in place.

    Foot i's force is λᵢ = λ0ᵢ − Lᵢ τᵢ, so a row wᵀλᵢ of foot i becomes −(wᵀLᵢ) τᵢ plus the
    offset wᵀλ0ᵢ, which moves to the row's bounds. Per foot the rows are: the 6 base rows
    G_bᵀ (eq. 28, equalities), the normal floor λ_n ≥ f_min (34) and, when ``friction`` has
    rows, the pyramid C_i λᵢ ≤ 0 (35)–(36). Empty ``friction`` (relaxed) also leaves the
    torque bounds (33) unwritten. Row j of C is bounded by lower[n + j], upper[n + j].

    Returns:
        Whether eq. (33) holds on the swing joints (:func:`swing_within_limits`), which are
        constants, not variables; always True when relaxed (no torque bounds).
    """
    b, g, inv, lam0 = problem_views(data, k)
    n_fric = friction.shape[0]
    for r in range(6):
        offset = 0.0
        for f in range(k):
            L = inv[f]
            w0, w1, w2 = g[3 * f, r], g[3 * f + 1, r], g[3 * f + 2, r]
            for c in range(3):
                C[r, 3 * f + c] = -(w0 * L[0, c] + w1 * L[1, c] + w2 * L[2, c])
            offset += w0 * lam0[3 * f] + w1 * lam0[3 * f + 1] + w2 * lam0[3 * f + 2]
        lower[n + r] = upper[n + r] = b[r] - offset
    for f in range(k):
        L = inv[f]
        row = 6 + f
        for c in range(3):
            C[row, 3 * f + c] = -L[2, c]
        lower[n + row] = normal_min - lam0[3 * f + 2]
        for j in range(n_fric):
            row = 6 + k + n_fric * f + j
            w0, w1, w2 = friction[j, 0], friction[j, 1], friction[j, 2]
            for c in range(3):
                C[row, 3 * f + c] = -(w0 * L[0, c] + w1 * L[1, c] + w2 * L[2, c])
            upper[n + row] = -(w0 * lam0[3 * f] + w1 * lam0[3 * f + 1] + w2 * lam0[3 * f + 2])
    if not n_fric:
        return True
    for i in range(sj.shape[0]):
        lower[i] = -tau_limit[sj[i]]
        upper[i] = tau_limit[sj[i]]
    return swing_within_limits(data, k, sj, tau_limit)


@kernel
def count_rows(active, starts, counts) -> None:
    """counts[i] = number of true entries of ``active`` in [starts[i], starts[i + 1])."""
    n_kinds, n_rows = starts.shape[0], active.shape[0]
    for i in range(n_kinds):
        end = min(starts[i + 1], n_rows) if i + 1 < n_kinds else n_rows
        total = 0
        for r in range(min(starts[i], n_rows), end):
            total += active[r]
        counts[i] = total


@kernel
def solution(data, k, rot, x, c, r, regen, omega, active, starts, tau, world, counts):
    """Everything that follows from the optimal x = [τ_s; …], in one pass.

    Writes τ (18,) and the world-frame forces (3k,) (:func:`force_kernels.recover`) and the
    active rows per kind; returns (eq. 28's relative base residual, eq. 13's power of τ [W]).
    """
    residual = fk.recover(data, k, rot, x, tau, world)
    count_rows(active, starts, counts)
    return residual, total_power(c, r, regen, omega, tau)


@kernel
def warm_distribution(dyn, qdd, rot, static, side, omega, out):
    """One whole control step on the warm path, with the kernels of the general path.

    :func:`~hexapod_env.control.force_kernels.fill_problem`, :func:`fill_constraints`, the
    warm active-set step (:func:`~hexapod_env.control.active_set.solve_on_active_set`) and
    :func:`solution`, back to back without returning to Python in between.

    Args:
        dyn: (M, h, Jc). qdd: q̈_d (nv,). rot: Contact frame (3, 3).
        static: What stays fixed for a stance set: (sj, problem buffer, friction block,
            normal_min, tau_limit, (H, f, C, lower, upper, n_eq) of the template with f
            already written, (primal_tol, dual_tol), (c, r, regen) of the power model,
            row-kind starts).
        side: Guessed active set. omega: Joint velocities of the objective.
        out: (x, new_side, tau, world, counts), written.

    Returns:
        (code, residual, power): code 0 when accepted, 3 for a singular leg,
        :data:`SWING_LIMIT` for a swing torque over its limit (the QP is infeasible), else the
        warm step's refusal code; residual and power as for :func:`solution`.
    """
    M, h, Jc = dyn
    sj, data, friction, normal_min, tau_limit, qp, tols, power, starts = static
    H, f, C, lower, upper, n_eq = qp
    x, new_side, tau, world, counts = out
    k = sj.shape[0] // 3
    if not fk.fill_problem(M, h, Jc, qdd, rot, sj, data):
        return 3, 0.0, 0.0
    if not fill_constraints(
        data, k, friction, normal_min, tau_limit, sj, x.shape[0], C, lower, upper
    ):
        return SWING_LIMIT, 0.0, 0.0
    code = solve_on_active_set(
        H, f, C, lower, upper, n_eq, side, tols[0], tols[1], x, new_side, WARM_UPDATES
    )
    if code != 0:
        return code, 0.0, 0.0
    n = x.shape[0]
    active = np.empty(C.shape[0], dtype=np.bool_)
    for r in range(active.shape[0]):
        active[r] = new_side[n + r] != 0
    residual, predicted = solution(
        data, k, rot, x, power[0], power[1], power[2], omega, active, starts, tau, world, counts
    )
    return 0, residual, predicted
