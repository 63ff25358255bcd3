"""Per-phase evaluation kernel, precomputed so that sampling fits a 1 kHz control loop.

Everything is expressed in the terrain frame; :mod:`hexapod_env.planner.posture` holds eq. 40
and its derivatives for a general trunk motion. The kernel also owns the timing laws of its
phase: the trunk law ``s_x`` along terrain x (the S-curve, or a
:class:`~hexapod_env.planner.blend.RateBlend` in continuous body motion), the S-curve ``s_h``
of height and attitude changes (``s_h = s_x`` in stop-and-go motion) and the swing timing.

In a phase with constant attitude (every phase but one that tilts the trunk) ``w = e = 0`` and
``C_i = M_i^T R^T`` is constant. The foot and trunk paths are affine in the trunk law ``s``,
the swing progress ``p`` and the lift ``l``, so the leg-frame target is too::

    x_leg = A_i + p B_i + l H_i - s K_i - r Z_i,   A_i = C_i (f0_i - b0) - r_c e_x,
    B_i = C_i df_i,  H_i = h_i C_i e_z,  K_i = C_i db,  Z_i = C_i e_z

with ``r = dh (s_h - s_x) + dz`` the rise of the trunk along the normal beyond ``s_x db``: a
height change following its own law, plus a height offset ``dz`` (zero in the common case, and
then skipped). The time derivatives follow by replacing ``(p, l, s, r)`` with their rates.
These terms are precomputed once per phase. Likewise every world-frame output vector (trunk
position, velocity, acceleration, foot positions and velocities) is one product of the
coefficients ``(1, s, s', s'', p, p', l, l')`` with a per-phase basis, plus ``r`` times the
normal. A roll or pitch offset takes the general path of eq. 40.
"""

from __future__ import annotations

import numpy as np

from hexapod_env.planner import posture
from hexapod_env.planner.blend import RateBlend
from hexapod_env.planner.config import CONTINUOUS
from hexapod_env.planner.kinematics import ik_targets
from hexapod_env.planner.offsets import ZERO, BodyOffset, add, scale
from hexapod_env.planner.phases import Phase, attitude_matrix
from hexapod_env.planner.sampling import affine_joints, affine_targets, basis_product, plain_sample
from hexapod_env.planner.scurve import SCurve
from hexapod_env.planner.swing import PROFILE_IDS, SwingTiming

_TRUNK_RADIUS = posture.TRUNK_RADIUS
_NO_SWING = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


