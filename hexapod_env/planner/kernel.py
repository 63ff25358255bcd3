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

from hexapod_env.jit import Arena, kernel, matrix, vector
from hexapod_env.planner import posture
from hexapod_env.planner.blend import RateBlend
from hexapod_env.planner.config import CONTINUOUS
from hexapod_env.planner.kinematics import ik_targets
from hexapod_env.planner.offsets import BodyOffset, modulation
from hexapod_env.planner.phases import Phase, attitude_matrix
from hexapod_env.planner.sampling import (
    affine_joints,
    modulated_sample,
    phase_grid,
    phase_targets,
    phase_timing,
    phase_world,
    plain_sample,
)
from hexapod_env.planner.scurve import SCurve
from hexapod_env.planner.swing import PROFILE_IDS, SwingTiming

_TRUNK_RADIUS = posture.TRUNK_RADIUS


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
        affine = None if self.rotating else self._affine_terms(legs)
        # The affine terms as arrays for the compiled evaluation: (A, K, B, H) per leg, swing flag.
        self._affine_arrays = None if affine is None else self._stack_affine(affine)
        up = np.array([(m[2], m[5], m[8]) for m in legs])  # Z_i = C_i e_z
        self.world_basis = self._world_basis()
        # Three more rows for the rise (r, r', r'') along the normal.
        extra = np.zeros((3, 17, 3))
        extra[0, 0] = extra[1, 1] = extra[2, 2] = self.normal
        raised_basis = np.vstack([self.world_basis, extra.reshape(3, 51)])
        n = len(self.feet)
        coef, swing = self._affine_arrays or (np.zeros((n, 4, 3)), np.zeros(n, dtype=np.bool_))
        shape = (float(self.split), float(self.split_height), float(self.rotating), 0.0)
        floats = (
            self._timing_params(),
            np.array((*shape, *self.body0, *self.body_delta)),
            *self.feet_arrays,
            coef,
            up,
            self.world_basis,
            raised_basis,
            terrain_rotation,
        )
        shapes = {name: a.shape for name, a in zip(PHASE_ROWS, floats, strict=True)}
        self._arena = arena = Arena(shapes, PHASE_ROWS)
        for name, value in zip(PHASE_ROWS, floats, strict=True):
            arena[name][:] = value
        self.packed = (arena.buffer, arena.layout, swing)
        """The phase as one arena (buffer, table of :data:`PHASE_ROWS`) and the swing flags,
        for a caller that passes it to a kernel (:func:`phase_views` unpacks it)."""
        self._bind_views()

    def _bind_views(self) -> None:
        """Point the phase's arrays (:attr:`arrays`, :attr:`params`, :attr:`world_basis`,
        :attr:`feet_arrays`, the affine terms and :attr:`sample_args`) at views of
        :attr:`packed`: once built, and again in a copy (the sampling kernels and the fast
        step then read the same memory)."""
        views, swing = self._arena, self.packed[2]
        ordered = [views[name] for name in PHASE_ROWS]
        self.arrays = (*ordered[:6], swing, *ordered[6:])
        """The phase as the arrays of :mod:`hexapod_env.planner.sampling`'s kernels (views
        of :attr:`packed`)."""
        self.params, self.world_basis = views["params"], views["world_basis"]
        self.feet_arrays = (views["feet_start"], views["feet_delta"], views["lift"])
        if self._affine_arrays is not None:
            self._affine_arrays = (views["coef"], swing)
        self.sample_args = self._sample_args() if self.plain else None
        """The fixed arguments of :func:`~hexapod_env.planner.sampling.plain_sample` for
        this phase (None unless plain)."""

    def __getstate__(self) -> dict:
        # The views of the packed buffer are made again in the copy (_bind_views; the
        # arena makes its own, and shares its buffer with the copy's packed).
        state = self.__dict__.copy()
        for name in ("arrays", "params", "world_basis", "feet_arrays", "sample_args"):
            del state[name]
        if state["_affine_arrays"] is not None:
            state["_affine_arrays"] = ()  # rebound to the copy's views
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()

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
        real-time ones (:func:`hexapod_env.planner.offsets.scale`); compiled
        (:func:`~hexapod_env.planner.sampling.phase_timing`).
        """
        return phase_timing(self.params, tau, modulation(None, rate))

    def targets(self, timing, offset: BodyOffset | None = None) -> np.ndarray:
        """Leg-frame foot position, velocity and acceleration (6, 9) of every leg
        (:func:`~hexapod_env.planner.sampling.phase_targets`).

        Args:
            timing: ``(s_x, s_h, lift, progress)`` from :meth:`timing`.
            offset: Trunk offset, or None.
        """
        out = np.empty((len(self.feet), 9))
        phase_targets(self.arrays, timing, modulation(offset), out)
        return out

    def world(self, timing, offset: BodyOffset | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World-frame vectors (17, 3) (see :meth:`_world_basis`) and trunk rotation (3, 3)
        (:func:`~hexapod_env.planner.sampling.phase_world`).

        Args:
            timing: ``(s_x, s_h, lift, progress)`` from :meth:`timing`.
            offset: Trunk offset, or None.
        """
        vectors, rotation = np.empty((17, 3)), np.empty((3, 3))
        if phase_world(self.arrays, timing, modulation(offset), vectors, rotation):
            return vectors, rotation
        return vectors, self.fixed_world_rotation

    def modulated_sample(self, tau: float, values: np.ndarray):
        """The sample at local time ``tau`` [s] under the modulation ``values``
        (:func:`~hexapod_env.planner.offsets.modulation`), in one compiled call
        (:func:`~hexapod_env.planner.sampling.modulated_sample`).

        Returns:
            Leg targets (6, 9), their IK values (6, 10: q, q̇, q̈, reach per leg), joint rows
            (3, 18), world vectors (17, 3) and the trunk rotation (3, 3).
        """
        n = len(self.feet)
        targets, ik = np.empty((n, 9)), np.empty((n, 10))
        joints, vectors, rotation = np.empty((3, 3 * n)), np.empty((17, 3)), np.empty((3, 3))
        if not modulated_sample(self.arrays, tau, values, targets, ik, joints, vectors, rotation):
            rotation = self.fixed_world_rotation
        return targets, ik, joints, vectors, rotation

    def grid(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Leg targets (n, 6, 9) and their IK values (n, 6, 10: q, q̇, q̈, reach per leg) at
        the local times ``taus`` (n,) [s], without offset, in one compiled call
        (:func:`~hexapod_env.planner.sampling.phase_grid`)."""
        taus = np.ascontiguousarray(taus, dtype=float)
        n, legs = taus.shape[0], len(self.feet)
        targets, values = np.empty((n, legs, 9)), np.empty((n, legs, 10))
        phase_grid(self.arrays, taus, modulation(), targets, values)
        return targets, values

    @property
    def plain(self) -> bool:
        """Whether :meth:`plain_joints` serves this phase without an offset (affine targets,
        no separate height law)."""
        return self._affine_arrays is not None and not self.split_height

    def _timing_params(self) -> np.ndarray:
        """The phase's timing laws as one vector (18,) (``params`` of
        :func:`~hexapod_env.planner.sampling.plain_sample`): law number (0: S-curve, 1: rate
        blend with the S-curve for ``s_h``), duration [s], the S-curve's 11 knots, the blend's
        end rates, swing duration [s], transition fraction, swing law number."""
        law, swing, knots = self.x_law, self.swing, self.scurve._knots
        if isinstance(law, SCurve):
            laws = (0.0, law.duration, *knots, 1.0, 1.0)
        else:
            laws = (1.0, law.duration, *knots, law.rate_start, law.rate_end)
        profile = float(PROFILE_IDS[swing.profile])
        return np.array((*laws, swing.duration, swing.transition_fraction, profile))

    def _sample_args(self) -> tuple:
        """The arguments of :func:`~hexapod_env.planner.sampling.plain_sample` that stay
        fixed for this phase: its timing parameters as one vector, the affine terms and the
        world basis."""
        return (self.params, *self._affine_arrays, self.world_basis)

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


PHASE_ROWS = ("params", "shape", "feet_start", "feet_delta", "lift", "coef", "up")
PHASE_ROWS += ("world_basis", "raised_basis", "rotation")
"""The float arrays of :attr:`PhaseKernel.packed`, in the order of its table."""


@kernel
def phase_views(buffer, layout, swing):
    """:attr:`PhaseKernel.arrays` from :attr:`PhaseKernel.packed` (views of ``buffer``)."""
    coef = matrix(buffer, layout, 5)
    return (
        vector(buffer, layout, 0),
        vector(buffer, layout, 1),
        matrix(buffer, layout, 2),
        matrix(buffer, layout, 3),
        vector(buffer, layout, 4),
        coef.reshape((coef.shape[0], 4, 3)),
        swing,
        matrix(buffer, layout, 6),
        matrix(buffer, layout, 7),
        matrix(buffer, layout, 8),
        matrix(buffer, layout, 9),
    )


def plain_phase(planner, t: float) -> tuple | None:
    """The compiled sampling arrays of the ``planner``'s phase holding planner time ``t`` [s],
    for a caller that samples it itself (the walker's fast step, :mod:`hexapod_env.walker.fast`):
    ``(:attr:`PhaseKernel.packed`, phase start [s], next phase's start [s], swing
    duration [s])``, the times as :meth:`~hexapod_env.planner.Planner.sample` and
    :meth:`~hexapod_env.planner.Planner.stance_mask` compare them; None where the phase is not
    plain (:attr:`PhaseKernel.plain`) or the plan has ended.

    Args:
        planner: The :class:`~hexapod_env.planner.Planner` (the phase is built if new).
        t: Planner time [s].
    """
    found = planner._phase_at(t)
    if found is None or not found[0].plain:
        return None
    kernel, start, end = found
    return kernel.packed, start, end, kernel.swing_duration


def phase_arrays(planner, t: float) -> tuple | None:
    """The ``planner``'s phase holding planner time ``t`` [s] as its packed arrays, for a
    caller that samples it itself under a modulation
    (:func:`~hexapod_env.planner.sampling.modulated_sample`, the arrays through
    :func:`phase_views`): the tuple of :func:`plain_phase` for any phase, plain or not; None
    once a finite plan has ended.

    Args:
        planner: The :class:`~hexapod_env.planner.Planner` (the phase is built if new).
        t: Planner time [s].
    """
    found = planner._phase_at(t)
    if found is None:
        return None
    kernel, start, end = found
    return kernel.packed, start, end, kernel.swing_duration
