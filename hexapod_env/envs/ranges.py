"""Ranges of the environments' arguments and actions: (low, high) arguments drawn per
episode, and normalised actions in [-1, 1] mapped to physical ranges with the nominal value
at 0."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexapod_env.checks import check_real, is_real


def real_range(
    name: str, value, low: float, high: float, unit: str, *, low_open: bool = False
) -> tuple[float, float]:
    """``value`` as a (low, high) range within [low, high] (``(low, high]`` with ``low_open``):
    a real number gives a fixed value, a pair (sequence of two real numbers, low <= high) a
    range.

    Raises:
        TypeError: neither a real number nor a pair of them (a string included).
        ValueError: a number outside the interval (NaN included), or a pair with low > high.
    """
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}] {unit}"
    allowed = f"a number within {interval} or a (low, high) pair of them"
    if is_real(value):
        pair = (value, value)
    elif isinstance(value, str | bytes) or np.ndim(value) != 1 or len(value) != 2:
        raise TypeError(f"{name} must be {allowed}, got {value!r}")
    else:
        pair = tuple(value)
    lo, hi = (check_real(name, v, low, high, low_open=low_open, unit=unit) for v in pair)
    if lo > hi:
        raise ValueError(f"{name} must be {allowed} with low <= high, got {value!r}")
    return lo, hi


class ActionRange(NamedTuple):
    """One action dimension: the values at −1, 0 and +1, and their unit.

    The map is piecewise linear, so the zero action is exactly the nominal value even when
    the range is asymmetric about it.
    """

    name: str
    low: float
    nominal: float
    high: float
    unit: str

    def value(self, a: float) -> float:
        """Physical value of a normalised action component ``a`` ∈ [−1, 1]."""
        if a >= 0.0:
            return self.nominal + a * (self.high - self.nominal)
        return self.nominal + a * (self.nominal - self.low)

    def normalised(self, v: float) -> float:
        """The action component ``a`` ∈ [−1, 1] whose :meth:`value` is ``v`` (the inverse).

        Raises:
            ValueError: naming the dimension if ``v`` lies outside [low, high].
        """
        if not self.low <= v <= self.high:
            raise ValueError(
                f"{self.name}={v}: must be within [{self.low}, {self.high}] {self.unit}"
            )
        if v >= self.nominal:
            return (v - self.nominal) / (self.high - self.nominal)
        return (v - self.nominal) / (self.nominal - self.low)


def map_action(ranges: tuple[ActionRange, ...], action: np.ndarray) -> dict[str, float]:
    """Physical values of every dimension of a clipped action, by name."""
    return {r.name: r.value(float(a)) for r, a in zip(ranges, action, strict=True)}
