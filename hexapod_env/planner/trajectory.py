"""Motion planner: trunk S-curve, support and swing feet, joint targets (paper Sec. IV-A).

Support feet stay where they are in the terrain (no slip). With the trunk transform
``T_B(t)`` from the terrain frame, a foot fixed at ``p_G`` satisfies ``p_G = T_B0 p_B0`` (eq. 38)
and ``p_G = T_Bi p_Bi`` (eq. 39), so its position in the trunk frame along the trajectory is
``p_Bi = T_Bi^-1 T_B0 p_B0 = T_Bi^-1 p_G`` (eq. 40). The same transform, differentiated, gives
trunk-frame foot velocities and accelerations for support and swing feet alike, and the
analytic leg kinematics turn them into joint targets.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexapod_env import robot
from hexapod_env.planner import kinematics
from hexapod_env.planner.config import PlannerConfig
from hexapod_env.planner.kernel import PhaseKernel
from hexapod_env.planner.phases import Phase, PhaseSequence
from hexapod_env.planner.scurve import SCurve
from hexapod_env.planner.swing import SwingTiming

VALIDATION_SAMPLES = 50
"""Evenly spaced samples per phase checked by :meth:`Planner.validate` [-]."""

_BELOW_ONE = math.nextafter(1.0, 0.0)
_ALL_STANCE = np.ones(robot.N_LEGS, dtype=bool)
_ALL_STANCE.flags.writeable = False


class PlanSample(NamedTuple):
    """Planner output at one instant; vectors are in the world frame.

    Attributes:
        time: Sample time [s].
        phase_index: Phase number k [-] (``n_phases`` once a finite plan has ended).
        phase_fraction: Elapsed fraction of the phase [-], in [0, 1).
        stance: (6,) bool, True for legs on the ground; a swinging leg is False from lift-off
            to touch-down (transitions included) and True again once it has landed.
        q: Joint position targets (18,) [rad], :data:`hexapod_env.robot.JOINT_NAMES` order.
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


