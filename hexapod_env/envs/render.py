"""Rendering of an environment's MuJoCo scene: offscreen RGB/depth, or MuJoCo's viewer.

Offscreen images use MuJoCo's renderer on whatever GL backend ``MUJOCO_GL`` selects; on a
machine with no display that is ``egl`` (Mesa's software EGL: Debian packages libegl1,
libegl-mesa0, libgl1-mesa-dri). The "human" viewer needs a display.

One env step covers a whole gait phase (about a second) or 0.1 s of walking, so one frame
per step makes a slideshow. In ``rgb_array_list`` mode a :class:`FrameClock` therefore grabs
frames at the env's ``render_fps`` of *simulated* time while the step runs, and ``render()``
returns the frames taken since the last call (the first one after ``reset``), which is what
``gymnasium.wrappers.RecordVideo`` expects of that mode.
"""

from __future__ import annotations

import importlib
import os

import mujoco

from hexapod_env.checks import check_choice, check_integer


def has_display() -> bool:
    """Whether a window can be opened (X11 or Wayland display present)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_view(model: mujoco.MjModel, width, height, camera) -> tuple[int, int, str]:
    """An image size and camera, checked against the model's offscreen buffer and cameras.

    Args:
        model: The scene (its ``<visual><global offwidth offheight>`` bound the image).
        width, height: Image size [pixels], integers within [1, offwidth] and [1, offheight].
        camera: Name of one of the model's cameras.

    Returns:
        (width, height, camera).

    Raises:
        TypeError: a size that is not an integer, a camera that is not a string.
        ValueError: a size outside the buffer, an unknown camera name.
    """
    w = check_integer("width", width, 1, int(model.vis.global_.offwidth), "pixels")
    h = check_integer("height", height, 1, int(model.vis.global_.offheight), "pixels")
    if not isinstance(camera, str):
        raise TypeError(f"camera must be a camera name (str), got {camera!r}")
    names = tuple(model.camera(i).name for i in range(model.ncam))
    return w, h, check_choice("camera", camera, names)


class SceneView:
    """Lazily created renderer or viewer; dropped (not pickled) with its GL context.

    Args:
        width, height: Image size [pixels]. camera: Camera name (the model's ``track``).
    """

    def __init__(self, width: int, height: int, camera: str):
        self.width, self.height, self.camera = width, height, camera
        self._renderer = None
        self._viewer = None

    def render(self, model: mujoco.MjModel, data: mujoco.MjData, mode: str):
        """An RGB (H, W, 3) uint8 or depth (H, W) float image, or None after a viewer sync."""
        if mode == "human":
            if self._viewer is None:
                viewer = importlib.import_module("mujoco.viewer")
                self._viewer = viewer.launch_passive(model, data)
            self._viewer.sync()
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(model, self.height, self.width)
        r = self._renderer
        if mode == "depth_array":
            r.enable_depth_rendering()
        r.update_scene(data, camera=self.camera)
        img = r.render()
        if mode == "depth_array":
            r.disable_depth_rendering()
        return img

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self):
        return {"width": self.width, "height": self.height, "camera": self.camera}

    def __setstate__(self, state):
        self.__init__(**state)


class FrameClock:
    """RGB frames at a fixed rate of simulated time, collected during env steps.

    Args:
        fps: Frames per simulated second [Hz].
    """

    def __init__(self, fps: float):
        self.period = 1.0 / fps
        self.frames: list = []
        self._next = float("inf")  # no frames before the first start()

    def start(self, time: float, frame) -> None:
        """Begin an episode at ``time`` [s] with its first frame."""
        self.frames = [frame]
        self._next = time + self.period

    def tick(self, time: float, grab) -> None:
        """Call after every physics step; ``grab()`` makes a frame when one is due."""
        if time >= self._next - 1e-9:
            self.frames.append(grab())
            self._next += self.period

    def take(self) -> list:
        """The frames since the last call (and forget them)."""
        out, self.frames = self.frames, []
        return out

    def __getstate__(self):
        return {"fps": 1.0 / self.period}

    def __setstate__(self, state):
        self.__init__(**state)
