"""Residual policies: a learned correction on top of the scheduled constant.

A residual policy acts with

    a = clip(s(v*, α) + k · clip(r, −1, 1), −1, 1),

where s is the scheduled constant (:class:`~hexapod_env.rl.scheduled.ConstantTable`,
interpolated at the observed commanded speed v* and slope α), r the network's output and k
the residual's scale. With r ≡ 0 it is the scheduled constant exactly, so fine-tuning starts
at the tuned constants themselves, not at a clone's approximation of them, and the
correction's exploration noise is k times the policy's std.

The agent sees the env's own observation; :class:`ResidualAction` turns its output into the
env's action. The residual travels inside the model: training sets the model's ``residual``
attribute to :meth:`Residual.as_record` (plain JSON types), which Stable-Baselines3 saves with
every model (``save`` keeps an algorithm's attributes) and restores on ``load``, so a
checkpoint, ``best/`` or a shipped policy can never be walked without its table.
:func:`residual_of` reads it back, and checks it, from a loaded model.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from hexapod_env.rl.scheduled import ConstantTable, ScheduledAgent

MAX_SCALE = 2.0
"""Largest residual scale [action units]: a correction of ±2 reaches any action of the box
from any scheduled one."""
RESIDUAL_ATTRIBUTE = "residual"
"""Name of the model attribute that holds a residual policy's record."""


@dataclass(frozen=True)
class Residual:
    """The scheduled constant a residual policy corrects, and how far it may correct it.

    Attributes:
        env_id: Env id the policy acts in.
        table: The scheduled constant's tuned actions.
        scale: Largest correction of each action entry, k [action units], in (0, 2].
        structure: The env's ``observation_structure`` (name → size), which says where the
            commanded speed and the slope lie in an observation.
    """

    env_id: str
    table: ConstantTable
    scale: float
    structure: dict

    def __post_init__(self):
        check_scale(self.scale)

    def action(self, obs, correction) -> np.ndarray:
        """The env's action for an observation (as the env gave it) and the network's output
        [-1, 1] (clipped there first); NaN in ``correction`` stays NaN, for the env to refuse."""
        base = self._scheduled.act(obs)
        r = np.asarray(correction, np.float64)
        full = base + self.scale * np.clip(r, -1.0, 1.0)
        return np.clip(full, -1.0, 1.0).astype(np.float32)

    @functools.cached_property
    def _scheduled(self) -> ScheduledAgent:
        """The scheduled constant acting on this residual's observations."""
        return ScheduledAgent(self.table, self.structure)

    def as_record(self) -> dict:
        """The residual as plain JSON types (what a model's ``residual`` attribute holds)."""
        return {
            "env_id": self.env_id,
            "scale": float(self.scale),
            "structure": {k: int(v) for k, v in self.structure.items()},
            "table": self.table.as_record(),
        }

    @classmethod
    def from_record(cls, record, action_space, where: str) -> Residual:
        """Read :meth:`as_record`'s dict back, checking every part of it.

        Raises:
            ValueError: starting with ``where``: not such a record, a scale outside (0, 2],
                a table that does not fit ``action_space``.
        """
        keys = ("env_id", "scale", "structure", "table")
        if not isinstance(record, dict) or any(k not in record for k in keys):
            raise ValueError(f"{where}: a residual record needs the keys {list(keys)}")
        structure = record["structure"]
        if not isinstance(structure, dict) or not all(
            isinstance(k, str) and isinstance(v, int) and v > 0 for k, v in structure.items()
        ):
            raise ValueError(f"{where}: its observation structure must map names to sizes")
        for name in ("commanded_speed", "slope"):
            if structure.get(name) != 1:
                raise ValueError(f"{where}: its observation structure has no {name!r} entry")
        scale = record["scale"]
        if isinstance(scale, bool) or not isinstance(scale, (int, float)):
            raise ValueError(f"{where}: the residual scale must be a number, got {scale!r}")
        try:
            check_scale(float(scale))
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
        env_id = str(record["env_id"])
        table = ConstantTable.from_record(record["table"], env_id, action_space, where)
        return cls(env_id, table, float(scale), dict(structure))

    def check_env(self, env_id: str, structure: dict, where: str) -> None:
        """Raise ValueError (starting with ``where``) unless this residual is of ``env_id``
        with observations laid out as ``structure``."""
        if env_id != self.env_id or dict(structure) != self.structure:
            raise ValueError(
                f"{where}: a residual policy of {self.env_id} (observation entries "
                f"{list(self.structure)}), not of {env_id} (entries {list(structure)})"
            )


def check_scale(scale: float) -> None:
    """Raise ValueError unless the residual scale lies in (0, :data:`MAX_SCALE`]."""
    if not (math.isfinite(scale) and 0.0 < scale <= MAX_SCALE):
        raise ValueError(f"residual scale must be within (0, {MAX_SCALE:g}], got {scale!r}")


class ResidualAction(gym.Wrapper):
    """An env whose action is a residual policy's output: ``step(r)`` steps the wrapped env
    with :meth:`Residual.action` of the observation it gave last and ``r``.

    The action space is the box [-1, 1] of the env's action shape. ``info["env_action"]``
    holds the action the env was stepped with.

    Args:
        env: An env of ``residual.env_id`` (checked against its observation structure).
        residual: The table and scale.
    """

    def __init__(self, env: gym.Env, residual: Residual):
        super().__init__(env)
        residual.check_env(
            env.spec.id if env.spec else "", env.unwrapped.observation_structure, "residual"
        )
        self.residual = residual
        shape = env.action_space.shape
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape, np.float32)
        self._obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        full = self.residual.action(self._obs, action)
        obs, reward, terminated, truncated, info = self.env.step(full)
        self._obs = obs
        return obs, reward, terminated, truncated, {**info, "env_action": full}


def wrap_residual(env: gym.Env, residual: Residual | None) -> gym.Env:
    """``env`` in :class:`ResidualAction` for a residual policy, else as it is."""
    return env if residual is None else ResidualAction(env, residual)


def residual_of(model, where: str) -> Residual | None:
    """The residual a loaded SB3 model was trained on, or None for a plain policy.

    Raises:
        ValueError: starting with ``where``, a residual record that does not check.
    """
    record = getattr(model, RESIDUAL_ATTRIBUTE, None)
    if record is None:
        return None
    return Residual.from_record(record, model.action_space, where)


def zero_correction(policy) -> None:
    """Set a PPO policy's action mean to zero everywhere (its last layer's weights and bias),
    so that a residual policy starts as its scheduled constant exactly."""
    import torch

    with torch.no_grad():
        policy.action_net.weight.zero_()
        policy.action_net.bias.zero_()
