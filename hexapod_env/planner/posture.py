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

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.model import robot
from hexapod_env.planner.phases import attitude_entries

Triple = tuple[float, float, float]

MOUNT_COS_SIN = tuple(
    (float(rot[0, 0]), float(rot[1, 0]))
    for rot in (robot.mount_rotation(leg) for leg in robot.LEG_NAMES)
)
"""Cosine and sine of the mounting angle of every leg [-]."""
TRUNK_RADIUS = robot.GEOMETRY.trunk_radius


def leg_matrix(rot, c: float, s: float) -> tuple[float, ...]:
    """Rows of ``M_i^T R^T`` flattened to 9 floats, for a leg mounted at cos/sin ``(c, s)``.

    Row 0 of ``M_i^T R^T`` is ``c R[:, 0] + s R[:, 1]``, row 1 ``c R[:, 1] - s R[:, 0]`` and
    row 2 ``R[:, 2]`` (compilable: ``rot`` is three float triples).
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot
    return (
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


def leg_matrices(rot) -> tuple[tuple[float, ...], ...]:
    """:func:`leg_matrix` of every leg, for the attitude ``rot`` (rows of R)."""
    rot = tuple(tuple(row) for row in rot)
    return tuple(leg_matrix(rot, c, s) for c, s in MOUNT_COS_SIN)


def angular_motion(roll: Triple, pitch: Triple):
    """Angular velocity and acceleration (terrain frame) of the attitude (compilable).

    Args:
        roll: ``(roll, roll', roll'')`` [rad, rad/s, rad/s^2].
        pitch: ``(pitch, pitch', pitch'')`` [rad, rad/s, rad/s^2].
    """
    r, rd, rdd = roll
    p, pd, pdd = pitch
    cp, sp = math.cos(p), math.sin(p)
    w = (rd * cp, pd, -rd * sp)
    e = (rdd * cp - rd * pd * sp, pdd, -rdd * sp - rd * pd * cp)
    return w, e


_angular_motion = kernel(angular_motion)


@kernel
def world_attitude(roll, pitch, terrain_rotation, vectors, rotation) -> None:
    """World-frame trunk rates (:func:`angular_motion`) and attitude, written in place.

    ``vectors[3]`` and ``vectors[4]`` become R_t w and R_t e, and ``rotation`` R_t R, with
    R_t the terrain-to-world rotation.
    """
    w, e = _angular_motion(roll, pitch)
    rot = _attitude_entries(roll[0], pitch[0])
    rt = terrain_rotation
    for a in range(3):
        vectors[3, a] = rt[a, 0] * w[0] + rt[a, 1] * w[1] + rt[a, 2] * w[2]
        vectors[4, a] = rt[a, 0] * e[0] + rt[a, 1] * e[1] + rt[a, 2] * e[2]
        for b in range(3):
            rotation[a, b] = rt[a, 0] * rot[0][b] + rt[a, 1] * rot[1][b] + rt[a, 2] * rot[2][b]


_attitude_entries = kernel(attitude_entries)
_leg_matrix = kernel(leg_matrix)
MOUNT_CS = np.array(MOUNT_COS_SIN)
"""(6, 2) array of :data:`MOUNT_COS_SIN`, for the kernels."""


@kernel
def leg_targets_kernel(f0, df, h, mount, trunk, lift, progress, out) -> None:
    """Leg-frame foot position, velocity and acceleration (9 floats) of every leg into
    ``out`` (n, 9), for a general trunk motion (the module docstring's formulas).

    Args:
        f0, df, h: Start positions (n, 3) and displacements (n, 3) of the feet [m] and their
            lift heights (n,) [m] (0 for support legs).
        mount: Cosine and sine of each leg's mounting angle (n, 2) (:data:`MOUNT_CS`).
        trunk: ``(x, height, roll, pitch)`` rows of value, rate, acceleration (4, 3) [m, m/s,
            m/s^2] and [rad, rad/s, rad/s^2].
        lift, progress: ``(l, l', l'')`` of the swing lift and ``(p, p', p'')`` of the swing
            progress [-, 1/s, 1/s^2].
    """
    bx, vx, ax = trunk[0, 0], trunk[0, 1], trunk[0, 2]
    bz, vz, az = trunk[1, 0], trunk[1, 1], trunk[1, 2]
    roll = (trunk[2, 0], trunk[2, 1], trunk[2, 2])
    pitch = (trunk[3, 0], trunk[3, 1], trunk[3, 2])
    (wx, wy, wz), (ex, ey, ez) = _angular_motion(roll, pitch)
    rot = _attitude_entries(roll[0], pitch[0])
    lf, lfd, lfdd = lift[0], lift[1], lift[2]
    pg, pgd, pgdd = progress[0], progress[1], progress[2]
    for i in range(f0.shape[0]):
        # d = f - b, u = d', and the foot's own acceleration (zero for support feet).
        dx = f0[i, 0] + pg * df[i, 0] - bx
        dy = f0[i, 1] + pg * df[i, 1]
        dz = f0[i, 2] + pg * df[i, 2] - bz + lf * h[i]
        ux, uy, uz = pgd * df[i, 0] - vx, pgd * df[i, 1], pgd * df[i, 2] + lfd * h[i] - vz
        fx, fy, fz = pgdd * df[i, 0] - ax, pgdd * df[i, 1], pgdd * df[i, 2] + lfdd * h[i] - az
        gx, gy, gz = ux - wy * dz + wz * dy, uy - wz * dx + wx * dz, uz - wx * dy + wy * dx
        sx, sy, sz = ux + gx, uy + gy, uz + gz
        hx = fx - (ey * dz - ez * dy + wy * sz - wz * sy)
        hy = fy - (ez * dx - ex * dz + wz * sx - wx * sz)
        hz = fz - (ex * dy - ey * dx + wx * sy - wy * sx)
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = _leg_matrix(rot, mount[i, 0], mount[i, 1])
        out[i, 0] = m0 * dx + m1 * dy + m2 * dz - TRUNK_RADIUS
        out[i, 1] = m3 * dx + m4 * dy + m5 * dz
        out[i, 2] = m6 * dx + m7 * dy + m8 * dz
        out[i, 3] = m0 * gx + m1 * gy + m2 * gz
        out[i, 4] = m3 * gx + m4 * gy + m5 * gz
        out[i, 5] = m6 * gx + m7 * gy + m8 * gz
        out[i, 6] = m0 * hx + m1 * hy + m2 * hz
        out[i, 7] = m3 * hx + m4 * hy + m5 * hz
        out[i, 8] = m6 * hx + m7 * hy + m8 * hz
