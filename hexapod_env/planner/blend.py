"""Trunk timing law of continuous body motion: a quintic blend between two rates.

In the ``"continuous"`` body motion the normalised progress ``s`` of a phase of duration ``T``
goes from 0 to 1 with prescribed rates at both ends and zero acceleration at both ends. With
``u = tau / T`` and the end rates written as multiples ``r0``, ``r1`` of the mean rate ``1/T``::

    s(u) = u + (r0 - 1) g(u) - (r1 - 1) g(1 - u),   g(u) = u (1 - u)^3 (1 + 3 u)

where ``g(0) = g(1) = 0``, ``g'(0) = 1`` and ``g'(1) = g''(0) = g''(1) = 0``. So ``s(1) = 1``
whatever the rates, and every phase averages exactly ``1/T`` (the commanded speed):

- ``r0 = r1 = 1``: constant speed, ``s = u`` (steady walking);
- ``r0 = 0, r1 = 1``: the start from rest of phase 0, ``s = 6u^3 - 8u^4 + 3u^5`` (peak rate
  ``1.512 / T`` at ``u = 0.6``);
- ``r0 = v_prev / v``: a speed change between phases with continuous velocity;
- ``r1 = 0``: the stop at the end of a finite plan.

``s`` is monotonic for end rates within [0, 2.9]; a larger rate ratio overshoots and moves back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexapod_env.jit import kernel


@kernel
def _g(u: float) -> tuple[float, float, float]:
    """Blend basis ``g(u) = u (1 - u)^3 (1 + 3u)`` and its first two derivatives by ``u``."""
    v = 1.0 - u
    v2 = v * v
    return (
        u * v2 * v * (1.0 + 3.0 * u),
        v2 * (1.0 + 2.0 * u - 15.0 * u * u),
        -12.0 * u * v * (3.0 - 5.0 * u),
    )


@dataclass(frozen=True)
class RateBlend:
    """Normalised progress ``s(t)`` from 0 to 1 over ``duration`` with given end rates.

    Attributes:
        duration: Phase duration T [s], > 0.
        rate_start: Rate at the start over the mean rate, ``s'(0) T`` [-], finite and >= 0.
        rate_end: Rate at the end over the mean rate, ``s'(T) T`` [-], finite and >= 0.
    """

    duration: float
    rate_start: float = 1.0
    rate_end: float = 1.0

    def __post_init__(self):
        if not math.isfinite(self.duration) or not self.duration > 0.0:
            raise ValueError(f"duration must be a finite time > 0 s, got {self.duration!r}")
        for name in ("rate_start", "rate_end"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")

    @property
    def constant(self) -> bool:
        """True if the law is the constant rate ``s = t / T``."""
        return self.rate_start == 1.0 and self.rate_end == 1.0

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return ``(s, ds/dt, d2s/dt2)`` [-, 1/s, 1/s^2] at time ``t`` [s] after the start.

        Times are clamped to ``[0, duration]``; the end rates then persist.
        """
        return blend_value(self.duration, self.rate_start, self.rate_end, t)


@kernel
def blend_value(duration: float, rate_start: float, rate_end: float, t: float):
    """:meth:`RateBlend.evaluate` from the law's duration [s] and end rates [-], compiled
    (also for the planner's sampling kernel, :func:`~hexapod_env.planner.sampling.plain_sample`);
    the same bits as plain Python."""
    u = min(max(t / duration, 0.0), 1.0)
    if rate_start == 1.0 and rate_end == 1.0:
        return u, 1.0 / duration, 0.0
    a, b = rate_start - 1.0, rate_end - 1.0
    g0, g1, g2 = _g(u)
    h0, h1, h2 = _g(1.0 - u)
    s = u + a * g0 - b * h0
    return s, (1.0 + a * g1 + b * h1) / duration, (a * g2 - b * h2) / (duration * duration)
