"""Leg-frame foot targets for a general trunk motion (eq. 40 and its time derivatives).

Everything is in the terrain frame. The trunk state is given as value, rate and acceleration of
its position along terrain x, its height along the normal, and its roll and pitch (attitude
``R = R_y(pitch) R_x(roll)``). For a foot at ``f`` (support feet have ``f' = f'' = 0``) and the
trunk at ``b`` with angular velocity ``w`` and acceleration ``e``::

    d = f - b                                   p_B = R^T d
    g = d' - w x d                              v_B = R^T g
    h = d'' - e x d - w x (d' + g)              a_B = R^T h

and the leg frame follows with the constant mount rotation ``M_i``: ``x_leg = M_i^T x_B``
(minus the coxa offset for positions).
"""

from __future__ import annotations

import math

from hexapod_env import robot
from hexapod_env.planner.phases import attitude_matrix

Triple = tuple[float, float, float]

MOUNT_COS_SIN = tuple(
    (float(rot[0, 0]), float(rot[1, 0]))
    for rot in (robot.mount_rotation(leg) for leg in robot.LEG_NAMES)
)
"""Cosine and sine of the mounting angle of every leg [-]."""
TRUNK_RADIUS = robot.GEOMETRY.trunk_radius


def leg_matrices(rot) -> tuple[tuple[float, ...], ...]:
    """Rows of ``M_i^T R^T`` for every leg, flattened to 9 floats each.

    Row 0 of ``M_i^T R^T`` is ``c_i R[:, 0] + s_i R[:, 1]``, row 1 ``c_i R[:, 1] - s_i R[:, 0]``
    and row 2 ``R[:, 2]``, with ``(c_i, s_i)`` the cosine and sine of the mounting angle.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot
    return tuple(
        (
            c * r00 + s * r01,
            c * r10 + s * r11,
            c * r20 + s * r21,
            c * r01 - s * r00,
            c * r11 - s * r10,
            c * r21 - s * r20,
            r02,
            r12,
            r22,
        )
        for c, s in MOUNT_COS_SIN
    )


def attitude_motion(roll: Triple, pitch: Triple):
    """Angular velocity, angular acceleration (terrain frame) and attitude matrix (3, 3).

    Args:
        roll: ``(roll, roll', roll'')`` [rad, rad/s, rad/s^2].
        pitch: ``(pitch, pitch', pitch'')`` [rad, rad/s, rad/s^2].
    """
    r, rd, rdd = roll
    p, pd, pdd = pitch
    cp, sp = math.cos(p), math.sin(p)
    w = (rd * cp, pd, -rd * sp)
    e = (rdd * cp - rd * pd * sp, pdd, -rdd * sp - rd * pd * cp)
    return w, e, attitude_matrix(r, p)


def leg_targets(feet, trunk, lift: Triple, progress: Triple) -> list[tuple[float, ...]]:
    """Leg-frame foot position, velocity and acceleration (9 floats) of every leg.

    Args:
        feet: Per leg ``(f0, df, h)``: start position (3,) and displacement (3,) of the foot
            [m] and its lift height [m] (0 for support legs).
        trunk: ``(x, height, roll, pitch)`` triples of the trunk [m, m/s, m/s^2] and [rad,
            rad/s, rad/s^2].
        lift: ``(l, l', l'')`` of the swing lift [-, 1/s, 1/s^2].
        progress: ``(p, p', p'')`` of the swing progress [-, 1/s, 1/s^2].
    """
    (bx, vx, ax), (bz, vz, az), roll, pitch = trunk
    (wx, wy, wz), (ex, ey, ez), rot = attitude_motion(roll, pitch)
    lf, lfd, lfdd = lift
    pg, pgd, pgdd = progress
    out = []
    for (f0, df, h), m in zip(feet, leg_matrices(rot.tolist()), strict=True):
        # d = f - b, u = d', and the foot's own acceleration (zero for support feet).
        dx, dy, dz = f0[0] + pg * df[0] - bx, f0[1] + pg * df[1], f0[2] + pg * df[2] - bz
        dz += lf * h
        ux, uy, uz = pgd * df[0] - vx, pgd * df[1], pgd * df[2] + lfd * h - vz
        fx, fy, fz = pgdd * df[0] - ax, pgdd * df[1], pgdd * df[2] + lfdd * h - az
        gx, gy, gz = ux - wy * dz + wz * dy, uy - wz * dx + wx * dz, uz - wx * dy + wy * dx
        sx, sy, sz = ux + gx, uy + gy, uz + gz
        hx = fx - (ey * dz - ez * dy + wy * sz - wz * sy)
        hy = fy - (ez * dx - ex * dz + wz * sx - wx * sz)
        hz = fz - (ex * dy - ey * dx + wx * sy - wy * sx)
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
        out.append(
            (
                m0 * dx + m1 * dy + m2 * dz - TRUNK_RADIUS,
                m3 * dx + m4 * dy + m5 * dz,
                m6 * dx + m7 * dy + m8 * dz,
                m0 * gx + m1 * gy + m2 * gz,
                m3 * gx + m4 * gy + m5 * gz,
                m6 * gx + m7 * gy + m8 * gz,
                m0 * hx + m1 * hy + m2 * hz,
                m3 * hx + m4 * hy + m5 * hz,
                m6 * hx + m7 * hy + m8 * hz,
            )
        )
    return out
