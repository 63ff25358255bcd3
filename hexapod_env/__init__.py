"""ElSpider hexapod over an energy-minimising QP force distribution (Wang et al. 2019).

Importing the package registers the Gymnasium environments:

- ``hexapod_env/ElSpiderGait-v0``: one action per gait phase (timing, step, posture).
- ``hexapod_env/ElSpiderGait-v1``: the same with a wider action box (longer steps, lower
  step height, taller stance).
- ``hexapod_env/ElSpiderBody-v0``: trunk speed scaling, height, pitch and roll at 10 Hz.
- ``hexapod_env/ElSpiderBody-v1``: those and the footholds of the upcoming steps (step
  length, step height, stance width) at 10 Hz.
- ``hexapod_env/ElSpiderCourse-v0``: Gait-v1's actions over terrain courses drawn per
  episode, a commanded speed that steps at random times and a randomised robot, with the
  terrain ahead in the observation.

On a machine with no display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``) and no ``MUJOCO_GL``
set, importing the package sets ``MUJOCO_GL=egl``, so offscreen rendering works without a
window system. MuJoCo reads the variable when it is first imported: set it yourself if you
import ``mujoco`` before this package.
"""

import os

if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

from gymnasium.envs.registration import register  # noqa: E402

__version__ = "0.1.0"

GAIT_ENV_ID = "hexapod_env/ElSpiderGait-v0"
GAIT_V1_ENV_ID = "hexapod_env/ElSpiderGait-v1"
BODY_ENV_ID = "hexapod_env/ElSpiderBody-v0"
BODY_V1_ENV_ID = "hexapod_env/ElSpiderBody-v1"
COURSE_ENV_ID = "hexapod_env/ElSpiderCourse-v0"
PLANE_TASKS = {COURSE_ENV_ID: GAIT_V1_ENV_ID}
"""Env ids whose scheduled-constant baseline looks up another id's tuned constants: the plane
task with the same action box, tuned per (speed, slope)."""

register(
    id=GAIT_ENV_ID,
    entry_point="hexapod_env.envs.gait:ElSpiderGaitEnv",
    max_episode_steps=16,
)
register(
    id=GAIT_V1_ENV_ID,
    entry_point="hexapod_env.envs.gait:ElSpiderGaitV1Env",
    max_episode_steps=16,
)
register(
    id=BODY_ENV_ID,
    entry_point="hexapod_env.envs.body:ElSpiderBodyEnv",
    max_episode_steps=100,
)
register(
    id=BODY_V1_ENV_ID,
    entry_point="hexapod_env.envs.body:ElSpiderBodyV1Env",
    max_episode_steps=300,
)
register(
    id=COURSE_ENV_ID,
    entry_point="hexapod_env.envs.course:ElSpiderCourseEnv",
    max_episode_steps=48,
)

__all__ = [
    "BODY_ENV_ID",
    "BODY_V1_ENV_ID",
    "COURSE_ENV_ID",
    "GAIT_ENV_ID",
    "GAIT_V1_ENV_ID",
    "PLANE_TASKS",
    "__version__",
]
