"""Rendering shows the terrain (issue 22, point 5): a course's boxes and rough ground's
heightfield are in the frames where the plane would be, and the camera follows the robot up
a course."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env
from hexapod_env.model.terrain import Course, RoughGround

# The course and rough ground begin ahead of the robot, so it stands as on the plane at reset
# and the frames differ only where the camera sees the ground ahead.
GROUNDS = {
    "plane": None,
    "course": Course.from_list([(2.0, 15.0), (2.0, -10.0)], start=1.5),
    "rough": RoughGround(amplitude=0.05, wavelength=1.0, seed=3),
}


@pytest.fixture(scope="module")
def frames():
    """(rgb, depth [m]) at reset, seed 0, over each ground."""
    out = {}
    for name, ground in GROUNDS.items():
        env = gym.make(
            hexapod_env.GAIT_V1_ENV_ID, terrain=ground, render_mode="rgb_array", camera="track"
        )
        env.reset(seed=0)
        rgb = env.render()
        env.unwrapped.render_mode = "depth_array"  # the same view, as depth
        out[name] = (rgb, env.render())
        env.close()
    return out


def test_the_robot_stands_alike_and_the_ground_ahead_differs(frames):
    (plane_rgb, plane_depth), (course_rgb, course_depth) = frames["plane"], frames["course"]
    assert plane_rgb.shape == course_rgb.shape == (320, 480, 3)
    changed = np.abs(course_rgb.astype(int) - plane_rgb.astype(int)).sum(axis=2) > 30
    assert changed.mean() > 0.05  # the hill is seen
    # Below the horizon (row 110 on: the far ground and sky differ between a plane without
    # end and boxes that end), the uphill boxes rise into the view: rays hit them sooner
    # than the plane, and only ahead of the robot (x > 1.5 m, the image's right part).
    below = slice(110, None)
    nearer = course_depth[below] < plane_depth[below] - 0.05
    farther = course_depth[below] > plane_depth[below] + 0.05
    assert nearer.mean() > 0.1 and farther.mean() < 0.01
    assert np.flatnonzero(nearer.any(axis=0)).min() > 0.5 * plane_depth.shape[1]


def test_rough_ground_shows_its_bumps(frames):
    plane_depth, rough_depth = frames["plane"][1], frames["rough"][1]
    bumps = np.abs(rough_depth[110:] - plane_depth[110:]) > 0.01
    assert bumps.mean() > 0.05
    changed = np.abs(frames["rough"][0].astype(int) - frames["plane"][0].astype(int)).sum(axis=2)
    assert (changed > 30).mean() > 0.02


def test_the_camera_follows_the_robot_up_a_course():
    uphill = Course.from_list([(2.0, 15.0), (2.0, -10.0)], start=0.5)
    env = gym.make(hexapod_env.GAIT_V1_ENV_ID, terrain=uphill, render_mode="rgb_array")
    env.reset(seed=0)
    walker = env.unwrapped.walker
    first = env.render()
    camera = walker.model.camera("track").id
    start = walker.data.cam_xpos[camera].copy(), walker.data.qpos[:3].copy()
    for _ in range(14):  # about 1.4 m, 0.9 m up the 15° segment
        _, _, terminated, _, info = env.step(np.zeros(6))
        assert not terminated, info["termination_reason"]
    last = env.render()
    rise = walker.data.cam_xpos[camera] - start[0]
    trunk_rise = walker.data.qpos[:3] - start[1]
    assert trunk_rise[2] > 0.1
    np.testing.assert_allclose(rise, trunk_rise, atol=0.03)  # the camera moved with the trunk
    # the robot stays in view: its trunk is about as far below the frame's centre as before
    assert np.abs(last.astype(int) - first.astype(int)).mean() < 60
