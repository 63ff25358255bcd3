"""Online trunk offsets and time scaling applied on top of the plan at sampling time.

An environment may shape the planned trunk motion without replanning (see
:meth:`hexapod_env.planner.Planner.sample`):

- a :class:`BodyOffset` adds a height along the terrain normal and roll and pitch angles to
  the planned trunk pose; support feet stay fixed in the world and swing-foot paths keep their
  world paths, so the leg targets follow from eqs. 38-40 with the offset trunk pose;
- a time scaling ``(sigma, sigma')`` maps real time ``t_r`` to planner time ``t`` with
  ``dt / dt_r = sigma``: by the chain rule a planned quantity ``x(t)`` has the real-time
  derivatives ``sigma x'`` and ``sigma^2 x'' + sigma' x'``.

Offsets are functions of real time: their derivatives are taken as given, not scaled.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexapod_env.jit import kernel
from hexapod_env.planner.swing import quintic

Triple = tuple[float, float, float]
"""A value with its first and second time derivatives."""

ZERO: Triple = (0.0, 0.0, 0.0)
"""A triple at rest at zero."""


class BodyOffset(NamedTuple):
    """Offset added to the planned trunk pose at one instant (real-time derivatives).

    Attributes:
        height: ``(dh, dh', dh'')`` along the terrain normal [m, m/s, m/s^2].
        roll: ``(droll, droll', droll'')`` added to the planned roll [rad, rad/s, rad/s^2].
        pitch: ``(dpitch, dpitch', dpitch'')`` added to the planned pitch [rad, rad/s,
            rad/s^2].
    """

    height: Triple = ZERO
    roll: Triple = ZERO
    pitch: Triple = ZERO

    @property
    def tilts(self) -> bool:
        """True if the roll or pitch offset (or a derivative) is non-zero."""
        return self.roll != ZERO or self.pitch != ZERO


def _triple(name: str, value) -> Triple:
    """``value`` as a triple of finite floats, else ``ValueError`` naming ``name``."""
    try:
        a, b, c = map(float, value)
    except (TypeError, ValueError):
        raise ValueError(f"offset {name} must be 3 numbers, got {value!r}") from None
    if not math.isfinite(a + b + c):  # inf or NaN in any of them
        raise ValueError(f"offset {name} must be finite, got {value!r}")
    return a, b, c


def as_offset(offset) -> BodyOffset:
    """Validate an offset (a :class:`BodyOffset` or three triples) into float triples.

    Raises:
        ValueError: naming the component if it is not three finite numbers.
    """
    try:
        height, roll, pitch = offset
    except (TypeError, ValueError):
        raise ValueError(f"offset must be (height, roll, pitch) triples, got {offset!r}") from None
    return BodyOffset(_triple("height", height), _triple("roll", roll), _triple("pitch", pitch))


def as_rate(rate) -> tuple[float, float] | None:
    """Validate a time scaling ``(sigma, sigma')`` [-, 1/s]; None for the identity.

    Raises:
        ValueError: unless ``rate`` is two finite numbers.
    """
    try:
        sigma, sigma_dot = (float(v) for v in rate)
    except (TypeError, ValueError):
        raise ValueError(f"rate must be (sigma, sigma_dot), got {rate!r}") from None
    if not (math.isfinite(sigma) and math.isfinite(sigma_dot)):
        raise ValueError(f"rate must be finite, got {rate!r}")
    return None if (sigma, sigma_dot) == (1.0, 0.0) else (sigma, sigma_dot)


def scale(values: Triple, rate: tuple[float, float]) -> Triple:
    """Planner-time derivatives ``(x, x', x'')`` turned into real-time ones (chain rule)."""
    sigma, sigma_dot = rate
    x, d, dd = values
    return x, sigma * d, sigma * sigma * dd + sigma_dot * d


def add(values: Triple, offset: Triple) -> Triple:
    """Element-wise sum of two triples, returning ``values`` itself for a zero offset."""
    if offset == ZERO:
        return values
    return values[0] + offset[0], values[1] + offset[1], values[2] + offset[2]


MODULATION_SIZE = 11
"""Length of a :func:`modulation` array [-]."""


def modulation(
    offset: BodyOffset | None = None, rate: tuple[float, float] | None = None, out=None
) -> np.ndarray:
    """An offset and a time scaling as the one float array the sampling kernels take:
    ``(sigma, sigma', dh, dh', dh'', droll, droll', droll'', dpitch, dpitch', dpitch'')``.

    Args:
        offset: Validated offset (:func:`as_offset`), or None for none.
        rate: Validated ``(sigma, sigma')`` (:func:`as_rate`), or None for the identity.
        out: (11,) array to write, or None for a new one.
    """
    out = np.empty(MODULATION_SIZE) if out is None else out
    out[0], out[1] = (1.0, 0.0) if rate is None else rate
    offset = BodyOffset() if offset is None else offset
    out[2:5], out[5:8], out[8:11] = offset.height, offset.roll, offset.pitch
    return out


def from_modulation(values: np.ndarray) -> tuple[BodyOffset, tuple[float, float] | None]:
    """The ``(offset, rate)`` of a :func:`modulation` array, for :meth:`Planner.sample`."""
    v = values.tolist()
    offset = BodyOffset(tuple(v[2:5]), tuple(v[5:8]), tuple(v[8:11]))
    return offset, as_rate(v[:2])


@kernel
def blend(t, period, clock, start, delta, values) -> float:
    """Quantities blended from ``start`` to ``start + delta`` along the quintic over
    ``period`` [s] from the time ``clock[0]`` [s] (zero rate and acceleration at both ends),
    the first of them a clock rate σ: their (value, rate, acceleration) rows into ``values``
    (3, n); returns the clock τ(t) = clock[1] + ∫ σ dt [s].
    """
    dt = t - clock[0]
    u = min(max(dt / period, 0.0), 1.0)
    b, bd, bdd = quintic(u)
    u2 = u * u
    integral = u2 * u2 * (2.5 - 3.0 * u + u2)  # ∫ of the quintic over u, at u
    inside = 0.0 < u < 1.0
    rate = bd / period if inside else 0.0
    acc = bdd / (period * period) if inside else 0.0
    for i in range(start.shape[0]):
        values[0, i] = start[i] + b * delta[i]
        values[1, i] = delta[i] * rate
        values[2, i] = delta[i] * acc
    warped = integral * period + max(dt - period, 0.0)
    return clock[1] + start[0] * dt + delta[0] * warped


@kernel
def blended_modulation(t, period, clock, start, delta, values, out) -> float:
    """:func:`blend` of (σ, height, pitch, roll) written as a :func:`modulation` into
    ``out`` (11,); returns τ(t) [s]."""
    tau = blend(t, period, clock, start, delta, values)
    out[0], out[1] = values[0, 0], values[1, 0]
    for k, column in enumerate((1, 3, 2)):  # height, roll, pitch
        for row in range(3):
            out[2 + 3 * k + row] = values[row, column]
    return tau


@kernel
def modulation_at(t, blend_args, out) -> float:
    """:func:`blended_modulation` at time ``t`` [s] with its blend's arguments in one tuple
    ``blend_args`` = (period [s], clock, start, delta, values), for a caller that holds them
    as one object (the walker's compiled loop); returns τ(t) [s]."""
    period, clock, start, delta, values = blend_args
    return blended_modulation(t, period, clock, start, delta, values, out)
