"""Real-time videos of semi-MDP episodes with Gymnasium's ``RecordVideo``.

An env step here lasts a whole gait phase (about a second) or 0.1 s. In ``rgb_array_list``
mode the environments film every step at their ``render_fps`` (30 Hz) of *simulated* time
(:class:`~hexapod_env.envs.render.FrameClock`), but ``gymnasium.wrappers.RecordVideo`` keeps
only the last frame of each list it renders (Gymnasium 1.2: ``_capture_frame`` stores
``frame[-1]``), so a 16-phase episode becomes 17 frames, half a second of video for 16 s
walked. :class:`RecordVideo` here is that wrapper, with the same arguments, keeping every
frame, so that the video plays in real time at ``render_fps``::

    from hexapod_env.envs import RecordVideo

    env = RecordVideo(gym.make(GAIT_ENV_ID, render_mode="rgb_array_list"), "videos")
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class RecordVideo(gym.wrappers.RecordVideo):
    """``gymnasium.wrappers.RecordVideo`` that records every frame a semi-MDP step renders.

    Takes the same arguments as Gymnasium's wrapper; the env must render in
    ``"rgb_array_list"`` mode (the frames of each step at ``render_fps`` of simulated time),
    so that the video (at ``render_fps`` too, unless ``fps`` is given) plays in real time.

    Raises:
        ValueError: the env's ``render_mode`` is not ``"rgb_array_list"``.
    """

    def __init__(self, env: gym.Env, video_folder: str, **kwargs):
        super().__init__(env, video_folder, **kwargs)  # refuses None and "human" itself
        if env.render_mode != "rgb_array_list":
            raise ValueError(
                "hexapod_env's RecordVideo films each step's frames: make the env with "
                f"render_mode='rgb_array_list', got {env.render_mode!r}"
            )

    def _capture_frame(self) -> None:
        """Add every frame rendered since the last capture (Gymnasium adds the last one)."""
        frames = self.env.render()
        if not all(isinstance(f, np.ndarray) for f in frames):
            self.stop_recording()
            raise TypeError(f"expected a list of RGB arrays from render(), got {frames!r}")
        self.recorded_frames += frames
        self.render_history += frames  # what Gymnasium's render() hands on to the caller
