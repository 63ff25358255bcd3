"""Motion planner of ElSpider (paper Sec. IV-A): gaits, S-curve trunk motion, leg kinematics.

This layer depends only on :mod:`hexapod_env.model.robot` for names and geometry; it knows nothing
of MuJoCo models, controllers or environments.
"""

from hexapod_env.planner.blend import RateBlend
from hexapod_env.planner.config import BODY_MOTIONS, SWING_PROFILES, PlannerConfig
from hexapod_env.planner.gaits import GAITS, Gait, get_gait, support_margin, swing_legs
from hexapod_env.planner.kinematics import (
    feet_in_trunk,
    leg_fk,
    leg_ik,
    leg_jacobian,
    leg_jacobian_dot,
    leg_joint_motion,
    trunk_to_leg,
)
from hexapod_env.planner.offsets import BodyOffset
from hexapod_env.planner.phases import BodyPose, Phase, attitude_matrix, neutral_feet
from hexapod_env.planner.scurve import SCurve, check_fractions, scurve_duration
from hexapod_env.planner.swing import SwingTiming, cycloid, quintic
from hexapod_env.planner.trajectory import Planner, PlanSample

__all__ = [
    "BODY_MOTIONS",
    "GAITS",
    "SWING_PROFILES",
    "BodyOffset",
    "BodyPose",
    "Gait",
    "Phase",
    "PlanSample",
    "Planner",
    "PlannerConfig",
    "RateBlend",
    "SCurve",
    "SwingTiming",
    "attitude_matrix",
    "check_fractions",
    "cycloid",
    "feet_in_trunk",
    "get_gait",
    "leg_fk",
    "leg_ik",
    "leg_jacobian",
    "leg_jacobian_dot",
    "leg_joint_motion",
    "neutral_feet",
    "quintic",
    "scurve_duration",
    "support_margin",
    "swing_legs",
    "trunk_to_leg",
]
