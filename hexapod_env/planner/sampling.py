"""Compiled sampling of a phase (:class:`~hexapod_env.planner.kernel.PhaseKernel`).

:func:`plain_sample` evaluates a plain phase in one call: its trunk law and swing timing
(:mod:`hexapod_env.planner.scurve`, :mod:`~hexapod_env.planner.blend`,
:mod:`~hexapod_env.planner.swing`), the leg targets ``x_leg = A + p B + l H - s K`` with
their inverse kinematics (:func:`affine_joints`) and the world vectors (:func:`basis_product`).

:func:`modulated_sample` is the one implementation of every other sample: any phase, with a
trunk offset and a time scaling (:mod:`hexapod_env.planner.offsets`), as
:meth:`~hexapod_env.planner.Planner.sample` takes them. Its pieces are :func:`phase_timing`
(the laws, scaled to real time), :func:`phase_targets` (the leg-frame targets: the affine
form, raised by the rise ``r`` along the normal, or eq. 40 in general) and
:func:`phase_world` (the world vectors and the trunk attitude).

A phase reaches these kernels as arrays (:attr:`PhaseKernel.arrays`): ``params`` (18,) of
:func:`plain_sample` (the S-curve's knots always filled: they give ``s_h`` in continuous
motion), ``shape`` (12,) = (continuous, separate height law, tilting, 0, x, height, roll,
pitch at the start, their changes over the phase), the feet ``f0`` (6, 3), ``df`` (6, 3),
``lift`` (6,), the affine terms ``coef`` (6, 4, 3), ``swing`` (6,) and ``up`` (6, 3)
(:math:`Z_i`), the world bases (8, 51) and (11, 51) and the terrain rotation (3, 3). A
modulation is an (11,) array (:func:`~hexapod_env.planner.offsets.modulation`): sigma,
sigma', then the height, roll and pitch offset triples.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.planner.blend import blend_value
from hexapod_env.planner.kinematics import ik_joint_rows, ik_targets
from hexapod_env.planner.posture import MOUNT_CS, leg_targets_kernel, world_attitude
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


@kernel
def _scale(values, sigma, sigma_dot):
    """:func:`~hexapod_env.planner.offsets.scale` (the chain rule), compiled."""
    x, d, dd = values
    return x, sigma * d, sigma * sigma * dd + sigma_dot * d


@kernel
def _add(values, offset):
    """:func:`~hexapod_env.planner.offsets.add`: the sum of two triples (``values`` itself
    for a zero offset)."""
    if offset[0] == 0.0 and offset[1] == 0.0 and offset[2] == 0.0:
        return values
    return values[0] + offset[0], values[1] + offset[1], values[2] + offset[2]


@kernel
def _triple(a, i):
    """``a[i : i + 3]`` as a float triple."""
    return a[i], a[i + 1], a[i + 2]


@kernel
def phase_timing(params, tau, modulation):
    """Timing laws ``(s_x, s_h, lift, progress)`` at local time ``tau`` [s], each a
    ``(value, rate, acceleration)`` triple; ``s_h`` is ``s_x`` in stop-and-go motion (law 0).
    The modulation's ``(sigma, sigma')`` turn planner-time rates into real-time ones, unless
    they are (1, 0)."""
    duration = params[1]
    p = params
    knots = (p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12])
    split = params[0] != 0.0
    if split:
        sx = blend_value(duration, params[13], params[14], tau)
        sh = scurve_value(duration, knots, tau)
    else:
        sx = scurve_value(duration, knots, tau)
        sh = sx
    lift, progress = swing_value(params[15], params[16], int(params[17]), tau)
    sigma, sigma_dot = modulation[0], modulation[1]
    if sigma == 1.0 and sigma_dot == 0.0:
        return sx, sh, lift, progress
    sx = _scale(sx, sigma, sigma_dot)
    sh = _scale(sh, sigma, sigma_dot) if split else sx
    return sx, sh, _scale(lift, sigma, sigma_dot), _scale(progress, sigma, sigma_dot)


@kernel
def _tilts(modulation) -> bool:
    """Whether the roll or pitch offset (or a derivative) is non-zero."""
    tilted = False
    for i in range(5, 11):
        tilted = tilted or modulation[i] != 0.0
    return tilted


@kernel
def _rise(shape, sx, sh, modulation):
    """Rise ``r`` of the trunk along the normal beyond ``s_x db`` and whether it is non-zero:
    a height change on its own law plus the height offset."""
    height = _triple(modulation, 2)
    if shape[1] == 0.0:
        return height, not (height[0] == 0.0 and height[1] == 0.0 and height[2] == 0.0)
    dh = shape[9]
    return _add((dh * (sh[0] - sx[0]), dh * (sh[1] - sx[1]), dh * (sh[2] - sx[2])), height), True


@kernel
def trunk_triples(shape, sx, sh, modulation):
    """Trunk ``(x, height, roll, pitch)`` triples in the terrain frame, offsets included."""
    x0, h0, r0, p0 = shape[4], shape[5], shape[6], shape[7]
    dx, dh, dr, dp = shape[8], shape[9], shape[10], shape[11]
    s, sd, sdd = sx
    u, ud, udd = sh
    x = (x0 + s * dx, sd * dx, sdd * dx)
    z = _add((h0 + u * dh, ud * dh, udd * dh), _triple(modulation, 2))
    roll = _add((r0 + u * dr, ud * dr, udd * dr), _triple(modulation, 5))
    pitch = _add((p0 + u * dp, ud * dp, udd * dp), _triple(modulation, 8))
    return x, z, roll, pitch


@kernel
def phase_targets(phase, timing, modulation, out) -> None:
    """Leg-frame foot position, velocity and acceleration (9) of every leg into ``out``
    (6, 9): the affine form where the attitude stays constant (raised by ``r`` along
    :math:`Z_i`), else eq. 40 (:func:`~hexapod_env.planner.posture.leg_targets_kernel`).

    Args:
        phase: The phase's arrays (module docstring). timing: Of :func:`phase_timing`.
    """
    _, shape, f0, df, lift_height, coef, swing, up = phase[:8]
    sx, sh, lift, progress = timing
    if shape[2] != 0.0 or _tilts(modulation):
        trunk = np.empty((4, 3))
        for i, values in enumerate(trunk_triples(shape, sx, sh, modulation)):
            for j in range(3):
                trunk[i, j] = values[j]
        leg_targets_kernel(f0, df, lift_height, MOUNT_CS, trunk, lift, progress, out)
        return
    s, sd, sdd = sx
    lf, lfd, lfdd = lift
    pg, pgd, pgdd = progress
    affine_targets(coef, swing, s, sd, sdd, lf, lfd, lfdd, pg, pgd, pgdd, out)
    (r, rd, rdd), raised = _rise(shape, sx, sh, modulation)
    if not raised:
        return
    for i in range(out.shape[0]):
        for j in range(3):
            out[i, j] -= r * up[i, j]
            out[i, 3 + j] -= rd * up[i, j]
            out[i, 6 + j] -= rdd * up[i, j]


@kernel
def phase_world(phase, timing, modulation, vectors, rotation) -> bool:
    """World vectors (17, 3) (:meth:`PhaseKernel.world_basis`'s rows) into ``vectors`` and,
    where the trunk tilts, its rotation into ``rotation``; returns whether it tilts (else the
    rotation is the phase's constant one, left unwritten)."""
    shape, basis, raised_basis, terrain = phase[1], phase[8], phase[9], phase[10]
    sx, sh, lift, progress = timing
    s, sd, sdd = sx
    coeffs = (1.0, s, sd, sdd, progress[0], progress[1], lift[0], lift[1])
    rise, raised = _rise(shape, sx, sh, modulation)
    if raised:
        basis_product(coeffs + rise, raised_basis, vectors)
    else:
        basis_product(coeffs, basis, vectors)
    if shape[2] == 0.0 and not _tilts(modulation):
        return False
    _, _, roll, pitch = trunk_triples(shape, sx, sh, modulation)
    world_attitude(roll, pitch, terrain, vectors, rotation)
    return True


@kernel
def modulated_sample(phase, tau, modulation, targets, values, joints, vectors, rotation):
    """A phase's sample at local time ``tau`` [s] under ``modulation``: leg targets (6, 9),
    their inverse kinematics ``values`` (6, 10: q, q̇, q̈, reach per leg), the joint rows
    (3, 18) and the world vectors (17, 3) and rotation (:func:`phase_world`).

    Returns:
        Whether the trunk tilts (``rotation`` written).
    """
    timing = phase_timing(phase[0], tau, modulation)
    phase_targets(phase, timing, modulation, targets)
    ik_targets(targets, values)
    for i in range(values.shape[0]):
        for row in range(3):
            for j in range(3):
                joints[row, 3 * i + j] = values[i, 3 * row + j]
    return phase_world(phase, timing, modulation, vectors, rotation)


@kernel
def phase_grid(phase, taus, modulation, targets, values) -> None:
    """Leg targets (n, 6, 9) and their IK values (n, 6, 10) at the local times ``taus`` (n,)
    [s]: :func:`phase_timing`, :func:`phase_targets` and the IK of each, in one call (the
    sample grid of a phase's check, :func:`~hexapod_env.planner.validation.check_phase`)."""
    for n in range(taus.shape[0]):
        timing = phase_timing(phase[0], taus[n], modulation)
        phase_targets(phase, timing, modulation, targets[n])
        ik_targets(targets[n], values[n])


__all__ = [
    "affine_joints",
    "affine_targets",
    "basis_product",
    "modulated_sample",
    "phase_grid",
    "phase_targets",
    "phase_timing",
    "phase_world",
    "plain_sample",
    "trunk_triples",
]
