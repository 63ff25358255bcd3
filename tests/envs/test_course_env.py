"""``ElSpiderCourse-v0`` (issue 22, point 4): Gait-v1 over courses drawn per episode, a
stepped command and a randomised robot, with the terrain ahead observed; every default can
be overridden, and the older ids keep their behaviour."""

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env
from hexapod_env.envs import ElSpiderCourseEnv, task
from hexapod_env.envs.course import COURSE_SCHEDULE, COURSE_SPEEDS
from hexapod_env.model.terrain import Course

COURSE = hexapod_env.COURSE_ENV_ID
ZERO = np.zeros(6)


def test_the_defaults_are_the_adaptive_task():
    env = gym.make(COURSE)
    u = env.unwrapped
    assert isinstance(u, ElSpiderCourseEnv)
    assert env.spec.max_episode_steps == 48
    assert u.speed_range == COURSE_SPEEDS and u.speed_schedule == COURSE_SCHEDULE
    assert u.randomization is not None and u.observe_terrain
    assert u.walker_config.qp_every == 4
    names = list(u.observation_structure)
    assert names[: len(task.OBSERVATION_STRUCTURE)] == list(task.OBSERVATION_STRUCTURE)
    assert {"next_commanded_speed", "terrain_ahead", "foothold_heights"} <= set(names)
    assert env.observation_space.shape == (sum(u.observation_structure.values()),)
    assert env.action_space.shape == gym.make(hexapod_env.GAIT_V1_ENV_ID).action_space.shape


def test_each_episode_draws_its_course_robot_and_command():
    env = gym.make(COURSE)
    _, a = env.reset(seed=0)
    _, b = env.reset(seed=1)
    assert isinstance(a["terrain"], Course) and a["terrain"] != b["terrain"]
    assert a["robot"] != b["robot"]
    assert COURSE_SPEEDS[0] <= a["commanded_speed"] <= COURSE_SPEEDS[1]
    _, again = gym.make(COURSE).reset(seed=0)
    assert again["terrain"] == a["terrain"] and again["robot"] == a["robot"]


def test_the_zero_action_walks_the_course():
    env = gym.make(COURSE, max_episode_steps=6)
    obs, _ = env.reset(seed=3)
    for _ in range(6):
        obs, reward, terminated, truncated, info = env.step(ZERO)
        assert not terminated, info["termination_reason"]
        assert np.isfinite(obs).all() and np.isfinite(reward)
    assert truncated and info["episode_distance"] > 0.3


def test_defaults_can_be_overridden_back_to_gait_v1():
    plane = {"terrain": "plane", "speed": 0.1, "speed_schedule": None, "randomize": None}
    env = gym.make(COURSE, observe_terrain=False, qp_every=1, **plane)
    ref = gym.make(hexapod_env.GAIT_V1_ENV_ID)
    obs, _ = env.reset(seed=4)
    obs_ref, _ = ref.reset(seed=4)
    np.testing.assert_array_equal(obs, obs_ref)
    np.testing.assert_array_equal(env.step(ZERO)[0], ref.step(ZERO)[0])


def test_bad_overrides_are_refused_naming_the_argument():
    with pytest.raises(ValueError, match="slope_deg must be 0 with a terrain course"):
        gym.make(COURSE, slope_deg=10.0)
    with pytest.raises(ValueError, match="speed must be within"):
        gym.make(COURSE, speed=(0.1, 0.9))
