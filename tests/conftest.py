"""Shared fixtures: compiled models and seeded random states."""

import mujoco
import numpy as np
import pytest

from hexapod_env import robot


@pytest.fixture(scope="session")
def flat_model():
    return robot.load_model(0.0)


@pytest.fixture
def home_data(flat_model):
    data = mujoco.MjData(flat_model)
    data.qpos[:] = robot.home_qpos(flat_model)
    mujoco.mj_forward(flat_model, data)
    return data


def random_state(model, rng, joint_spread=0.5, vel_scale=1.0):
    """A random free-flyer pose, joint angles within limits and random velocities."""
    qpos = robot.home_qpos(model)
    qpos[:3] += rng.normal(size=3) * 0.1
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    lo, hi = robot.joint_limits()
    qpos[7:] = np.clip(rng.uniform(-joint_spread, joint_spread, robot.N_JOINTS), lo, hi)
    qvel = rng.normal(size=model.nv) * vel_scale
    return qpos, qvel
