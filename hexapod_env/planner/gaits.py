"""Periodic gaits of ElSpider (paper Sec. IV-A, Fig. 11): tripod, quadruped and one-by-one.

A gait is a sequence of phases; each phase names the legs that swing in it while all others
support the trunk. Within one period every leg swings in exactly one phase, so each leg changes
between support and swing once per period.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from hexapod_env.model import robot

TRIPOD = "tripod"
QUADRUPED = "quadruped"
WAVE = "wave"


@dataclass(frozen=True)
class Gait:
    """A periodic swing sequence.

    Attributes:
        name: Gait name.
        phases: Swing legs of each phase of one period (leg names).
    """

    name: str
    phases: tuple[tuple[str, ...], ...]

    def __post_init__(self):
        legs = [leg for phase in self.phases for leg in phase]
        robot.leg_indices(legs)
        if sorted(legs) != sorted(robot.LEG_NAMES):
            raise ValueError(
                f"gait {self.name!r} must swing every leg exactly once per period, got {legs}"
            )
        if any(len(phase) == 0 for phase in self.phases):
            raise ValueError(f"gait {self.name!r} has a phase without swing legs")

    @property
    def n_phases(self) -> int:
        """Phases per period [-]."""
        return len(self.phases)

    def swing_legs(self, k: int) -> tuple[str, ...]:
        """Names of the legs swinging in phase ``k`` (any integer; the gait is periodic)."""
        return self.phases[int(k) % self.n_phases]

    def swing_mask(self, k: int) -> np.ndarray:
        """Boolean (6,) mask, True for the legs swinging in phase ``k``."""
        mask = np.zeros(robot.N_LEGS, dtype=bool)
        mask[robot.leg_indices(self.swing_legs(k))] = True
        return mask

    def support_legs(self, k: int) -> tuple[str, ...]:
        """Names of the legs supporting the trunk in phase ``k``."""
        swing = self.swing_legs(k)
        return tuple(leg for leg in robot.LEG_NAMES if leg not in swing)


GAITS: dict[str, Gait] = {
    TRIPOD: Gait(TRIPOD, (("LF", "LH", "RM"), ("RF", "RH", "LM"))),
    # Pairs of non-adjacent legs: the four supports never leave a gap of more than 120 degrees
    # around the trunk. Each side swings back to front (RH, RM, RF and LM, LF, LH, LM, ...).
    QUADRUPED: Gait(QUADRUPED, (("RH", "LM"), ("RM", "LF"), ("RF", "LH"))),
    # One leg at a time, back to front on the left, then on the right.
    WAVE: Gait(WAVE, (("LH",), ("LM",), ("LF",), ("RH",), ("RM",), ("RF",))),
}
"""The three gaits of Fig. 11, by name."""


def get_gait(name: str) -> Gait:
    """Look up a gait by name.

    Raises:
        ValueError: if ``name`` is not one of :data:`GAITS`.
    """
    try:
        return GAITS[name]
    except (KeyError, TypeError):
        raise ValueError(f"gait must be one of {tuple(GAITS)}, got {name!r}") from None


def swing_legs(gait: str, k: int) -> tuple[str, ...]:
    """Names of the legs swinging in phase ``k`` of the gait called ``gait``."""
    return get_gait(gait).swing_legs(k)


def support_margin(points_xy: np.ndarray, centre_xy: np.ndarray) -> float:
    """Signed distance [m] of ``centre_xy`` inside the convex hull of ``points_xy`` (N, 2).

    Positive inside, negative outside; needs at least three non-collinear points.
    """
    hull = ConvexHull(np.asarray(points_xy, dtype=float))
    normals, offsets = hull.equations[:, :2], hull.equations[:, 2]
    return float(-np.max(normals @ np.asarray(centre_xy, dtype=float) + offsets))
