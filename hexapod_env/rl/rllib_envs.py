"""The ElSpider environments under RLlib (``ray.tune.register_env``).

RLlib builds environments from a name registered with Ray and a config dict, on every env
runner process. :func:`register_envs` registers every id under its short name, with the
config dict passed to ``gymnasium.make`` as keyword arguments (any keyword of the env, plus
``max_episode_steps``)::

    from ray.rllib.algorithms.ppo import PPOConfig
    from hexapod_env.rl.rllib_envs import register_envs

    register_envs()
    config = (
        PPOConfig()
        .environment("ElSpiderGait-v0", env_config={"speed": 0.2, "qp_every": 4})
        .env_runners(num_env_runners=2)
    )
    algo = config.build_algo()
    print(algo.train()["env_runners"]["episode_return_mean"])
"""

from __future__ import annotations

RLLIB_NAMES = {
    "ElSpiderGait-v0": "hexapod_env/ElSpiderGait-v0",
    "ElSpiderGait-v1": "hexapod_env/ElSpiderGait-v1",
    "ElSpiderBody-v0": "hexapod_env/ElSpiderBody-v0",
    "ElSpiderBody-v1": "hexapod_env/ElSpiderBody-v1",
    "ElSpiderCourse-v0": "hexapod_env/ElSpiderCourse-v0",
}
"""RLlib env name -> Gymnasium id."""


def make_env(env_id: str, config: dict | None = None):
    """``gymnasium.make(env_id, **config)`` with the ids registered in this process."""
    import gymnasium as gym

    import hexapod_env  # noqa: F401  (registers the ids in an env-runner process)

    return gym.make(env_id, **dict(config or {}))


class _Creator:
    """Picklable env creator for one id (Ray ships it to every env runner)."""

    def __init__(self, env_id: str):
        self.env_id = env_id

    def __call__(self, config):
        return make_env(self.env_id, config)


def register_envs() -> dict[str, str]:
    """Register every environment with Ray under its RLlib name; returns the mapping."""
    from ray.tune.registry import register_env

    for name, env_id in RLLIB_NAMES.items():
        register_env(name, _Creator(env_id))
    return dict(RLLIB_NAMES)


__all__ = ["RLLIB_NAMES", "make_env", "register_envs"]
