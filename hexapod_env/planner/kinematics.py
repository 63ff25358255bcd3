"""Analytic kinematics of one ElSpider 3R leg (coxa, thigh, shank).

Leg frame (see :mod:`hexapod_env.model.robot`): origin at the coxa joint, x radial, z up. The coxa
turns about +z, thigh and shank about the coxa-rotated +y axis; a positive angle about +y maps
x towards -z. With ``c_i = cos q_i``, ``q23 = q2 + q3`` the foot centre is::

    rho = L_coxa + L_thigh cos q2 - L_shank sin q23      (radial distance in the coxa plane)
    z   = -L_thigh sin q2 - L_shank cos q23
    p   = (rho c1, rho s1, z)

so ``q = 0`` puts the foot at ``(L_coxa + L_thigh, 0, -L_shank)``. The inverse kinematics takes
the branch ``|q3| <= pi/2`` (knee above the foot), the one holding ``q = 0``; the 2x2 planar
Jacobian has determinant ``-L_thigh L_shank cos q3``, singular only at the shank limits.
FK and Jacobians broadcast over leading axes (``(..., 3)`` arrays); :func:`ik_point` works on
plain floats for speed, :func:`ik_points` loops it over rows and :func:`ik_targets` runs it
compiled over the legs of one planner sample (the same arithmetic, but for ``hypot``).
"""

from __future__ import annotations

import math

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.model import robot

LIMIT_TOL = 1e-9
"""Slack allowed on joint limits and on the reach test [rad] / [-]."""
MIN_RADIAL = 1e-6
"""Smallest radial foot distance from the coxa axis accepted by the IK [m]."""
PLAN_MAX_REACH = 0.99
"""Largest |knee argument| of a planned phase's targets [-] (:mod:`~.validation`): the knee
stays at least 8° from straight (and from folded), where the IK rates are singular (NaN at
exactly 1); the margin also covers the motion between two validation samples."""

_G = robot.GEOMETRY
_LC, _LT, _LS = _G.coxa_length, _G.thigh_length, _G.shank_length
_LO, _HI = (lim.reshape(robot.N_LEGS, 3) for lim in robot.joint_limits())


def leg_fk(q: np.ndarray) -> np.ndarray:
    """Foot-centre position in the leg frame [m] for joint angles ``q`` (..., 3) [rad]."""
    q = np.asarray(q, dtype=float)
    q1, q2, q23 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
    rho = _LC + _LT * np.cos(q2) - _LS * np.sin(q23)
    z = -_LT * np.sin(q2) - _LS * np.cos(q23)
    return np.stack([rho * np.cos(q1), rho * np.sin(q1), z], axis=-1)


def _planar_partials(q2, q23):
    """Partial derivatives of (rho, z) by (q2, q3): (r2, r3, z2, z3) [m/rad]."""
    s2, c2, s23, c23 = np.sin(q2), np.cos(q2), np.sin(q23), np.cos(q23)
    r3 = -_LS * c23
    z3 = _LS * s23
    return -_LT * s2 + r3, r3, -_LT * c2 + z3, z3


