"""Jerk-limited S-curve of the body trajectory generator (paper Sec. IV-A, Fig. 12).

The profile moves a normalised coordinate ``s`` from 0 to 1 in seven segments: constant jerk
for ``T_S``, constant acceleration for ``T_A``, constant (negative) jerk for ``T_S``, cruise at
``v_max``, then the mirror image while braking. ``T_M`` is the time from the middle of the
acceleration to the middle of the deceleration, so the distance is ``S = v_max T_M`` and the
duration ``T = T_M + 2 T_S + T_A``. Position, velocity and acceleration are continuous and the
velocity and acceleration vanish at both ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexapod_env.jit import kernel

DEFAULT_JERK_FRACTION = 0.1
"""Default T_S / T [-]."""
DEFAULT_ACCEL_FRACTION = 0.1
"""Default T_A / T [-]."""
MAX_JERK_FRACTION = 0.25
"""T_S / T can at most be 1/4 (no cruise and no constant-acceleration segment) [-]."""
MAX_ACCEL_FRACTION = 0.5
"""T_A / T must stay below 1/2 because T_S > 0 [-]."""


def check_fractions(jerk_fraction: float, accel_fraction: float) -> tuple[float, float]:
    """Validate the S-curve segment fractions and return them as floats.

    Args:
        jerk_fraction: Constant-jerk time over total duration, ``T_S / T``, in (0, 0.25] [-].
        accel_fraction: Constant-acceleration time over duration, ``T_A / T``, in [0, 0.5) [-].

    Raises:
        ValueError: naming the parameter and its allowed range; also if the acceleration and
            deceleration together exceed the duration (``4 T_S + 2 T_A > T``).
    """
    js, ac = float(jerk_fraction), float(accel_fraction)
    if not math.isfinite(js) or not 0.0 < js <= MAX_JERK_FRACTION:
        raise ValueError(f"jerk_fraction must be within (0, 0.25], got {jerk_fraction!r}")
    if not math.isfinite(ac) or not 0.0 <= ac < MAX_ACCEL_FRACTION:
        raise ValueError(f"accel_fraction must be within [0, 0.5), got {accel_fraction!r}")
    if 4.0 * js + 2.0 * ac > 1.0 + 1e-12:
        raise ValueError(
            "jerk_fraction and accel_fraction must satisfy 4*jerk_fraction + 2*accel_fraction"
            f" <= 1 (acceleration plus deceleration fit the duration), got {js!r}, {ac!r}"
        )
    return js, ac


def scurve_duration(distance: float, v_max: float, t_s: float, t_a: float) -> float:
    """Total S-curve duration ``T = S / v_max + 2 T_S + T_A`` [s] (Fig. 12).

    Args:
        distance: Travelled distance S [m].
        v_max: Cruise speed [m/s].
        t_s: Constant-jerk time T_S [s].
        t_a: Constant-acceleration time T_A [s].
    """
    if not v_max > 0.0:
        raise ValueError(f"v_max must be > 0, got {v_max!r}")
    return distance / v_max + 2.0 * t_s + t_a


@kernel
def _first_half(knots: tuple, t: float) -> tuple[float, float, float]:
    """The S-curve's first half at ``t`` [s] from its :attr:`SCurve._knots`."""
    t1, t2, t3, jerk, a_max, v_max, v1, s1, v2, s2, s3 = knots
    if t < t1:
        return jerk * t**3.0 / 6.0, 0.5 * jerk * t * t, jerk * t
    if t < t2:
        tau = t - t1
        return s1 + v1 * tau + 0.5 * a_max * tau * tau, v1 + a_max * tau, a_max
    if t < t3:
        tau = t - t2
        s = s2 + v2 * tau + 0.5 * a_max * tau * tau - jerk * tau**3.0 / 6.0
        return s, v2 + a_max * tau - 0.5 * jerk * tau * tau, a_max - jerk * tau
    return s3 + v_max * (t - t3), v_max, 0.0


@kernel
def scurve_value(duration: float, knots: tuple, t: float) -> tuple[float, float, float]:
    """:meth:`SCurve.evaluate` from the curve's duration [s] and knots, compiled (also for
    the planner's sampling kernel, :func:`~hexapod_env.planner.sampling.plain_sample`).

    Compiled and plain Python give the same bits: no fused operations, and cubes are written
    ``**3.0``, which compiled is the C library's ``pow`` that CPython's ``**`` calls too.
    """
    half = 0.5 * duration
    if t <= half:
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        return _first_half(knots, t)
    if t >= duration:
        return 1.0, 0.0, 0.0
    s, v, a = _first_half(knots, duration - t)
    return 1.0 - s, v, -a


@dataclass(frozen=True)
class SCurve:
    """Normalised S-curve ``s(t)`` from 0 to 1 over ``duration``.

    Attributes:
        duration: Total time T [s], > 0.
        jerk_fraction: ``T_S / T`` [-], in (0, 0.25].
        accel_fraction: ``T_A / T`` [-], in [0, 0.5); ``4 T_S + 2 T_A <= T``.
    """

    duration: float
    jerk_fraction: float = DEFAULT_JERK_FRACTION
    accel_fraction: float = DEFAULT_ACCEL_FRACTION
    _knots: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not math.isfinite(self.duration) or not self.duration > 0.0:
            raise ValueError(f"duration must be a finite time > 0 s, got {self.duration!r}")
        js, ac = check_fractions(self.jerk_fraction, self.accel_fraction)
        t_s, t_a = js * self.duration, ac * self.duration
        t_m = self.duration - 2.0 * t_s - t_a
        v_max = 1.0 / t_m
        a_max = v_max / (t_s + t_a)
        jerk = a_max / t_s
        v1, s1 = 0.5 * jerk * t_s**2, jerk * t_s**3 / 6.0
        v2, s2 = v1 + a_max * t_a, s1 + v1 * t_a + 0.5 * a_max * t_a**2
        s3 = 0.5 * v_max * (2.0 * t_s + t_a)
        knots = (t_s, t_s + t_a, 2.0 * t_s + t_a, jerk, a_max, v_max, v1, s1, v2, s2, s3)
        object.__setattr__(self, "_knots", knots)

    @property
    def t_s(self) -> float:
        """Constant-jerk time T_S [s]."""
        return self._knots[0]

    @property
    def t_a(self) -> float:
        """Constant-acceleration time T_A [s]."""
        return self._knots[1] - self._knots[0]

    @property
    def t_m(self) -> float:
        """Time from mid-acceleration to mid-deceleration T_M [s]."""
        return self.duration - self._knots[2]

    @property
    def v_max(self) -> float:
        """Peak rate of ``s`` [1/s]; ``v_max * T_M == 1``."""
        return self._knots[5]

    @property
    def a_max(self) -> float:
        """Peak acceleration of ``s`` [1/s^2]."""
        return self._knots[4]

    @property
    def jerk(self) -> float:
        """Jerk of the constant-jerk segments [1/s^3]."""
        return self._knots[3]

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return ``(s, ds/dt, d2s/dt2)`` [-, 1/s, 1/s^2] at time ``t`` [s].

        Times outside ``[0, duration]`` are clamped (rest at the start or the end). The second
        half is the point mirror of the first, so ``s(T) == 1`` exactly.
        """
        return scurve_value(self.duration, self._knots, t)

    def evaluate_array(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`evaluate` over an array of times [s]."""
        flat = np.asarray(t, dtype=float).ravel()
        out = np.array([self.evaluate(float(ti)) for ti in flat]).reshape(flat.size, 3)
        shape = np.shape(t)
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)
