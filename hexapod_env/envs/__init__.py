"""Gymnasium environments of ElSpider over the energy QP."""

from hexapod_env.envs.body import BODY_ACTIONS, BODY_V1_ACTIONS, ElSpiderBodyEnv, ElSpiderBodyV1Env
from hexapod_env.envs.course import ElSpiderCourseEnv
from hexapod_env.envs.gait import GAIT_ACTIONS, GAIT_ACTIONS_V1, ElSpiderGaitEnv, ElSpiderGaitV1Env
from hexapod_env.envs.task import OBSERVATION_STRUCTURE, RewardWeights
from hexapod_env.envs.video import RecordVideo

__all__ = [
    "BODY_ACTIONS",
    "BODY_V1_ACTIONS",
    "GAIT_ACTIONS",
    "GAIT_ACTIONS_V1",
    "OBSERVATION_STRUCTURE",
    "ElSpiderBodyEnv",
    "ElSpiderBodyV1Env",
    "ElSpiderCourseEnv",
    "ElSpiderGaitEnv",
    "ElSpiderGaitV1Env",
    "RecordVideo",
    "RewardWeights",
]
