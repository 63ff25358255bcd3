"""Swing-foot timing: lift transition, full swing, lower transition (paper Sec. IV-A-2).

The swing of a leg is split into three segments, each driven by a normalised timing law
``sigma(u)`` that goes from 0 to 1 with zero velocity and acceleration at both ends:

1. lift: the foot rises vertically from the ground to the step height;
2. full swing: at the step height it travels to the landing target (anterior extreme position);
3. lower: it descends vertically onto the target.

So the foot leaves and reaches the ground at rest, and its path is twice differentiable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexapod_env.jit import kernel

TWO_PI = 2.0 * math.pi


@kernel
def quintic(u: float) -> tuple[float, float, float]:
    """Quintic ``10u^3 - 15u^4 + 6u^5`` and its first two derivatives by ``u`` [-]."""
    u2, w = u * u, 1.0 - u
    return (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * (w * w),
        60.0 * u * (1.0 - 3.0 * u + 2.0 * u2),
    )


@kernel
def cycloid(u: float) -> tuple[float, float, float]:
    """Cycloid ``u - sin(2 pi u) / (2 pi)`` and its first two derivatives by ``u`` [-]."""
    phi = TWO_PI * u
    return u - math.sin(phi) / TWO_PI, 1.0 - math.cos(phi), TWO_PI * math.sin(phi)


TIMING_LAWS = {"polynomial": quintic, "cycloid": cycloid}
"""Timing law per :attr:`PlannerConfig.swing_profile` name."""
PROFILE_IDS = {name: i for i, name in enumerate(TIMING_LAWS)}
"""The number by which :func:`swing_value` selects a timing law, per name."""


@dataclass(frozen=True)
class SwingTiming:
    """Timing of the three swing segments, shared by all legs swinging in one phase.

    Attributes:
        duration: Whole swing duration [s] (> 0), starting at the phase start.
        transition_fraction: Lift and lower duration, each, over ``duration`` [-], in (0, 0.5).
        profile: Timing-law name, a key of :data:`TIMING_LAWS`.
    """

    duration: float
    transition_fraction: float
    profile: str = "polynomial"

    def __post_init__(self):
        if self.profile not in TIMING_LAWS:
            raise ValueError(f"profile must be one of {tuple(TIMING_LAWS)}, got {self.profile!r}")
        if not 0.0 < self.transition_fraction < 0.5:
            raise ValueError(
                f"transition_fraction must be within (0, 0.5), got {self.transition_fraction!r}"
            )
        if not self.duration > 0.0:
            raise ValueError(f"duration must be > 0 s, got {self.duration!r}")

    def evaluate(self, tau: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Lift and progress of the swing at time ``tau`` [s] after its start.

        Returns:
            ``(lift, progress)``, each ``(value, rate, acceleration)`` [-, 1/s, 1/s^2]: ``lift``
            scales the step height (0 on the ground, 1 at the top), ``progress`` the horizontal
            way from lift-off to landing target (0 to 1).
        """
        return swing_value(self.duration, self.transition_fraction, PROFILE_IDS[self.profile], tau)


@kernel
def _law(profile: int, u: float) -> tuple[float, float, float]:
    """The timing law numbered ``profile`` (:data:`PROFILE_IDS`) at ``u``."""
    return quintic(u) if profile == 0 else cycloid(u)


@kernel
def swing_value(duration: float, transition_fraction: float, profile: int, tau: float):
    """:meth:`SwingTiming.evaluate` from its duration [s], transition fraction [-] and law
    number, compiled (also for the planner's sampling kernel,
    :func:`~hexapod_env.planner.sampling.plain_sample`); the same bits as plain Python."""
    t_tr = transition_fraction * duration
    t_fs = duration - 2.0 * t_tr
    rest = (0.0, 0.0, 0.0)
    if tau <= 0.0:
        return rest, rest
    if tau < t_tr:
        return _scaled(_law(profile, tau / t_tr), t_tr), rest
    if tau < t_tr + t_fs:
        return (1.0, 0.0, 0.0), _scaled(_law(profile, (tau - t_tr) / t_fs), t_fs)
    if tau < duration:
        v, d, dd = _scaled(_law(profile, (tau - t_tr - t_fs) / t_tr), t_tr)
        return (1.0 - v, -d, -dd), (1.0, 0.0, 0.0)
    return rest, (1.0, 0.0, 0.0)


@kernel
def _scaled(values: tuple[float, float, float], span: float) -> tuple[float, float, float]:
    """Convert derivatives by normalised time into derivatives by time over ``span`` [s]."""
    v, d, dd = values
    return v, d / span, dd / (span * span)
