"""Pseudo-inverse inverse dynamics: the paper's unconstrained baseline (eq. 2).

Two variants, both without any inequality:

* ``"contact"`` (default): minimum-norm contact forces, λ = (G_bᵀ)⁺ b_b, then τ from the joint
  rows. This reproduces the paper's contact behaviour (F_t/F_n ≈ 0.006 on flat ground,
  DESIGN section 3): the base wrench is spread with no internal forces.
* ``"torque"``: eq. (2) as written, τ = (S_u Qᵀ Sᵀ)⁺ S_u Qᵀ (M q̈_d + h), with Jcᵀ = Q [R; 0]
  and S_u selecting the rows of Qᵀ orthogonal to the contact forces: the minimum-norm torque
  consistent with the dynamics. It equals the torque QP whenever no inequality is active.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.control import problem as fk
from hexapod_env.control.base import SolveInfo
from hexapod_env.control.problem import ForceProblem
from hexapod_env.control.qp import cho_solve, cholesky
from hexapod_env.jit import kernel


def min_norm_forces(problem: ForceProblem) -> np.ndarray:
    """λ = (G_bᵀ)⁺ b_b: the least-squares-smallest forces that produce the base wrench.

    Raises:
        np.linalg.LinAlgError: if G_bᵀ is rank deficient (fewer than 3 stance feet, or feet
            in a line).
    """
    lam = np.empty(problem.nf)
    if not _min_norm_forces(problem.data, problem.k, lam):
        raise np.linalg.LinAlgError("G_b is rank deficient: no unique minimum-norm forces")
    return lam


@kernel
def _min_norm_forces(data, k, lam) -> bool:
    """λ = G_b (G_bᵀ G_b)⁻¹ b_b into ``lam`` (Cholesky of the 6×6 normal matrix)."""
    b, g, _, _ = fk.views(data, k)
    nf = 3 * k
    S = np.empty((6, 6))
    y = np.empty(6)
    for r in range(6):
        y[r] = b[r]
        for c in range(r + 1):
            acc = 0.0
            for i in range(nf):
                acc += g[i, r] * g[i, c]
            S[r, c] = acc
            S[c, r] = acc
    if not cholesky(S, 6):
        return False
    cho_solve(S, 6, y)
    for i in range(nf):
        acc = 0.0
        for r in range(6):
            acc += g[i, r] * y[r]
        lam[i] = acc
    return True


def min_norm_torque(problem: ForceProblem) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (2): (τ, λ) with the smallest ‖τ‖ that satisfies eq. (1) for some λ."""
    gt = np.vstack([problem.Gb_T, problem.A])  # Jcᵀ in the contact frame, (24, 3k)
    q, r = np.linalg.qr(gt, mode="complete")
    nf = problem.nf
    qu_t = q[:, nf:].T  # S_u Qᵀ: the rows that annihilate Jcᵀ
    su_q_st = qu_t[:, 6:]  # S_u Qᵀ Sᵀ
    tau = np.linalg.pinv(su_q_st) @ (qu_t @ problem.b)
    rhs = problem.b.copy()
    rhs[6:] -= tau
    lam = np.linalg.solve(r[:nf], q[:, :nf].T @ rhs)
    return tau, lam


VARIANTS = ("contact", "torque")


def pinv_solution(problem: ForceProblem, variant: str = "contact"):
    """(τ_opt (18,), λ (3k,), info) of the chosen pseudo-inverse variant."""
    if variant == "contact":
        try:
            lam = min_norm_forces(problem)
        except np.linalg.LinAlgError:  # non-finite below: the controller holds the last torque
            lam = np.full(problem.nf, np.nan)
            info = SolveInfo(status="solved", failure="rank_deficient")
            return problem.torque(lam), lam, info
        tau = problem.torque(lam)
    elif variant == "torque":
        tau, lam = min_norm_torque(problem)
    else:
        raise ValueError(f"pinv variant must be one of {VARIANTS}, got {variant!r}")
    return tau, lam, SolveInfo(status="solved")
