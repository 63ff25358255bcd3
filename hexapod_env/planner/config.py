"""Parameters of the motion planner (paper Sec. IV-A), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexapod_env.checks import check_real
from hexapod_env.model import robot
from hexapod_env.model.terrain import Course, RoughGround, Terrain
from hexapod_env.planner import gaits, scurve

SWING_PROFILES = ("polynomial", "cycloid")
"""Timing laws of the swing-foot segments."""
STOP_AND_GO = "stop_and_go"
CONTINUOUS = "continuous"
BODY_MOTIONS = (STOP_AND_GO, CONTINUOUS)
"""Trunk timing modes: rest to rest in every phase (the paper) or without stops."""
FIXED_FIELDS = ("gait", "slope_deg", "body_motion", "terrain")
"""Fields that :meth:`hexapod_env.planner.Planner.set_config` may not change."""

MAX_SPEED = 0.6
"""Highest accepted commanded speed [m/s] (the paper studies 0.1-0.5 m/s)."""
MAX_STEP_LENGTH = 1.0
"""Highest accepted step length [m]; reachability is checked separately by the planner."""
MAX_STEP_HEIGHT = 0.5
"""Highest accepted step height [m]."""
MAX_BODY_HEIGHT = 1.5
"""Highest accepted body height [m]; reachability is checked separately by the planner."""
MAX_STANCE_WIDTH = 0.3
"""Largest accepted magnitude of the stance-width offset [m]."""
MAX_ATTITUDE = math.radians(20.0)
"""Largest accepted magnitude of the body roll and pitch offsets [rad]."""


@dataclass(frozen=True)
class PlannerConfig:
    """Gait and trajectory parameters.

    Attributes:
        gait: Gait name, one of :data:`hexapod_env.planner.gaits.GAITS`.
        step_length: Body advance per phase along terrain x [m], in (0, 1]; None (the
            default) takes the gait's nominal step (:attr:`~hexapod_env.planner.gaits.Gait.
            step_length`: 0.1 m for tripod and quadruped as in the paper, 0.08 m for wave,
            whose longer stance stroke would leave the coxa range at 0.1 m).
        step_height: Swing-foot lift above the ground [m], in (0, 0.5].
        speed: Commanded average body speed [m/s], in (0, 0.6] (paper: 0.1-0.5 m/s). The phase
            lasts ``step_length / speed`` so that whole phases average exactly this speed.
        body_height: Trunk-centre height above the terrain along its normal [m], in (0, 1.5].
        stance_width: Extra radial offset of every neutral foot position [m], in [-0.3, 0.3];
            negative moves the feet towards the trunk.
        body_roll: Body roll offset about the trunk x axis [rad], within +-20 deg.
        body_pitch: Body pitch offset about the trunk y axis [rad], within +-20 deg; positive
            pitches the nose down (right-handed about +y).
        swing_fraction: Swing duration over phase duration [-], in (0, 1]; swing starts at the
            start of the phase.
        transition_fraction: Duration of the lift and of the lower transition, each, as a
            fraction of the swing duration [-], in (0, 0.5); the full swing takes the rest.
        jerk_fraction: Body S-curve constant-jerk time over phase duration ``T_S / T`` [-].
        accel_fraction: Body S-curve constant-acceleration time over phase duration ``T_A / T``
            [-]; see :func:`hexapod_env.planner.scurve.check_fractions`.
        swing_profile: Timing law of the swing segments: ``"polynomial"`` (quintic, zero
            velocity and acceleration at the ends) or ``"cycloid"``.
        slope_deg: Terrain slope, uphill along +x [deg], in [0, 30].
        body_motion: Trunk timing along terrain x: ``"stop_and_go"`` (the paper: an S-curve
            from rest to rest in every phase) or ``"continuous"`` (a smooth start from rest in
            phase 0, then constant speed without stops; see :mod:`hexapod_env.planner.blend`).
            Height and attitude changes go from rest to rest within a phase in both modes.
        stance_shift: Offset of every neutral foot position along terrain x (uphill) relative
            to the trunk [m], in [-0.3, 0.3]; 0 (the default) centres the stance under the
            trunk along the terrain normal. On a slope, ``-body_height * tan(slope)`` centres it
            under the centre of mass projected along gravity instead.
        terrain: A terrain :class:`~hexapod_env.model.terrain.Course` along world +x, or
            :class:`~hexapod_env.model.terrain.RoughGround`, or None (the default: the plane
            of ``slope_deg``). With a course the terrain frame is the
            world (``slope_deg`` must be 0), every foothold lies on the ground under it and the
            trunk follows the ground (:func:`~hexapod_env.planner.phases.course_pose`); the
            flat course (and rough ground of zero amplitude) is stored as None (the plane).
    """

    gait: str = gaits.TRIPOD
    step_length: float | None = None
    step_height: float = 0.08
    speed: float = 0.1
    body_height: float = robot.GEOMETRY.home_height
    stance_width: float = 0.0
    body_roll: float = 0.0
    body_pitch: float = 0.0
    swing_fraction: float = 0.8
    transition_fraction: float = 0.25
    jerk_fraction: float = scurve.DEFAULT_JERK_FRACTION
    accel_fraction: float = scurve.DEFAULT_ACCEL_FRACTION
    swing_profile: str = "polynomial"
    slope_deg: float = 0.0
    body_motion: str = STOP_AND_GO
    stance_shift: float = 0.0
    terrain: Terrain | None = None

    def __post_init__(self):
        gait = gaits.get_gait(self.gait)
        if self.step_length is None:
            object.__setattr__(self, "step_length", gait.step_length)
        check_real("step_length", self.step_length, 0.0, MAX_STEP_LENGTH, low_open=True)
        check_real("step_height", self.step_height, 0.0, MAX_STEP_HEIGHT, low_open=True)
        check_real("speed", self.speed, 0.0, MAX_SPEED, low_open=True)
        check_real("body_height", self.body_height, 0.0, MAX_BODY_HEIGHT, low_open=True)
        check_real("stance_width", self.stance_width, -MAX_STANCE_WIDTH, MAX_STANCE_WIDTH)
        check_real("stance_shift", self.stance_shift, -MAX_STANCE_WIDTH, MAX_STANCE_WIDTH)
        check_real("body_roll", self.body_roll, -MAX_ATTITUDE, MAX_ATTITUDE)
        check_real("body_pitch", self.body_pitch, -MAX_ATTITUDE, MAX_ATTITUDE)
        check_real("swing_fraction", self.swing_fraction, 0.0, 1.0, low_open=True)
        check_real(
            "transition_fraction", self.transition_fraction, 0.0, 0.5, low_open=True, high_open=True
        )
        scurve.check_fractions(self.jerk_fraction, self.accel_fraction)
        if self.swing_profile not in SWING_PROFILES:
            raise ValueError(
                f"swing_profile must be one of {SWING_PROFILES}, got {self.swing_profile!r}"
            )
        check_real("slope_deg", self.slope_deg, 0.0, robot.MAX_SLOPE_DEG, unit="deg")
        if self.terrain is not None:
            if not isinstance(self.terrain, Course | RoughGround):
                raise TypeError(
                    "terrain must be a Course, a RoughGround or None, got "
                    f"{type(self.terrain).__name__}"
                )
            if self.terrain.is_plane:
                object.__setattr__(self, "terrain", None)
            elif self.slope_deg != 0.0:
                raise ValueError(
                    f"slope_deg must be 0 with a terrain course, got {self.slope_deg!r}"
                )
        if self.body_motion not in BODY_MOTIONS:
            raise ValueError(f"body_motion must be one of {BODY_MOTIONS}, got {self.body_motion!r}")

    @property
    def phase_duration(self) -> float:
        """Duration of one phase ``step_length / speed`` [s]."""
        return self.step_length / self.speed
