"""ElSpider hexapod over an energy-minimising QP force distribution (Wang et al. 2019).

Importing the package registers the Gymnasium environments:

- ``hexapod_env/ElSpiderGait-v0``: one action per gait phase (timing, step, posture).
- ``hexapod_env/ElSpiderBody-v0``: trunk speed scaling, height, pitch and roll at 10 Hz.
"""

from gymnasium.envs.registration import register

__version__ = "0.1.0"

GAIT_ENV_ID = "hexapod_env/ElSpiderGait-v0"
BODY_ENV_ID = "hexapod_env/ElSpiderBody-v0"

register(
    id=GAIT_ENV_ID,
    entry_point="hexapod_env.envs.gait:ElSpiderGaitEnv",
    max_episode_steps=16,
)
register(
    id=BODY_ENV_ID,
    entry_point="hexapod_env.envs.body:ElSpiderBodyEnv",
    max_episode_steps=100,
)

__all__ = ["BODY_ENV_ID", "GAIT_ENV_ID", "__version__"]
