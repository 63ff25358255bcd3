"""Phase-by-phase plan of trunk poses and footholds in the terrain frame.

Phase ``k`` moves the trunk by one step length along terrain x; the legs the gait swings in it
travel from their lift-off points to landing targets, the others stay put. Landing targets are
symmetric about the neutral foot position: a leg supports the trunk for ``n - 1`` phases of an
``n``-phase period, so it lands ``(n - 1) * step_length / 2`` ahead of its neutral position
relative to the trunk pose at the end of the phase, and lifts off the same distance behind it.
The robot starts with every foot at its neutral position (the home stance).

Within a phase the trunk moves from its start to its end pose along the normalised S-curve
``s(t)`` (Fig. 12): position along terrain x, height along the normal, roll and pitch all
interpolate linearly in ``s``. The attitude is ``R = R_y(pitch) R_x(roll)`` (no yaw), so its
angular velocity in the terrain frame is ``w = roll' R_y(pitch) e_x + pitch' e_y``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexapod_env import robot
from hexapod_env.planner.config import PlannerConfig
from hexapod_env.planner.gaits import Gait, get_gait

_G = robot.GEOMETRY
RADIAL_DIRECTIONS = np.array([robot.mount_rotation(leg)[:, 0] for leg in robot.LEG_NAMES])
"""Unit radial direction of every leg in the trunk frame (6, 3) [-]."""


def neutral_feet(body_x: float, stance_width: float) -> np.ndarray:
    """Neutral foot centres (6, 3) [m] in the terrain frame for the trunk at ``body_x`` [m].

    The neutral position is the home foot position (thigh horizontal, shank vertical) moved
    radially by ``stance_width`` [m], with the foot sphere resting on the terrain.
    """
    reach = _G.trunk_radius + _G.coxa_length + _G.thigh_length + stance_width
    feet = RADIAL_DIRECTIONS * reach
    feet[:, 0] += body_x
    feet[:, 2] = _G.foot_radius
    return feet


@dataclass(frozen=True)
class BodyPose:
    """Trunk pose relative to the terrain frame.

    Attributes:
        x: Trunk-centre position along terrain x (uphill) [m]; terrain y is always 0.
        height: Trunk-centre height along the terrain normal [m].
        roll: Rotation about the trunk x axis [rad].
        pitch: Rotation about the terrain y axis [rad].
    """

    x: float
    height: float
    roll: float = 0.0
    pitch: float = 0.0


def attitude_matrix(roll: float, pitch: float) -> np.ndarray:
    """Rotation ``R_y(pitch) R_x(roll)`` (3, 3) for angles [rad]."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True, eq=False)
class Phase:
    """One planned phase in the terrain frame.

    Attributes:
        index: Phase number k [-], from 0.
        start_time: Start time of the phase [s].
        start: Trunk pose at the start of the phase.
        end: Trunk pose at the end of the phase.
        swing: Boolean (6,) mask of the legs swinging in this phase.
        feet_start: Foot centres at the start of the phase (6, 3) [m].
        feet_delta: Displacement of each foot over the phase (6, 3) [m]; zero for support legs.
        lift: Lift height of each foot (6,) [m]: the step height for swing legs, else 0.
    """

    index: int
    start_time: float
    start: BodyPose
    end: BodyPose
    swing: np.ndarray
    feet_start: np.ndarray
    feet_delta: np.ndarray
    lift: np.ndarray

    @property
    def feet_end(self) -> np.ndarray:
        """Foot centres at the end of the phase (6, 3) [m]."""
        return self.feet_start + self.feet_delta


class PhaseSequence:
    """Lazily generated, cached sequence of :class:`Phase` objects for one configuration."""

    def __init__(self, config: PlannerConfig):
        self.config = config
        self.gait: Gait = get_gait(config.gait)
        self._phases: list[Phase] = []
        self._feet = neutral_feet(0.0, config.stance_width)
        self._pose = BodyPose(0.0, config.body_height, 0.0, 0.0)

    def __getitem__(self, k: int) -> Phase:
        """Phase ``k`` (k >= 0), generating all phases up to it on first use."""
        if k < 0:
            raise IndexError(f"phase index must be >= 0, got {k}")
        while len(self._phases) <= k:
            self._phases.append(self._next_phase())
        return self._phases[k]

    def _next_phase(self) -> Phase:
        cfg = self.config
        k = len(self._phases)
        start = self._pose
        end = BodyPose((k + 1) * cfg.step_length, cfg.body_height, cfg.body_roll, cfg.body_pitch)
        swing = self.gait.swing_mask(k)
        target = neutral_feet(end.x, cfg.stance_width)
        target[:, 0] += 0.5 * (self.gait.n_phases - 1) * cfg.step_length
        feet_start = self._feet
        delta = np.where(swing[:, None], target - feet_start, 0.0)
        phase = Phase(
            index=k,
            start_time=k * cfg.phase_duration,
            start=start,
            end=end,
            swing=swing,
            feet_start=feet_start,
            feet_delta=delta,
            lift=np.where(swing, cfg.step_height, 0.0),
        )
        for arr in (swing, feet_start, delta, phase.lift):
            arr.flags.writeable = False
        self._feet = feet_start + delta
        self._pose = end
        return phase