def leg_jacobian(q: np.ndarray) -> np.ndarray:
    """Foot-velocity Jacobian dp/dq (..., 3, 3) [m/rad] in the leg frame."""
    q = np.asarray(q, dtype=float)
    q1, q2, q23 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
    c1, s1 = np.cos(q1), np.sin(q1)
    rho = _LC + _LT * np.cos(q2) - _LS * np.sin(q23)
    r2, r3, z2, z3 = _planar_partials(q2, q23)
    zero = np.zeros_like(rho)
    rows = [[-rho * s1, c1 * r2, c1 * r3], [rho * c1, s1 * r2, s1 * r3], [zero, z2, z3]]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def leg_jacobian_dot(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Time derivative of :func:`leg_jacobian` (..., 3, 3) [m/(rad s)] at rates ``qd`` [rad/s]."""
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    q1, q2, q23 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
    w1, w2, w23 = qd[..., 0], qd[..., 1], qd[..., 1] + qd[..., 2]
    c1, s1 = np.cos(q1), np.sin(q1)
    s2, c2, s23, c23 = np.sin(q2), np.cos(q2), np.sin(q23), np.cos(q23)
    rho = _LC + _LT * c2 - _LS * s23
    r2, r3, z2, z3 = _planar_partials(q2, q23)
    rho_d = r2 * w2 + r3 * (w23 - w2)
    # Time derivatives of the planar partials.
    r3d, z3d = _LS * s23 * w23, _LS * c23 * w23
    r2d, z2d = -_LT * c2 * w2 + r3d, _LT * s2 * w2 + z3d
    zero = np.zeros_like(rho)
    rows = [
        [-rho_d * s1 - rho * c1 * w1, c1 * r2d - s1 * w1 * r2, c1 * r3d - s1 * w1 * r3],
        [rho_d * c1 - rho * s1 * w1, s1 * r2d + c1 * w1 * r2, s1 * r3d + c1 * w1 * r3],
        [zero, z2d, z3d],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def ik_point(x, y, z, vx, vy, vz, ax, ay, az) -> tuple[float, ...]:
    """Joint motion of one leg from its foot motion, on plain floats and without checks.

    Uses ``q̇ = J⁻¹ v`` and ``q̈ = J⁻¹ (a - J̇ q̇)`` in closed form: the tangential foot motion
    drives the coxa, the radial and vertical motion the planar thigh-shank pair.

    Args:
        x, y, z: Foot position in the leg frame [m].
        vx, vy, vz: Foot velocity [m/s].
        ax, ay, az: Foot acceleration [m/s^2].

    Returns:
        ``(q1, q2, q3, qd1, qd2, qd3, qdd1, qdd2, qdd3, reach)`` [rad, rad/s, rad/s^2, -]; the
        knee argument ``reach`` lies within [-1, 1] for reachable targets, which otherwise give
        NaN joint values; at ``|reach| = 1`` (singular, ``|q3| = pi/2``) the rates are NaN.
    """
    return ik_radial(math.hypot(x, y), x, y, z, vx, vy, vz, ax, ay, az)


def ik_radial(rho, x, y, z, vx, vy, vz, ax, ay, az) -> tuple[float, ...]:
    """:func:`ik_point` given the radial distance ``rho = hypot(x, y)`` [m].

    Plain float arithmetic, so that it also compiles (:func:`ik_targets`); ``hypot`` is left
    to the caller because Python's ``math.hypot`` and the C library's differ in the last bit.
    """
    nan = math.nan
    u = rho - _LC
    d2 = u * u + z * z
    reach = (d2 - _LT * _LT - _LS * _LS) / (2.0 * _LT * _LS)
    if not -1.0 <= reach <= 1.0:
        if not abs(reach) <= 1.0 + LIMIT_TOL:
            return (nan, nan, nan, nan, nan, nan, nan, nan, nan, reach)
        reach = max(-1.0, min(1.0, reach))
    if rho < MIN_RADIAL or d2 < MIN_RADIAL * MIN_RADIAL:
        return (nan, nan, nan, nan, nan, nan, nan, nan, nan, math.inf)
    c1, s1 = x / rho, y / rho
    s3 = -reach
    c3 = math.sqrt(1.0 - s3 * s3)
    # q2 = atan2(-z, u) - atan2(B, A) with A = L_t - L_s s3, B = L_s c3 and A^2 + B^2 = u^2 + z^2.
    big_a, big_b = _LT - _LS * s3, _LS * c3
    inv_d2 = 1.0 / d2
    c2, s2 = (u * big_a - z * big_b) * inv_d2, (-z * big_a - u * big_b) * inv_d2
    q2 = math.atan2(s2, c2)
    s23, c23 = s2 * c3 + c2 * s3, c2 * c3 - s2 * s3
    r3, z3 = -_LS * c23, _LS * s23
    r2, z2 = -_LT * s2 + r3, -_LT * c2 + z3
    det = r2 * z3 - r3 * z2
    if det == 0.0:  # knee fully stretched or folded (|q3| = pi/2, beyond the shank limits)
        return (math.atan2(y, x), q2, math.asin(s3), nan, nan, nan, nan, nan, nan, reach)
    inv_det = 1.0 / det
    vr, vt = c1 * vx + s1 * vy, c1 * vy - s1 * vx
    w1 = vt / rho
    w2 = (z3 * vr - r3 * vz) * inv_det
    w3 = (r2 * vz - z2 * vr) * inv_det
    ar, at = c1 * ax + s1 * ay, c1 * ay - s1 * ax
    w23sq = (w2 + w3) * (w2 + w3)
    br = ar + rho * w1 * w1 + _LT * c2 * w2 * w2 - z3 * w23sq
    bz = az - _LT * s2 * w2 * w2 + r3 * w23sq
    return (
        math.atan2(y, x),
        q2,
        math.asin(s3),
        w1,
        w2,
        w3,
        (at - 2.0 * vr * w1) / rho,
        (z3 * br - r3 * bz) * inv_det,
        (r2 * bz - z2 * br) * inv_det,
        reach,
    )


_ik_radial = kernel(ik_radial)


@kernel
def _ik_target(t):
    """:func:`ik_radial` of one leg-frame target (9,): position, velocity, acceleration.

    ``rho = hypot(x, y)`` comes from the C library here, which may differ from Python's
    ``math.hypot`` (and so from :func:`ik_point`) in the last bit.
    """
    return _ik_radial(math.hypot(t[0], t[1]), t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8])


@kernel
def ik_targets(targets, out) -> None:
    """:func:`_ik_target` of each row of ``targets`` (n, 9) into ``out`` (n, 10)."""
    for i in range(targets.shape[0]):
        res = _ik_target(targets[i])
        for j in range(10):
            out[i, j] = res[j]


@kernel
def ik_joint_rows(targets, joints) -> None:
    """:func:`_ik_target` of each row of ``targets`` (n, 9), written as joint rows (3, 3n):
    q, q̇, q̈ of every joint, leg by leg (the reach is dropped)."""
    for i in range(targets.shape[0]):
        res = _ik_target(targets[i])
        for row in range(3):
            for j in range(3):
                joints[row, 3 * i + j] = res[3 * row + j]


def ik_points(p: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`ik_point` over arrays of foot positions, velocities, accelerations (N, 3).

    Returns:
        ``(q, qd, qdd, reach)``: (N, 3) joint arrays [rad, rad/s, rad/s^2] and (N,) reach [-].
    """
    rows = [ik_point(*pi, *vi, *ai) for pi, vi, ai in zip(p, v, a, strict=True)]
    rows = np.array(rows).reshape(-1, 10)
    return rows[:, 0:3], rows[:, 3:6], rows[:, 6:9], rows[:, 9]


def check_leg_targets(leg: str, p: np.ndarray, q: np.ndarray, reach: np.ndarray) -> None:
    """Raise ``ValueError`` if any target of ``leg`` is unreachable or violates a joint limit.

    Args:
        leg: Leg name, used for the limits and the message.
        p: Foot targets (N, 3) in the leg frame [m].
        q: IK angles (N, 3) [rad] from :func:`ik_points`.
        reach: Reach argument (N,) from :func:`ik_points`.
    """
    bad = first_bad_target(leg, p, q, reach)
    if bad is not None:
        idx, why = bad
        raise ValueError(f"leg {leg}: foot target {np.round(p[idx], 6).tolist()} m {why}")


def first_bad_target(
    leg: str, p: np.ndarray, q: np.ndarray, reach: np.ndarray, max_reach: float = 1.0 + LIMIT_TOL
) -> tuple[int, str] | None:
    """Index of the first invalid target of ``leg`` and the reason, or None if all are valid.

    Arguments as for :func:`check_leg_targets`; a target with ``|reach| > max_reach`` is out
    of reach (the planner asks for :data:`PLAN_MAX_REACH`).
    """
    i = robot.leg_index(leg)
    rho = np.hypot(p[:, 0], p[:, 1])
    unreachable = (np.abs(reach) > max_reach) | (rho < MIN_RADIAL) | ~np.isfinite(reach)
    unreachable |= ~np.isfinite(q).all(axis=1)
    if unreachable.any():
        return int(np.argmax(unreachable)), "is out of reach"
    low, high = q < _LO[i] - LIMIT_TOL, q > _HI[i] + LIMIT_TOL
    out = (low | high).any(axis=1)
    if out.any():
        idx = int(np.argmax(out))
        j = int(np.argmax(low[idx] | high[idx]))
        lo, hi = _LO[i, j], _HI[i, j]
        name = robot.JOINT_TYPES[j]
        msg = f"needs {name} angle {q[idx, j]:.4f} rad outside [{lo:.4f}, {hi:.4f}]"
        return idx, msg
    return None


def leg_joint_motion(
    leg: str, p: np.ndarray, v: np.ndarray | None = None, a: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint q, q̇, q̈ (3,) of ``leg`` for one foot position, velocity and acceleration.

    See :func:`ik_point` for the method.

    Args:
        leg: Leg name (limits and error messages).
        p: Foot position in the leg frame (3,) [m].
        v: Foot velocity (3,) [m/s]; zero if omitted.
        a: Foot acceleration (3,) [m/s^2]; zero if omitted.

    Raises:
        ValueError: naming the leg and the target if it is unreachable or off the joint limits.
    """
    p = np.asarray(p, dtype=float).reshape(1, 3)
    v = np.zeros(3) if v is None else np.asarray(v, dtype=float)
    a = np.zeros(3) if a is None else np.asarray(a, dtype=float)
    q, qd, qdd, reach = ik_points(p, v.reshape(1, 3), a.reshape(1, 3))
    check_leg_targets(leg, p, q, reach)
    return q[0], qd[0], qdd[0]


def leg_ik(leg: str, p: np.ndarray) -> np.ndarray:
    """Joint angles (3,) [rad] placing the foot of ``leg`` at ``p`` (3,) [m] in the leg frame.

    Raises:
        ValueError: naming the leg and the target if it is unreachable or off the joint limits.
    """
    return leg_joint_motion(leg, p)[0]


def trunk_to_leg(leg: str, p_trunk: np.ndarray) -> np.ndarray:
    """Express trunk-frame points (..., 3) [m] in the frame of ``leg``."""
    rot = robot.mount_rotation(leg)
    return (np.asarray(p_trunk, dtype=float) - robot.mount_position(leg)) @ rot


def feet_in_trunk(q18: np.ndarray) -> np.ndarray:
    """Foot-centre positions (6, 3) [m] in the trunk frame for all 18 joint angles [rad]."""
    q = np.asarray(q18, dtype=float).reshape(robot.N_LEGS, 3)
    feet = leg_fk(q)
    return np.stack(
        [
            robot.mount_position(leg) + robot.mount_rotation(leg) @ feet[i]
            for i, leg in enumerate(robot.LEG_NAMES)
        ]
    )
