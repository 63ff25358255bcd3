"""Videos of whole semi-MDP episodes play in real time (issue 21, point 7)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env


def frame_count(path) -> int:
    import imageio_ffmpeg

    return imageio_ffmpeg.count_frames_and_secs(str(path))[0]


@pytest.mark.parametrize(
    "env_id, steps", [(hexapod_env.GAIT_V1_ENV_ID, 1), (hexapod_env.BODY_ENV_ID, 5)]
)
def test_record_video_films_a_whole_episode_in_real_time(tmp_path, env_id, steps):
    from hexapod_env.envs import RecordVideo

    base = gym.make(
        env_id,
        render_mode="rgb_array_list",
        width=32,
        height=24,
        qp_every=4,
        max_episode_steps=steps,
    )
    env = RecordVideo(base, str(tmp_path), episode_trigger=lambda e: True)
    env.reset(seed=0)
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        assert not terminated
    walked = env.unwrapped.walker.time  # the reset's start-up phase included
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    fps = env.metadata["render_fps"]
    assert walked > 0.9 * steps * (1.0 if "Gait" in env_id else 0.1)
    # One frame at reset, then one per 1/30 s of simulated time: real time at 30 fps.
    assert abs(frame_count(video) - (walked * fps + 1)) <= 1


def test_record_video_needs_the_frame_list_mode(tmp_path):
    from hexapod_env.envs import RecordVideo

    env = gym.make(hexapod_env.BODY_ENV_ID, render_mode="rgb_array", width=32, height=24)
    with pytest.raises(ValueError, match="render_mode='rgb_array_list'"):
        RecordVideo(env, str(tmp_path))
