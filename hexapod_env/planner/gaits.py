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
        step_length: Nominal trunk advance per phase [m], the default of
            :attr:`~hexapod_env.planner.config.PlannerConfig.step_length`. A leg supports
            the trunk for ``n - 1`` of the ``n`` phases of a period, so its stance stroke is
            ``(n - 1) × step_length``: the gait's step must keep that stroke within the coxa
            range (±45°).
    """

    name: str
    phases: tuple[tuple[str, ...], ...]
    step_length: float = 0.1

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
    # Five support phases per stroke: at the paper's 0.1 m step the stroke (0.5 m) needs a
    # coxa angle of 45.01° (limit 45°); 0.08 m (a 0.4 m stroke) needs at most 31.9° on flat
    # ground and 10° (the plan's largest |coxa| target over 14 phases at 0.1 m/s;
    # tests/test_planner_gaits.py keeps it under 35°).
    WAVE: Gait(WAVE, (("LH",), ("LM",), ("LF",), ("RH",), ("RM",), ("RF",)), step_length=0.08),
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


def nominal_step_length(gait: str) -> float:
    """The nominal step length of the gait called ``gait`` [m] (:attr:`Gait.step_length`)."""
    return get_gait(gait).step_length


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
