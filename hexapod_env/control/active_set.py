"""Warm active-set step: solve a QP exactly on the previous step's active set, if it is optimal.

From one 1 kHz control step to the next the optimal active set of the force distribution
rarely changes (DAQP needs 1.1 iterations per step on average along a replayed walk, and
most of its time goes into refreshing its factorisation for new data). So before calling
the full solver, :func:`solve_on_active_set` takes the last optimal active set 𝒜 as a guess
and solves the equality-constrained QP it defines,

    minimise ½ xᵀ D x + fᵀ x   subject to   a_iᵀ x = β_i  (i ∈ 𝒜),        D diagonal,

by fixing the variables whose bounds are active and eliminating the rest through the Schur
complement S = A_F D_F⁻¹ A_Fᵀ of the active rows (one small Cholesky factorisation). The
result is accepted only if it satisfies the KKT conditions of the *whole* QP: every bound and
row, active or not, holds within ``primal_tol`` (the active ones as equalities, so round-off
from an ill-conditioned S cannot slip through) and every active inequality's multiplier has
the sign of a binding constraint (within ``dual_tol``). For a convex QP those conditions are
sufficient for optimality, so an accepted step is the same optimum the full solver would
return, to round-off. Otherwise nothing is returned and the caller runs the full solver.

Conventions are those of :class:`~hexapod_env.control.qp.QP`: bounds on x and on the rows of
C in one pair of arrays (``lower``, ``upper``) of length n + m, the first ``n_eq`` rows of C
equalities. ``side[i]`` is +1 where constraint i is active at its upper bound, −1 at its
lower bound, 0 where inactive.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.control.cholesky import cho_solve, cholesky
from hexapod_env.jit import kernel

ACCEPTED = 0
NOT_OPTIMAL = 1
"""An inactive constraint is violated or an active one has a multiplier of the wrong sign."""
DEPENDENT = 2
"""The active rows are (numerically) linearly dependent: S is not positive definite."""
REFINEMENTS = 1
"""Steps of iterative refinement of the multipliers on the active rows."""
WARM_UPDATES = 3
"""Changes of the guessed active set that the controllers' warm step may make before it
gives the step to the full solver (:func:`solve_on_active_set`'s ``updates``)."""


@kernel
def _attempt(H, f, C, lower, upper, n_eq, side, primal_tol, dual_tol, x, new_side):
    """:func:`solve_on_active_set`'s solve and KKT check, with the change of the active
    set that the check suggests.

    Returns:
        (code, index, side): on :data:`NOT_OPTIMAL`, the constraint (index into
        ``lower``/``upper``, −1 for none) whose side to set to ``side`` next: the most
        violated inactive bound or row (made active at the violated bound) or, where the
        primal point is feasible, the active inequality whose multiplier is most negative
        (made inactive). A primal violation of an active row, which only round-off from an
        ill-conditioned S causes, suggests nothing.
    """
    n, m = C.shape[1], C.shape[0]
    fixed = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if side[i] > 0:
            fixed[i], x[i] = True, upper[i]
        elif side[i] < 0:
            fixed[i], x[i] = True, lower[i]
    rows = np.empty(m, dtype=np.int64)
    na = 0
    for r in range(m):
        if r < n_eq or side[n + r] != 0:
            rows[na] = r
            na += 1
    # β_a − (fixed part of row a).
    beta = np.empty(na)
    for a in range(na):
        r = rows[a]
        s = upper[n + r] if (r < n_eq or side[n + r] > 0) else lower[n + r]
        for i in range(n):
            if fixed[i]:
                s -= C[r, i] * x[i]
        beta[a] = s
    dinv = np.zeros(n)
    for i in range(n):
        if not fixed[i]:
            dinv[i] = 1.0 / H[i, i]
    # S μ = −(β + A D⁻¹ f): the multipliers of the active rows.
    S = np.empty((na, na))
    mu = np.empty(na)
    for a in range(na):
        ra = rows[a]
        acc = 0.0
        for i in range(n):
            acc += C[ra, i] * dinv[i] * f[i]
        mu[a] = -(beta[a] + acc)
        for b in range(a + 1):
            rb = rows[b]
            s = 0.0
            for i in range(n):
                s += C[ra, i] * dinv[i] * C[rb, i]
            S[a, b] = s
            S[b, a] = s
    if not cholesky(S, na):
        return DEPENDENT, -1, 0
    cho_solve(S, na, mu)
    # x_F = −D_F⁻¹ (f + A_Fᵀ μ), then one step of iterative refinement on the active rows:
    # D ranges over ~7 decades (the u variables' regularisation), so the first μ leaves
    # residuals of ~1e-7 there; S δ = A x − β removes them.
    grad = np.empty(n)
    resid = np.empty(na)
    for sweep in range(REFINEMENTS + 1):
        for i in range(n):
            grad[i] = f[i]
        for a in range(na):
            r = rows[a]
            for i in range(n):
                grad[i] += C[r, i] * mu[a]
        for i in range(n):
            if not fixed[i]:
                x[i] = -dinv[i] * grad[i]
        if sweep == REFINEMENTS:
            break
        for a in range(na):
            r = rows[a]
            v = -beta[a]
            for i in range(n):
                if not fixed[i]:
                    v += C[r, i] * x[i]
            resid[a] = v
        cho_solve(S, na, resid)
        for a in range(na):
            mu[a] += resid[a]
    # The checks are those of the plain KKT test, in the same arithmetic; the worst failure
    # of each kind is kept as the suggested change.
    worst_primal, add, add_side = -1.0, -1, 0
    worst_dual, drop = -1.0, -1
    for i in range(n):
        if fixed[i]:
            nu = -(H[i, i] * x[i] + grad[i])
            if nu * side[i] < -dual_tol and -(nu * side[i]) > worst_dual:
                worst_dual, drop = -(nu * side[i]), i
            new_side[i] = side[i]
        else:
            new_side[i] = 0
            if x[i] < lower[i] - primal_tol and lower[i] - x[i] > worst_primal:
                worst_primal, add, add_side = lower[i] - x[i], i, -1
            elif x[i] > upper[i] + primal_tol and x[i] - upper[i] > worst_primal:
                worst_primal, add, add_side = x[i] - upper[i], i, 1
    for a in range(na):
        r = rows[a]
        if r >= n_eq and mu[a] * side[n + r] < -dual_tol and -(mu[a] * side[n + r]) > worst_dual:
            worst_dual, drop = -(mu[a] * side[n + r]), n + r
    off_bound = False
    for r in range(m):
        # Every row is checked, the active ones too: an ill-conditioned S would show here.
        new_side[n + r] = 1 if r < n_eq else side[n + r]
        v = 0.0
        for i in range(n):
            v += C[r, i] * x[i]
        low, high = lower[n + r], upper[n + r]
        below, above = v < low - primal_tol, v > high + primal_tol
        if r < n_eq or side[n + r] > 0:  # active at the upper bound: must sit on it
            off_bound |= below or above or v < high - primal_tol
        elif side[n + r] < 0:
            off_bound |= below or above or v > low + primal_tol
        elif below and low - v > worst_primal:
            worst_primal, add, add_side = low - v, n + r, -1
        elif above and v - high > worst_primal:
            worst_primal, add, add_side = v - high, n + r, 1
    if off_bound:
        return NOT_OPTIMAL, -1, 0
    if add >= 0:
        return NOT_OPTIMAL, add, add_side
    if drop >= 0:
        return NOT_OPTIMAL, drop, 0
    return ACCEPTED, -1, 0


@kernel
def solve_on_active_set(
    H, f, C, lower, upper, n_eq, side, primal_tol, dual_tol, x, new_side, updates=0
) -> int:
    """Solve the QP on the guessed active set ``side`` and check its optimality; where the
    check fails, change the guess by one constraint and try again, up to ``updates`` times.

    Each change is the one :func:`_attempt` suggests: the most violated inactive bound or row
    becomes active, or, at a feasible point, the active inequality with the most negative
    multiplier becomes inactive (one step of a primal-dual active-set method). Only a point
    that passes the whole KKT check is accepted, whatever the number of changes, so an
    accepted result is the QP's optimum either way; ``side`` itself is never written.

    Args:
        H: Diagonal Hessian as an (n, n) array (only the diagonal is read; must be > 0).
        f: Linear cost (n,). C: Rows (m, n). lower, upper: Bounds (n + m,).
        n_eq: Leading rows of C that are equalities (always active).
        side: Guessed active set (n + m,) int: +1 upper, −1 lower, 0 inactive.
        primal_tol: Largest accepted violation of an inactive bound or row.
        dual_tol: Largest accepted multiplier of the wrong sign.
        x: Output solution (n,), written whatever the outcome.
        new_side: Output active set (n + m,) of the accepted solution (equalities as +1).
        updates: Changes of the guess allowed after the first attempt.

    Returns:
        :data:`ACCEPTED`, :data:`NOT_OPTIMAL` or :data:`DEPENDENT`.
    """
    code, index, value = _attempt(
        H, f, C, lower, upper, n_eq, side, primal_tol, dual_tol, x, new_side
    )
    if code == ACCEPTED or index < 0 or updates <= 0:
        return code
    guess = side.copy()  # the caller's guess stays as it was (and may be read-only)
    for _ in range(updates):
        guess[index] = value
        code, index, value = _attempt(
            H, f, C, lower, upper, n_eq, guess, primal_tol, dual_tol, x, new_side
        )
        if code == ACCEPTED or index < 0:
            return code
    return code


def sides_from_multipliers(lam: np.ndarray) -> np.ndarray:
    """Active set in :func:`solve_on_active_set`'s convention from DAQP's multipliers.

    DAQP reports λ > 0 for a constraint at its upper bound and λ < 0 at its lower bound.
    """
    return np.sign(lam).astype(np.int64)


def is_diagonal(H: np.ndarray) -> bool:
    """Whether H is diagonal with a positive diagonal (the warm step's requirement)."""
    d = np.diag(H)
    return bool(np.all(d > 0.0) and np.count_nonzero(H) == np.count_nonzero(d))
