"""Motion planner: trunk S-curve, support and swing feet, joint targets (paper Sec. IV-A).

Support feet stay where they are in the terrain (no slip). With the trunk transform
``T_B(t)`` from the terrain frame, a foot fixed at ``p_G`` satisfies ``p_G = T_B0 p_B0`` (eq. 38)
and ``p_G = T_Bi p_Bi`` (eq. 39), so its position in the trunk frame along the trajectory is
``p_Bi = T_Bi^-1 T_B0 p_B0 = T_Bi^-1 p_G`` (eq. 40). The same transform, differentiated, gives
trunk-frame foot velocities and accelerations for support and swing feet alike, and the
analytic leg kinematics turn them into joint targets.

The plan is generated phase by phase, on first use, with the configuration current at the time
(:meth:`Planner.set_config`), so an environment may pick the gait parameters once per phase.
At sampling time a :class:`~hexapod_env.planner.offsets.BodyOffset` may shift the trunk and a
time scaling may speed the plan up or slow it down (:meth:`Planner.sample`).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import NamedTuple

import numpy as np

from hexapod_env.model import robot
from hexapod_env.planner.config import PlannerConfig
from hexapod_env.planner.offsets import (
    BodyOffset,
    as_offset,
    as_rate,
    from_modulation,
    modulation,
)
from hexapod_env.planner.schedule import PhaseSchedule
from hexapod_env.planner.validation import (
    VALIDATION_SAMPLES,
    check_sample,
    sample_within_limits,
)

__all__ = ["VALIDATION_SAMPLES", "BodyOffset", "PlanSample", "Planner"]

_BELOW_ONE = math.nextafter(1.0, 0.0)
_ALL_STANCE = np.ones(robot.N_LEGS, dtype=bool)
_ALL_STANCE.flags.writeable = False
_JOINT_ROWS = np.array(
    [[10 * leg + 3 * row + j for leg in range(robot.N_LEGS) for j in range(3)] for row in range(3)]
)
"""(q/qd/qdd, 18) positions of the joint values in the flat per-leg IK output (10 per leg)."""


class PlanSample(NamedTuple):
    """Planner output at one instant; vectors are in the world frame.

    Attributes:
        time: Sample time [s] (planner time).
        phase_index: Phase number k [-] (``n_phases`` once a finite plan has ended).
        phase_fraction: Elapsed fraction of the phase [-], in [0, 1).
        stance: (6,) bool, True for legs on the ground; a swinging leg is False from lift-off
            to touch-down (transitions included) and True again once it has landed.
        q: Joint position targets (18,) [rad], :data:`hexapod_env.model.robot.JOINT_NAMES` order.
        qd: Joint velocity targets (18,) [rad/s].
        qdd: Joint acceleration targets (18,) [rad/s^2].
        body_position: Trunk-centre position (3,) [m].
        body_rotation: Trunk-to-world rotation (3, 3).
        body_velocity: Trunk linear velocity (3,) [m/s].
        body_acceleration: Trunk linear acceleration (3,) [m/s^2].
        body_angular_velocity: Trunk angular velocity (3,) [rad/s].
        body_angular_acceleration: Trunk angular acceleration (3,) [rad/s^2].
        foot_positions: Foot-sphere centres (6, 3) [m].
        foot_velocities: Foot-sphere centre velocities (6, 3) [m/s].
    """

    time: float
    phase_index: int
    phase_fraction: float
    stance: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    body_position: np.ndarray
    body_rotation: np.ndarray
    body_velocity: np.ndarray
    body_acceleration: np.ndarray
    body_angular_velocity: np.ndarray
    body_angular_acceleration: np.ndarray
    foot_positions: np.ndarray
    foot_velocities: np.ndarray


class Planner(PhaseSchedule):
    """Plans a straight walk up the terrain, one phase after the other.

    The phase queries, :meth:`set_config` and :meth:`ensure_phase` come from
    :class:`~hexapod_env.planner.schedule.PhaseSchedule`; this class adds :meth:`sample`.

    Args:
        config: Planner parameters of the first phases (and of all of them unless
            :meth:`set_config` changes them).
        n_phases: Number of phases to plan, or None for an unbounded plan generated lazily.

    Raises:
        ValueError: if ``n_phases`` is not a positive integer, or if any joint target of the
            first two periods is unreachable or outside the joint limits.
    """

    def __init__(self, config: PlannerConfig | None = None, n_phases: int | None = None):
        super().__init__(config, n_phases)
        self._end_sample: PlanSample | None = None

    def sample(
        self,
        t: float,
        offset: BodyOffset | None = None,
        rate: tuple[float, float] | None = None,
    ) -> PlanSample:
        """Planned state at planner time ``t`` [s] (>= 0).

        Each call returns fresh arrays, except the shared read-only ones: ``stance``,
        ``body_rotation`` in phases of constant attitude, and every array of the held last pose
        after the end of a finite plan (without offset or rate). The first call in a new phase
        also builds and checks that phase (about 0.1 ms, up to a few ms if it must be checked).

        Args:
            t: Planner time [s].
            offset: Trunk offset added to the planned pose: the trunk pose and its rates, the
                support-leg joints (eqs. 38-40 with the feet fixed in the world) and the
                swing-leg joints (world foot paths unchanged) all include it. Its derivatives
                are by real time.
            rate: ``(sigma, sigma')`` [-, 1/s]: derivative of planner time by real time and its
                derivative. Returned rates become ``sigma x'`` and accelerations
                ``sigma^2 x'' + sigma' x'`` (trunk, joints, feet).

        Raises:
            ValueError: if ``t`` is negative or not finite, ``offset`` or ``rate`` malformed, a
                new phase unreachable (see :meth:`ensure_phase`), or a target with the offset
                out of reach or off a joint limit (naming the leg).
        """
        if not t >= 0.0 or t == math.inf:
            raise ValueError(f"t must be a finite time >= 0 s, got {t!r}")
        if offset is not None:
            offset = as_offset(offset)
        if rate is not None:
            rate = as_rate(rate)
        k = self._phase_index(t)
        if self.n_phases is not None and k >= self.n_phases:
            return self._final_sample(t, offset, rate)
        if k >= self._used:
            self.ensure_phase(k)
        return self._evaluate(k, t - self._phases.starts[k], t, offset, rate)

    def in_reach(self, t: float, values: np.ndarray) -> bool:
        """Whether :meth:`sample` at ``t`` with the offset and time scaling of a modulation
        succeeds, in one compiled sample without the sample's arrays (an env's test of a
        trunk target before it sets it).

        Args:
            t: Planner time [s].
            values: The modulation (11,) (:func:`~hexapod_env.planner.offsets.modulation`).

        Returns:
            True where ``t`` is a finite time >= 0, the offset and rate pass
            :meth:`sample`'s checks, the phase is reachable (built and checked if new) and
            every target lies in reach and within the joint limits; else False.
        """
        if not (t >= 0.0 and t != math.inf):
            return False
        try:  # sample's own checks of the offset and the rate
            offset, rate = from_modulation(values)
            as_offset(offset)
        except ValueError:
            return False
        k = self._phase_index(t)
        if self.n_phases is not None and k >= self.n_phases:  # the held last pose
            try:
                self._final_sample(t, offset, rate)
            except ValueError:
                return False
            return True
        try:
            if k >= self._used:
                self.ensure_phase(k)
        except ValueError:  # the new phase is out of reach
            return False
        ik = self._kernel(k).modulated_sample(t - self._phases.starts[k], values)[1]
        return sample_within_limits(ik.reshape(-1))

    def stance_mask(self, t: float) -> np.ndarray:
        """The ``stance`` of :meth:`sample` at planner time ``t`` [s], without the rest.

        The returned read-only mask is the very object :meth:`sample` would return, so two
        instants of the same support phase give the identical object (``is`` compares them).
        Like :meth:`sample`, the first query in a new phase builds that phase. Queries within
        the phase of the last one (once per physics step) compare ``t`` with its span only.
        """
        span = self._span
        if span is not None and span[0] <= t < span[1]:  # the bounds of _phase_index
            return span[3] if t - span[0] < span[2] else _ALL_STANCE
        k = self._built_phase(t)
        if k is None:
            return _ALL_STANCE
        kernel = self._kernel(k)
        start = self._phases.starts[k]
        span = (start, self._phases.start_time(k + 1), kernel.swing_duration, kernel.swing_stance)
        self._span = span
        return span[3] if t - start < span[2] else _ALL_STANCE

    def keeps_stance(self, t: float, mask: np.ndarray) -> bool:
        """Whether :meth:`stance_mask` at planner time ``t`` [s] would return ``mask`` itself,
        told from the phase of the last query alone, without building any phase (False
        where ``t`` lies outside that phase: :meth:`stance_mask` must be asked there)."""
        span = self._span
        if span is None or not span[0] <= t < span[1]:
            return False
        return (span[3] if t - span[0] < span[2] else _ALL_STANCE) is mask

    def stance_window(self, mask: np.ndarray) -> tuple[float, float, float, bool, bool] | None:
        """Where :meth:`keeps_stance` holds for ``mask``, for a caller that compares times
        itself: ``(start, end, swing, early, late)`` of the phase of the last query, so that
        :meth:`keeps_stance` at ``t`` is ``start <= t < end`` and ``early`` where
        ``t - start < swing``, else ``late`` (the same comparisons, in the same arithmetic);
        None before any query. Times in [s] of planner time."""
        span = self._span
        if span is None:
            return None
        start, end, swing, swing_stance = span
        return start, end, swing, swing_stance is mask, _ALL_STANCE is mask

    def _phase_at(self, t: float) -> tuple | None:
        """``(kernel, phase start [s], next phase's start [s])`` of the phase holding planner
        time ``t`` [s], built if new, the times as :meth:`sample` and :meth:`stance_mask`
        compare them; None once a finite plan has ended. (A caller that samples the phase
        itself reads it through :func:`hexapod_env.planner.kernel.plain_phase` and
        :func:`hexapod_env.planner.kernel.phase_arrays`.)"""
        k = self._built_phase(t)
        if k is None:
            return None
        phases = self._phases
        return self._kernel(k), phases.starts[k], phases.start_time(k + 1)

    def _built_phase(self, t: float) -> int | None:
        """The phase holding planner time ``t`` [s], built if new; None after a finite plan.

        Raises:
            ValueError: if ``t`` is negative or not finite, or a new phase is unreachable.
        """
        if not t >= 0.0 or t == math.inf:
            raise ValueError(f"t must be a finite time >= 0 s, got {t!r}")
        k = self._phase_index(t)
        if self.n_phases is not None and k >= self.n_phases:
            return None
        if k >= self._used:
            self.ensure_phase(k)
        return k

    def _phase_index(self, t: float) -> int:
        """Phase k holding ``t`` [s]: ``phase_start_time(k) <= t < phase_start_time(k + 1)``."""
        phases = self._phases
        starts = phases.starts
        k = bisect_right(starts, t) - 1
        n = len(starts)
        if k + 1 < n or (k >= 0 and t < phases.start_time(n)):
            return k
        return phases.index_at(t)

    def _final_sample(self, t: float, offset, rate) -> PlanSample:
        last = self.n_phases - 1
        if offset is not None or rate is not None:
            self.ensure_phase(last)
            held = self._evaluate(last, self._phases[last].duration, t, offset, rate)
            return held._replace(phase_index=self.n_phases, phase_fraction=0.0)
        if self._end_sample is None:
            self.ensure_phase(last)
            held = self._evaluate(last, self._phases[last].duration, 0.0)
            for value in held:
                if isinstance(value, np.ndarray):
                    value.flags.writeable = False  # shared by every later call
            self._end_sample = held._replace(phase_index=self.n_phases, phase_fraction=0.0)
        return self._end_sample._replace(time=float(t))

    def _evaluate(self, k: int, tau: float, t: float, offset=None, rate=None) -> PlanSample:
        kernel = self._kernel(k)
        if offset is None and rate is None and kernel.plain:  # the common case: one call
            joints, vectors = kernel.plain_sample(tau)
            rotation = kernel.fixed_world_rotation
            return self._sample(t, k, tau, kernel, joints, vectors, rotation)
        # Everything else (an offset, a time scaling, a tilting phase or a separate height
        # law): the one compiled sample of hexapod_env.planner.sampling.
        targets, values, joints, vectors, rotation = kernel.modulated_sample(
            tau, modulation(offset, rate)
        )
        if offset is not None:
            check_sample(values.reshape(-1), targets, t, k)
        return self._sample(t, k, tau, kernel, joints, vectors, rotation)

    @staticmethod
    def _sample(t, k, tau, kernel, joints, vectors, rotation) -> PlanSample:
        """The sample of phase ``k`` at local time ``tau`` [s] from its joint rows (3, 18),
        world vectors (17, 3) and trunk rotation."""
        return PlanSample(
            float(t),
            k,
            min(tau / kernel.duration, _BELOW_ONE),
            kernel.swing_stance if tau < kernel.swing_duration else _ALL_STANCE,
            joints[0],
            joints[1],
            joints[2],
            vectors[0],
            rotation,
            vectors[1],
            vectors[2],
            vectors[3],
            vectors[4],
            vectors[5:11],
            vectors[11:17],
        )
