"""Per-phase evaluation kernel, precomputed so that sampling fits a 1 kHz control loop.

Everything is expressed in the terrain frame. For a foot at ``f`` (support feet have
``f' = f'' = 0``) and the trunk at ``b`` with rotation ``R``, angular velocity ``w`` and angular
acceleration ``e`` (all in the terrain frame), eq. 40 and its time derivatives read::

    d = f - b                                   p_B = R^T d
    g = d' - w x d                              v_B = R^T g
    h = d'' - e x d - w x (d' + g)              a_B = R^T h

and the leg frame follows with the constant mount rotation ``M_i``: ``x_leg = M_i^T x_B``
(minus the coxa offset for positions). :func:`kinematics.ik_point` then gives the joints.

In a phase with constant attitude (every phase but a first one that tilts the trunk) ``w = e = 0``
and ``C_i = M_i^T R^T`` is constant. The foot and trunk paths are affine in the S-curve value
``s``, the swing progress ``p`` and the lift ``l``, so the leg-frame target is too::

    x_leg = A_i + p B_i + l H_i - s K_i,   A_i = C_i (f0_i - b0) - r e_x,
    B_i = C_i df_i,  H_i = h_i C_i e_z,  K_i = C_i db

and its time derivatives follow by replacing ``(p, l, s)`` with their rates. These terms are
precomputed once per phase. Likewise every world-frame output vector (trunk position, velocity,
acceleration, foot positions and velocities) is one product of the coefficients
``(1, s, s', s'', p, p', l, l')`` with a per-phase basis.
"""

from __future__ import annotations

import math

import numpy as np

from hexapod_env import robot
from hexapod_env.planner.kinematics import ik_point
from hexapod_env.planner.phases import Phase, attitude_matrix

_MOUNT_COS_SIN = tuple(
    (float(rot[0, 0]), float(rot[1, 0]))
    for rot in (robot.mount_rotation(leg) for leg in robot.LEG_NAMES)
)
_TRUNK_RADIUS = robot.GEOMETRY.trunk_radius


def _leg_matrices(rot) -> tuple[tuple[float, ...], ...]:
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
        for c, s in _MOUNT_COS_SIN
    )


