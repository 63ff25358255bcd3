"""Compiled kernels of the force problem (:class:`~hexapod_env.control.problem.ForceProblem`).

With q̈ = q̈_d, eq. (28) splits into base rows and joint rows (eqs. 28–31),

    G_bᵀ λ = b_b,     τ = b_j − G_jᵀ λ,     b = M q̈_d + h,

and, leg by leg, λᵢ = λ0ᵢ − Lᵢ τᵢ with Lᵢ = Bᵢ⁻¹, Bᵢ leg i's 3×3 block of G_jᵀ and
λ0 = L b_s (:meth:`ForceProblem.leg_maps`). These kernels compute exactly that, once per control
step, into one flat buffer per problem laid out by :func:`problem_views`:

    b (nv) | G = Jc in the contact frame (3k × nv) | L (k × 3 × 3) | λ0 (3k)

One buffer means one allocation and one argument per kernel call on the hot path.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.jit import kernel

SINGULAR_GAIN = 1e6
"""Largest |entry| of a leg's force-from-torque map L_i accepted before calling it singular."""


def problem_size(k: int, nv: int) -> int:
    """Length of the flat buffer of a problem with k stance feet and nv velocities."""
    return nv + 3 * k * nv + 12 * k


def problem_views(data, k):
    """(b (nv,), G (3k, nv), L (k, 3, 3), λ0 (3k,)) as views of a problem's flat buffer."""
    nf = 3 * k
    nv = (data.shape[0] - 12 * k) // (1 + nf)
    end_g = nv + nf * nv
    g = data[nv:end_g].reshape((nf, nv))
    inv = data[end_g : end_g + 9 * k].reshape((k, 3, 3))
    return data[:nv], g, inv, data[end_g + 9 * k : end_g + 12 * k]


views = kernel(problem_views)
"""Compiled :func:`problem_views`, for use inside other kernels."""


@kernel
def fill_problem(M, h, Jc, qdd, rot, sj, data) -> bool:
    """Write b = M q̈_d + h, G = Jc per foot in the contact frame ``rot``, L and λ0.

    Lᵢ is the closed-form (cofactor) inverse of Bᵢ, where
    Bᵢ[a, c] = ∂τ_a/∂λ_c = G[3i + c, 6 + sj[3i + a]].

    Returns:
        False when a stance leg is singular (some |Lᵢ| entry not below :data:`SINGULAR_GAIN`,
        which also catches a zero determinant).
    """
    k = sj.shape[0] // 3
    b, g, inv, lam0 = views(data, k)
    nv = b.shape[0]
    for i in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += M[i, j] * qdd[j]
        b[i] = acc + h[i]
    rotate = rot[2, 2] != 1.0  # flat ground: the contact frame is the world frame
    for f in range(k):
        r = 3 * f
        for a in range(3):
            for c in range(nv):
                if rotate:
                    g[r + a, c] = (
                        rot[0, a] * Jc[r, c] + rot[1, a] * Jc[r + 1, c] + rot[2, a] * Jc[r + 2, c]
                    )
                else:
                    g[r + a, c] = Jc[r + a, c]
    regular = True
    for f in range(k):
        r = 3 * f
        c0, c1, c2 = 6 + sj[r], 6 + sj[r + 1], 6 + sj[r + 2]
        b00, b01, b02 = g[r, c0], g[r + 1, c0], g[r + 2, c0]
        b10, b11, b12 = g[r, c1], g[r + 1, c1], g[r + 2, c1]
        b20, b21, b22 = g[r, c2], g[r + 1, c2], g[r + 2, c2]
        m00 = b11 * b22 - b12 * b21
        m01 = b02 * b21 - b01 * b22
        m02 = b01 * b12 - b02 * b11
        m10 = b12 * b20 - b10 * b22
        m11 = b00 * b22 - b02 * b20
        m12 = b02 * b10 - b00 * b12
        m20 = b10 * b21 - b11 * b20
        m21 = b01 * b20 - b00 * b21
        m22 = b00 * b11 - b01 * b10
        det = b00 * m00 + b01 * m10 + b02 * m20
        L = inv[f]
        L[0, 0], L[0, 1], L[0, 2] = m00 / det, m01 / det, m02 / det
        L[1, 0], L[1, 1], L[1, 2] = m10 / det, m11 / det, m12 / det
        L[2, 0], L[2, 1], L[2, 2] = m20 / det, m21 / det, m22 / det
        for a in range(3):
            for c in range(3):
                if not abs(L[a, c]) < SINGULAR_GAIN:  # inf or NaN where det = 0
                    regular = False
        s0, s1, s2 = b[c0], b[c1], b[c2]
        for a in range(3):
            lam0[r + a] = L[a, 0] * s0 + L[a, 1] * s1 + L[a, 2] * s2
    return regular


@kernel
def forces_from_torque(data, k, tau_s, lam) -> None:
    """λ = λ0 − L τ_s leg by leg, into ``lam`` (3k,) [N]."""
    _, _, inv, lam0 = views(data, k)
    for f in range(k):
        r = 3 * f
        L = inv[f]
        t0, t1, t2 = tau_s[r], tau_s[r + 1], tau_s[r + 2]
        for a in range(3):
            lam[r + a] = lam0[r + a] - (L[a, 0] * t0 + L[a, 1] * t1 + L[a, 2] * t2)


@kernel
def joint_torque(data, k, lam, tau) -> None:
    """Joint rows of eq. (28): τ = b_j − G_jᵀ λ, into ``tau`` (nv − 6,) [N·m]."""
    b, g, _, _ = views(data, k)
    for j in range(tau.shape[0]):
        acc = 0.0
        for r in range(lam.shape[0]):
            acc += g[r, 6 + j] * lam[r]
        tau[j] = b[6 + j] - acc


@kernel
def to_world(rot, lam, world) -> None:
    """Contact-frame forces (t₁, t₂, n) of each foot in the world frame, into ``world``."""
    for f in range(lam.shape[0] // 3):
        r = 3 * f
        for a in range(3):
            world[r + a] = rot[a, 0] * lam[r] + rot[a, 1] * lam[r + 1] + rot[a, 2] * lam[r + 2]


@kernel
def recover(data, k, rot, tau_s, tau, world) -> float:
    """τ (18,) and world forces (3k,) from optimal stance torques τ_s, written in place.

    Returns:
        Eq. (28)'s base residual ‖G_bᵀ λ − b_b‖² / (1 + ‖b_b‖²) at λ = λ0 − L τ_s [-].
    """
    lam = np.empty(3 * k)
    forces_from_torque(data, k, tau_s, lam)
    joint_torque(data, k, lam, tau)
    to_world(rot, lam, world)
    b, g, _, _ = views(data, k)
    residual, base = 0.0, 0.0
    for r in range(6):
        acc = 0.0
        for i in range(3 * k):
            acc += g[i, r] * lam[i]
        residual += (acc - b[r]) ** 2
        base += b[r] * b[r]
    return residual / (1.0 + base)