class PhaseKernel:
    """Evaluator of one :class:`Phase` at a local time, on plain floats where it pays.

    Args:
        phase: The planned phase (terrain frame).
        terrain_rotation: Terrain-to-world rotation (3, 3).
    """

    def __init__(self, phase: Phase, terrain_rotation: np.ndarray):
        self.phase = phase
        self.terrain_rotation = terrain_rotation
        cfg = phase.config
        self.duration, self.swing_duration = phase.duration, phase.swing_duration
        self.scurve = SCurve(phase.duration, cfg.jerk_fraction, cfg.accel_fraction)
        self.swing = SwingTiming(self.swing_duration, cfg.transition_fraction, cfg.swing_profile)
        # Height and attitude follow their own law (the S-curve) in continuous motion.
        self.split = cfg.body_motion == CONTINUOUS
        self.x_law = RateBlend(phase.duration, *phase.x_rates) if self.split else self.scurve
        start, end = phase.start, phase.end
        self.body0 = (start.x, start.height, start.roll, start.pitch)
        self.body_delta = (
            end.x - start.x,
            end.height - start.height,
            end.roll - start.roll,
            end.pitch - start.pitch,
        )
        self.split_height = self.split and self.body_delta[1] != 0.0
        self.rotating = self.body_delta[2] != 0.0 or self.body_delta[3] != 0.0
        rot = attitude_matrix(start.roll, start.pitch)
        self.fixed_world_rotation = terrain_rotation @ rot
        self.fixed_world_rotation.flags.writeable = False
        self.normal = terrain_rotation[:, 2].copy()
        # Read-only stance mask while the swing legs are in the air.
        self.swing_stance = ~phase.swing
        self.swing_stance.flags.writeable = False
        self.feet = tuple(
            (tuple(f0.tolist()), tuple(df.tolist()), float(lift))
            for f0, df, lift in zip(phase.feet_start, phase.feet_delta, phase.lift, strict=True)
        )
        self.feet_arrays = (
            np.ascontiguousarray(phase.feet_start, dtype=float),
            np.ascontiguousarray(phase.feet_delta, dtype=float),
            np.ascontiguousarray(phase.lift, dtype=float),
        )
        legs = posture.leg_matrices(rot.tolist())
        self.affine = None if self.rotating else self._affine_terms(legs)
        # The same terms as arrays for the compiled evaluation: (A, K, B, H) per leg, swing flag.
        self._affine_arrays = None if self.affine is None else self._stack_affine(self.affine)
        self.up = tuple((m[2], m[5], m[8]) for m in legs)  # Z_i = C_i e_z
        self.world_basis = self._world_basis()
        # Three more rows for the rise (r, r', r'') along the normal.
        extra = np.zeros((3, 17, 3))
        extra[0, 0] = extra[1, 1] = extra[2, 2] = self.normal
        self.raised_basis = np.vstack([self.world_basis, extra.reshape(3, 51)])
        self.sample_args = self._sample_args() if self.plain else None
        """The fixed arguments of :func:`~hexapod_env.planner.sampling.plain_sample` for
        this phase (None unless plain)."""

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

    @staticmethod
    def _stack_affine(affine) -> tuple[np.ndarray, np.ndarray]:
        coef = np.zeros((len(affine), 4, 3))
        swing = np.zeros(len(affine), dtype=np.bool_)
        for i, (a, k, terms) in enumerate(affine):
            coef[i, 0], coef[i, 1] = a, k
            if terms is not None:
                coef[i, 2], coef[i, 3] = terms
                swing[i] = True
        return coef, swing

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

    def timing(self, tau: float, rate: tuple[float, float] | None = None):
        """Timing laws ``(s_x, s_h, lift, progress)`` at local time ``tau`` [s].

        Each is ``(value, rate, acceleration)`` [-, 1/s, 1/s^2]; ``s_h`` is ``s_x`` itself in
        stop-and-go motion. ``rate`` ``(sigma, sigma')`` turns planner-time derivatives into
        real-time ones (:func:`hexapod_env.planner.offsets.scale`).
        """
        sx = self.x_law.evaluate(tau)
        sh = self.scurve.evaluate(tau) if self.split else sx
        lift, progress = self.swing.evaluate(tau)
        if rate is None:
            return sx, sh, lift, progress
        sx_real = scale(sx, rate)
        sh_real = scale(sh, rate) if self.split else sx_real
        return sx_real, sh_real, scale(lift, rate), scale(progress, rate)

    def _rise(self, sx, sh, offset: BodyOffset | None):
        """Rise ``r`` of the trunk along the normal beyond ``s_x db`` (a triple), or None if 0."""
        height = ZERO if offset is None else offset.height
        if not self.split_height:
            return None if height == ZERO else height
        dh = self.body_delta[1]
        return add((dh * (sh[0] - sx[0]), dh * (sh[1] - sx[1]), dh * (sh[2] - sx[2])), height)

    def trunk(self, sx, sh, offset: BodyOffset | None = None):
        """Trunk ``(x, height, roll, pitch)`` triples in the terrain frame, offset included."""
        x0, h0, r0, p0 = self.body0
        dx, dh, dr, dp = self.body_delta
        s, sd, sdd = sx
        u, ud, udd = sh
        x = (x0 + s * dx, sd * dx, sdd * dx)
        z = (h0 + u * dh, ud * dh, udd * dh)
        roll, pitch = (r0 + u * dr, ud * dr, udd * dr), (p0 + u * dp, ud * dp, udd * dp)
        if offset is None:
            return x, z, roll, pitch
        return x, add(z, offset.height), add(roll, offset.roll), add(pitch, offset.pitch)

    def world(self, timing, offset: BodyOffset | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World-frame vectors (17, 3) (see :meth:`_world_basis`) and trunk rotation (3, 3).

        Args:
            timing: ``(s_x, s_h, lift, progress)`` from :meth:`timing`.
            offset: Trunk offset, or None.
        """
        sx, sh, lift, progress = timing
        s, sd, sdd = sx
        coeffs = (1.0, s, sd, sdd, progress[0], progress[1], lift[0], lift[1])
        rise = self._rise(sx, sh, offset)
        vectors = np.empty((17, 3))
        if rise is None:
            basis_product(coeffs, self.world_basis, vectors)
        else:
            basis_product(coeffs + rise, self.raised_basis, vectors)
        if not self.rotating and (offset is None or not offset.tilts):
            return vectors, self.fixed_world_rotation
        _, _, roll, pitch = self.trunk(sx, sh, offset)
        rotation = np.empty((3, 3))
        posture.world_attitude(roll, pitch, self.terrain_rotation, vectors, rotation)
        return vectors, rotation

    def targets(self, timing, offset: BodyOffset | None = None) -> list[tuple[float, ...]]:
        """Leg-frame foot position, velocity and acceleration (9 floats) of every leg.

        Args:
            timing: ``(s_x, s_h, lift, progress)`` from :meth:`timing`.
            offset: Trunk offset, or None.
        """
        sx, sh, lift, progress = timing
        if self.affine is None or (offset is not None and offset.tilts):
            return posture.leg_targets(self.feet_arrays, self.trunk(sx, sh, offset), lift, progress)
        rise = self._rise(sx, sh, offset)
        if rise is None:
            return self._affine_targets(sx, lift, progress)
        return self._raised_targets(sx, rise, lift, progress)

    def _raised_targets(self, scurve, rise, lift, progress):
        """:meth:`_affine_targets` with the trunk raised by ``rise`` (the ``- r Z_i`` term)."""
        s, sd, sdd = scurve
        r, rd, rdd = rise
        lf, lfd, lfdd = lift
        pg, pgd, pgdd = progress
        out = []
        for ((a0, a1, a2), (k0, k1, k2), swing), (z0, z1, z2) in zip(
            self.affine, self.up, strict=True
        ):
            (b0, b1, b2), (h0, h1, h2) = swing or _NO_SWING
            out.append(
                (
                    a0 + pg * b0 + lf * h0 - s * k0 - r * z0,
                    a1 + pg * b1 + lf * h1 - s * k1 - r * z1,
                    a2 + pg * b2 + lf * h2 - s * k2 - r * z2,
                    pgd * b0 + lfd * h0 - sd * k0 - rd * z0,
                    pgd * b1 + lfd * h1 - sd * k1 - rd * z1,
                    pgd * b2 + lfd * h2 - sd * k2 - rd * z2,
                    pgdd * b0 + lfdd * h0 - sdd * k0 - rdd * z0,
                    pgdd * b1 + lfdd * h1 - sdd * k1 - rdd * z1,
                    pgdd * b2 + lfdd * h2 - sdd * k2 - rdd * z2,
                )
            )
        return out

    def _affine_targets(self, scurve, lift, progress) -> np.ndarray:
        """Leg-frame targets (6, 9) of the affine form ``x_leg = A + p B + l H - s K``."""
        coef, swing = self._affine_arrays
        out = np.empty((coef.shape[0], 9))
        affine_targets(coef, swing, *scurve, *lift, *progress, out)
        return out

    @property
    def plain(self) -> bool:
        """Whether :meth:`plain_joints` serves this phase without an offset (affine targets,
        no separate height law)."""
        return self._affine_arrays is not None and not self.split_height

    def _sample_args(self) -> tuple:
        """The arguments of :func:`~hexapod_env.planner.sampling.plain_sample` that stay
        fixed for this phase: its timing parameters as one vector, the affine terms and the
        world basis."""
        law, swing = self.x_law, self.swing
        if isinstance(law, SCurve):
            laws = (0.0, law.duration, *law._knots, 1.0, 1.0)
        else:
            laws = (1.0, law.duration, *(0.0,) * 11, law.rate_start, law.rate_end)
        profile = float(PROFILE_IDS[swing.profile])
        params = np.array((*laws, swing.duration, swing.transition_fraction, profile))
        return (params, *self._affine_arrays, self.world_basis)

    def plain_sample(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint rows (3, 18) and world vectors (17, 3) at local time ``tau`` [s] without
        offset or time warp, in one compiled call (:attr:`plain` phases only): the same
        values as :meth:`timing`, :meth:`plain_joints` and :meth:`world`."""
        out = np.empty(105)
        joints, vectors = out[:54].reshape(3, 18), out[54:].reshape(17, 3)
        plain_sample(tau, *self.sample_args, joints, vectors)
        return joints, vectors

    def plain_joints(self, timing) -> np.ndarray:
        """Joint rows (3, 18): q, q̇, q̈ of the affine targets, without offset, in one call."""
        sx, _, lift, progress = timing
        coef, swing = self._affine_arrays
        joints = np.empty((3, 3 * coef.shape[0]))
        affine_joints(coef, swing, *sx, *lift, *progress, joints)
        return joints

    @staticmethod
    def joints(targets) -> np.ndarray:
        """The :func:`ik_point` 10-tuples (q, q̇, q̈, reach) of the leg ``targets``, flat (60,)."""
        if type(targets) is not np.ndarray:
            targets = np.asarray(targets, dtype=float)
        out = np.empty((targets.shape[0], 10))
        ik_targets(targets, out)
        return out.reshape(-1)