class PhaseKernel:
    """Evaluator of one :class:`Phase` at a local time, on plain floats where it pays.

    Args:
        phase: The planned phase (terrain frame).
        terrain_rotation: Terrain-to-world rotation (3, 3).
    """

    def __init__(self, phase: Phase, terrain_rotation: np.ndarray):
        self.phase = phase
        self.terrain_rotation = terrain_rotation
        start, end = phase.start, phase.end
        self.body0 = (start.x, start.height, start.roll, start.pitch)
        self.body_delta = (
            end.x - start.x,
            end.height - start.height,
            end.roll - start.roll,
            end.pitch - start.pitch,
        )
        self.rotating = self.body_delta[2] != 0.0 or self.body_delta[3] != 0.0
        rot = attitude_matrix(start.roll, start.pitch)
        self.fixed_world_rotation = terrain_rotation @ rot
        self.fixed_world_rotation.flags.writeable = False
        # Read-only stance mask while the swing legs are in the air.
        self.swing_stance = ~phase.swing
        self.swing_stance.flags.writeable = False
        self.feet = tuple(
            (tuple(f0.tolist()), tuple(df.tolist()), float(lift))
            for f0, df, lift in zip(phase.feet_start, phase.feet_delta, phase.lift, strict=True)
        )
        self.affine = None if self.rotating else self._affine_terms(_leg_matrices(rot.tolist()))
        self.world_basis = self._world_basis()

    def _affine_terms(self, legs):
        """Per leg ``(A, K, None)`` for support legs or ``(A, K, (B, H))`` for swing legs."""
        dx, dh = self.body_delta[0], self.body_delta[1]
        b0 = np.array([self.body0[0], 0.0, self.body0[1]])
        terms = []
        for (f0, df, h), m in zip(self.feet, legs, strict=True):
            c = np.array(m).reshape(3, 3)
            a = c @ (np.array(f0) - b0) - np.array([_TRUNK_RADIUS, 0.0, 0.0])
            k = c @ np.array([dx, 0.0, dh])
            swing = None if h == 0.0 else (tuple((c @ df).tolist()), tuple((h * c[:, 2]).tolist()))
            terms.append((tuple(a.tolist()), tuple(k.tolist()), swing))
        return tuple(terms)

    def _world_basis(self) -> np.ndarray:
        """Basis (8, 51) of the 17 world vectors over ``(1, s, s', s'', p, p', l, l')``.

        Rows of the (17, 3) result: trunk position, velocity, acceleration, angular velocity and
        acceleration (zero here; filled in by :meth:`world` in tilting phases), six foot positions
        and six foot velocities.
        """
        basis = np.zeros((8, 17, 3))
        db = np.array([self.body_delta[0], 0.0, self.body_delta[1]])
        basis[0, 0] = (self.body0[0], 0.0, self.body0[1])
        basis[1, 0] = basis[2, 1] = basis[3, 2] = db
        lift = self.phase.lift[:, None] * np.array([0.0, 0.0, 1.0])
        basis[0, 5:11] = self.phase.feet_start
        basis[4, 5:11] = basis[5, 11:17] = self.phase.feet_delta
        basis[6, 5:11] = basis[7, 11:17] = lift
        return (basis @ self.terrain_rotation.T).reshape(8, 51)

    def world(self, scurve, lift, progress) -> tuple[np.ndarray, np.ndarray]:
        """World-frame vectors (17, 3) (see :meth:`_world_basis`) and trunk rotation (3, 3)."""
        s, sd, sdd = scurve
        coeffs = np.array((1.0, s, sd, sdd, progress[0], progress[1], lift[0], lift[1]))
        vectors = (coeffs @ self.world_basis).reshape(17, 3)
        if not self.rotating:
            return vectors, self.fixed_world_rotation
        rt = self.terrain_rotation
        w, e, rot = self._attitude(s, sd, sdd)
        vectors[3], vectors[4] = rt @ w, rt @ e
        return vectors, rt @ rot

    def _attitude(self, s, sd, sdd):
        """Angular velocity, angular acceleration (terrain frame) and attitude matrix at ``s``."""
        _, _, r0, p0 = self.body0
        _, _, dr, dp = self.body_delta
        pitch = p0 + s * dp
        cp, sp = math.cos(pitch), math.sin(pitch)
        rd, pd, rdd, pdd = sd * dr, sd * dp, sdd * dr, sdd * dp
        w = (rd * cp, pd, -rd * sp)
        e = (rdd * cp - rd * pd * sp, pdd, -rdd * sp - rd * pd * cp)
        return w, e, attitude_matrix(r0 + s * dr, pitch)

    def targets(self, scurve, lift, progress) -> list[tuple[float, ...]]:
        """Leg-frame foot position, velocity and acceleration (9 floats) of every leg.

        Args:
            scurve: ``(s, s', s'')`` of the trunk S-curve [-, 1/s, 1/s^2].
            lift: ``(l, l', l'')`` of the swing lift [-, 1/s, 1/s^2].
            progress: ``(p, p', p'')`` of the swing progress [-, 1/s, 1/s^2].
        """
        if self.affine is not None:
            return self._affine_targets(scurve, lift, progress)
        return self._rotating_targets(scurve, lift, progress)

    def _affine_targets(self, scurve, lift, progress):
        s, sd, sdd = scurve
        lf, lfd, lfdd = lift
        pg, pgd, pgdd = progress
        out = []
        for (a0, a1, a2), (k0, k1, k2), swing in self.affine:
            if swing is None:
                out.append(
                    (a0 - s * k0, a1 - s * k1, a2 - s * k2)
                    + (-sd * k0, -sd * k1, -sd * k2, -sdd * k0, -sdd * k1, -sdd * k2)
                )
                continue
            (b0, b1, b2), (h0, h1, h2) = swing
            out.append(
                (
                    a0 + pg * b0 + lf * h0 - s * k0,
                    a1 + pg * b1 + lf * h1 - s * k1,
                    a2 + pg * b2 + lf * h2 - s * k2,
                    pgd * b0 + lfd * h0 - sd * k0,
                    pgd * b1 + lfd * h1 - sd * k1,
                    pgd * b2 + lfd * h2 - sd * k2,
                    pgdd * b0 + lfdd * h0 - sdd * k0,
                    pgdd * b1 + lfdd * h1 - sdd * k1,
                    pgdd * b2 + lfdd * h2 - sdd * k2,
                )
            )
        return out

    def _rotating_targets(self, scurve, lift, progress):
        s, sd, sdd = scurve
        x0, h0, _, _ = self.body0
        dxb, dhb, _, _ = self.body_delta
        bx, bz, vx, vz, ax, az = (
            x0 + s * dxb,
            h0 + s * dhb,
            sd * dxb,
            sd * dhb,
            sdd * dxb,
            sdd * dhb,
        )
        (wx, wy, wz), (ex, ey, ez), rot = self._attitude(s, sd, sdd)
        lf, lfd, lfdd = lift
        pg, pgd, pgdd = progress
        out = []
        for (f0, df, h), m in zip(self.feet, _leg_matrices(rot.tolist()), strict=True):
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
                    m0 * dx + m1 * dy + m2 * dz - _TRUNK_RADIUS,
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

    @staticmethod
    def joints(targets) -> list[float]:
        """Flat list of the :func:`ik_point` 10-tuples (q, q̇, q̈, reach) for leg ``targets``."""
        out = []
        for target in targets:
            out.extend(ik_point(*target))
        return out
