"""Compiled sampling of a phase's affine form (:class:`~hexapod_env.planner.kernel.PhaseKernel`).

:func:`plain_sample` evaluates a plain phase in one call: its trunk law and swing timing
(:mod:`hexapod_env.planner.scurve`, :mod:`~hexapod_env.planner.blend`,
:mod:`~hexapod_env.planner.swing`), the leg targets ``x_leg = A + p B + l H - s K`` with
their inverse kinematics (:func:`affine_joints`) and the world vectors (:func:`basis_product`).
"""

from __future__ import annotations

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.planner.blend import blend_value
from hexapod_env.planner.kinematics import ik_joint_rows
from hexapod_env.planner.scurve import scurve_value
from hexapod_env.planner.swing import swing_value


@kernel
def plain_sample(tau, params, coef, swing, basis, joints, vectors):
    """A plain phase's sample at local time ``tau`` [s]: :meth:`PhaseKernel.timing`,
    :func:`affine_joints` into ``joints`` (3, 3n) and :func:`basis_product` into ``vectors``
    (17, 3).

    Args:
        params: (law, duration, 11 S-curve knots, 2 end rates, swing duration, transition
            fraction, swing law number) (18,): the trunk law is the S-curve
            (:func:`~hexapod_env.planner.scurve.scurve_value`) for law 0, else the rate blend
            (:func:`~hexapod_env.planner.blend.blend_value`);
            :func:`~hexapod_env.planner.swing.swing_value` gives the swing timing.
        coef, swing: The affine terms per leg (:func:`affine_targets`). basis: (8, 51).
    """
    duration = params[1]
    if params[0] == 0.0:
        p = params
        knots = (p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12])
        s, sd, sdd = scurve_value(duration, knots, tau)
    else:
        s, sd, sdd = blend_value(duration, params[13], params[14], tau)
    lift, progress = swing_value(params[15], params[16], int(params[17]), tau)
    lf, lfd, lfdd = lift
    pg, pgd, pgdd = progress
    affine_joints(coef, swing, s, sd, sdd, lf, lfd, lfdd, pg, pgd, pgdd, joints)
    basis_product((1.0, s, sd, sdd, pg, pgd, lf, lfd), basis, vectors)


@kernel
def basis_product(coeffs, basis, out) -> None:
    """``out`` (17, 3) = Σ_i coeffs[i] basis[i]: the world vectors of :meth:`PhaseKernel.world`.

    Args:
        coeffs: Tuple of floats, one per basis row. basis: (len(coeffs), 51).
    """
    flat = out.reshape(-1)
    for j in range(flat.shape[0]):
        acc = 0.0
        for i in range(len(coeffs)):
            acc += coeffs[i] * basis[i, j]
        flat[j] = acc


@kernel
def affine_joints(coef, swing, s, sd, sdd, lf, lfd, lfdd, pg, pgd, pgdd, joints) -> None:
    """:func:`affine_targets` then their IK, as joint rows (3, 3n) (see ``ik_joint_rows``)."""
    targets = np.empty((coef.shape[0], 9))
    affine_targets(coef, swing, s, sd, sdd, lf, lfd, lfdd, pg, pgd, pgdd, targets)
    ik_joint_rows(targets, joints)


@kernel
def affine_targets(coef, swing, s, sd, sdd, lf, lfd, lfdd, pg, pgd, pgdd, out) -> None:
    """Position, velocity, acceleration (9) per leg of ``A + p B + l H - s K`` into ``out``.

    Args:
        coef: (A, K, B, H) per leg (n, 4, 3); B and H are used for swing legs only.
        swing: Swing flag per leg (n,).
        s, sd, sdd: Trunk law and its rates. lf, lfd, lfdd: Lift. pg, pgd, pgdd: Progress.
    """
    for i in range(coef.shape[0]):
        a, k, b, h = coef[i, 0], coef[i, 1], coef[i, 2], coef[i, 3]
        for j in range(3):
            if swing[i]:
                out[i, j] = a[j] + pg * b[j] + lf * h[j] - s * k[j]
                out[i, 3 + j] = pgd * b[j] + lfd * h[j] - sd * k[j]
                out[i, 6 + j] = pgdd * b[j] + lfdd * h[j] - sdd * k[j]
            else:
                out[i, j] = a[j] - s * k[j]
                out[i, 3 + j] = -sd * k[j]
                out[i, 6 + j] = -sdd * k[j]


__all__ = ["affine_joints", "affine_targets", "basis_product", "plain_sample"]
