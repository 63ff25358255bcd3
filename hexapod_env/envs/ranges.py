"""Normalised actions in [-1, 1] mapped to physical ranges with the nominal value at 0."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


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