class Planner:
    """Plans a straight walk up the terrain, one phase after the other.

    Args:
        config: Planner parameters.
        n_phases: Number of phases to plan, or None for an unbounded plan generated lazily.

    Raises:
        ValueError: if ``n_phases`` is not a positive integer, or (from :meth:`validate`) if
            any joint target of the plan is unreachable or outside the joint limits.
    """

    def __init__(self, config: PlannerConfig | None = None, n_phases: int | None = None):
        self.config = config if config is not None else PlannerConfig()
        if n_phases is not None and (
            isinstance(n_phases, bool) or not isinstance(n_phases, int) or n_phases < 1
        ):
            raise ValueError(f"n_phases must be a positive integer or None, got {n_phases!r}")
        self.n_phases = n_phases
        cfg = self.config
        self._phases = PhaseSequence(cfg)
        self.gait = self._phases.gait
        self.phase_duration = cfg.phase_duration
        self.swing_duration = cfg.swing_fraction * self.phase_duration
        self._scurve = SCurve(self.phase_duration, cfg.jerk_fraction, cfg.accel_fraction)
        self._swing = SwingTiming(self.swing_duration, cfg.transition_fraction, cfg.swing_profile)
        self.terrain_rotation = robot.terrain_rotation(cfg.slope_deg)
        self._end_sample: PlanSample | None = None
        self._kernels: list[PhaseKernel] = []
        self.validate()

    @property
    def period_phases(self) -> int:
        """Phases per gait period [-]."""
        return self.gait.n_phases

    @property
    def duration(self) -> float:
        """Total planned time [s]; ``math.inf`` for an unbounded plan."""
        return math.inf if self.n_phases is None else self.n_phases * self.phase_duration

    def phase_start_time(self, k: int) -> float:
        """Start time of phase ``k`` [s]."""
        return k * self.phase_duration

    def phase(self, k: int) -> Phase:
        """Planned phase ``k`` (terrain-frame footholds and trunk poses)."""
        return self._phases[k]

    def swing_legs(self, k: int) -> tuple[str, ...]:
        """Names of the legs that swing in phase ``k``."""
        return self.gait.swing_legs(k)

    def sample(self, t: float) -> PlanSample:
        """Planned state at time ``t`` [s] (>= 0).

        Each call returns fresh arrays, except the shared read-only ones: ``stance``,
        ``body_rotation`` in phases of constant attitude, and every array of the held last pose
        after the end of a finite plan. The first call in a new phase also builds that phase
        (about 0.1 ms once).

        Raises:
            ValueError: if ``t`` is negative or not finite.
        """
        if not t >= 0.0 or t == math.inf:
            raise ValueError(f"t must be a finite time >= 0 s, got {t!r}")
        k = self._phase_index(t)
        if self.n_phases is not None and k >= self.n_phases:
            return self._final_sample(t)
        tau = t - self.phase_start_time(k)
        return self._evaluate(self._phases[k], tau, t)

    def _phase_index(self, t: float) -> int:
        """Phase k holding ``t`` [s]: ``phase_start_time(k) <= t < phase_start_time(k + 1)``."""
        k = int(t // self.phase_duration)
        if self.phase_start_time(k + 1) <= t:
            return k + 1
        if k > 0 and self.phase_start_time(k) > t:
            return k - 1
        return k

    def _final_sample(self, t: float) -> PlanSample:
        if self._end_sample is None:
            last = self._evaluate(self._phases[self.n_phases - 1], self.phase_duration, 0.0)
            for value in last:
                if isinstance(value, np.ndarray):
                    value.flags.writeable = False  # shared by every later call
            self._end_sample = last._replace(phase_index=self.n_phases, phase_fraction=0.0)
        return self._end_sample._replace(time=float(t))

    def _kernel(self, k: int) -> PhaseKernel:
        """Float kernel of phase ``k``, built on first use and kept."""
        kernels = self._kernels
        while len(kernels) <= k:
            kernels.append(PhaseKernel(self._phases[len(kernels)], self.terrain_rotation))
        return kernels[k]

    def _evaluate(self, phase: Phase, tau: float, t: float) -> PlanSample:
        kernel = self._kernel(phase.index)
        scurve, (lift, progress) = self._scurve.evaluate(tau), self._swing.evaluate(tau)
        values = np.array(kernel.joints(kernel.targets(scurve, lift, progress)))
        # (leg, q/qd/qdd + reach) -> (q/qd/qdd, leg, joint), contiguous.
        joints = values.reshape(6, 10)[:, :9].reshape(6, 3, 3).transpose(1, 0, 2).copy()
        vectors, rotation = kernel.world(scurve, lift, progress)
        return PlanSample(
            float(t),
            phase.index,
            min(tau / self.phase_duration, _BELOW_ONE),
            kernel.swing_stance if tau < self.swing_duration else _ALL_STANCE,
            joints[0].reshape(-1),
            joints[1].reshape(-1),
            joints[2].reshape(-1),
            vectors[0],
            rotation,
            vectors[1],
            vectors[2],
            vectors[3],
            vectors[4],
            vectors[5:11],
            vectors[11:17],
        )

    def validate(self) -> None:
        """Check IK reachability and joint limits of the whole plan.

        Every phase is sampled at :data:`VALIDATION_SAMPLES` evenly spaced times plus the swing
        segment boundaries. From the second period on, the plan repeats itself relative to the
        trunk, so an unbounded (or long) plan is fully covered by its first two periods.

        Raises:
            ValueError: naming the leg, the time and the offending target.
        """
        n_check = 2 * self.period_phases
        if self.n_phases is not None:
            n_check = min(n_check, self.n_phases)
        frac = self.config.transition_fraction
        knots = self.swing_duration * np.array([frac, 1.0 - frac, 1.0])
        taus = np.union1d(np.linspace(0.0, self.phase_duration, VALIDATION_SAMPLES), knots)
        for k in range(n_check):
            self._validate_phase(self._phases[k], taus)

    def _validate_phase(self, phase: Phase, taus: np.ndarray) -> None:
        kernel = self._kernel(phase.index)
        targets = []
        for tau in taus.tolist():
            scurve, (lift, progress) = self._scurve.evaluate(tau), self._swing.evaluate(tau)
            targets.append(kernel.targets(scurve, lift, progress))
        targets = np.array(targets)[..., :3].transpose(1, 0, 2)
        zeros = np.zeros(targets.shape[1:])
        failures = []
        for leg, leg_targets in zip(robot.LEG_NAMES, targets, strict=True):
            q, _, _, reach = kinematics.ik_points(leg_targets, zeros, zeros)
            bad = kinematics.first_bad_target(leg, leg_targets, q, reach)
            if bad is not None:
                failures.append((bad[0], leg, bad[1]))
        if failures:
            idx, leg, why = min(failures)
            t = phase.start_time + taus[idx]
            where = np.round(targets[robot.leg_index(leg), idx], 4).tolist()
            raise ValueError(
                f"planner target unreachable: leg {leg} at t = {t:.3f} s (phase {phase.index},"
                f" gait {self.gait.name}): foot target {where} m in the leg frame {why}"
            )
