"""One episode of an agent in one setting: the agents (zero action, a constant, a saved
policy), the setting, the episode's metrics and its video. The evaluation grids
(:mod:`hexapod_env.rl.evaluation`) and the tuned-constant search (:mod:`hexapod_env.rl.tuning`)
are built on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import hexapod_env  # noqa: F401  (registers the ids)
from hexapod_env.energy import cost_of_transport
from hexapod_env.model.robot import GEOMETRY

HELD_OUT_SEED = 1_000_000
"""Evaluation seeds start here (training uses small seeds)."""
MASS = GEOMETRY.total_mass
"""Robot mass for the CoT of an episode [kg] (Table 2)."""


@dataclass(frozen=True)
class Setting:
    """One evaluation condition: commanded speed [m/s] and slope [deg]."""

    speed: float
    slope: float


class ZeroAgent:
    """The nominal plan: always the zero action."""

    def __init__(self, action_shape):
        self.action = np.zeros(action_shape, np.float32)

    def act(self, obs):
        return self.action


class ConstantAgent(ZeroAgent):
    """A fixed action (the tuned-constant baseline)."""

    def __init__(self, action):
        self.action = np.asarray(action, np.float32)


class PolicyAgent:
    """A saved SB3 model with its observation normalisation (deterministic actions).

    The files load on the first ``act`` (and again after unpickling), so an agent travels to
    a worker process or a Ray task as two paths, not as a model. ``check`` loads them once
    beforehand, so that a bad file is refused before any episode runs.

    Statistics are read by :func:`hexapod_env.rl.model_files.load_statistics`: a ``.npz`` holds no
    code; a ``.pkl`` is unpickled, which runs code (trusted files only). The model zip is a
    pickle too (see :mod:`hexapod_env.rl.model_files`).
    """

    def __init__(self, model_path: str | Path, vecnormalize_path: str | Path | None):
        self.model_path = Path(model_path)
        self.vecnormalize_path = Path(vecnormalize_path) if vecnormalize_path else None
        if not self.model_path.exists():
            raise ValueError(f"model_path {self.model_path} does not exist")
        if self.vecnormalize_path is not None and not self.vecnormalize_path.is_file():
            raise ValueError(f"vecnormalize_path {self.vecnormalize_path} does not exist")
        self.model = self.norm = self.residual = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "model": None, "norm": None, "residual": None}

    def __repr__(self) -> str:
        return f"PolicyAgent({str(self.model_path)!r})"

    def check(self, obs_shape=None, action_shape=None, env_id=None, structure=None) -> None:
        """Load the model and statistics once (then drop them); ValueError naming a bad file,
        a model whose observations or actions do not have the env's shapes, or a residual
        policy (:mod:`hexapod_env.rl.residual`) of another env id or observation layout
        (checked where ``env_id`` and ``structure``, the env's
        ``observation_structure``, are given)."""
        from hexapod_env.rl.model_files import check_policy_files, load_model
        from hexapod_env.rl.residual import residual_of

        check_policy_files(self.model_path, self.vecnormalize_path, obs_shape)
        model = load_model(self.model_path)
        if action_shape is not None:
            got = tuple(model.action_space.shape)
            if got != tuple(action_shape):
                raise ValueError(
                    f"model {self.model_path} acts with shape {got}, the env {tuple(action_shape)}"
                )
        residual = residual_of(model, f"model {self.model_path}")
        if residual is not None and env_id is not None and structure is not None:
            residual.check_env(env_id, structure, f"model {self.model_path}")

    def _load(self) -> None:
        import torch

        from hexapod_env.rl.model_files import load_model, load_statistics
        from hexapod_env.rl.residual import residual_of

        torch.set_num_threads(1)
        self.model = load_model(self.model_path)
        self.residual = residual_of(self.model, f"model {self.model_path}")
        if self.vecnormalize_path is not None:
            self.norm = load_statistics(self.vecnormalize_path)

    def act(self, obs):
        """The policy's deterministic action for an observation as the env gives it (a
        residual policy's correction added to its scheduled constant)."""
        if self.model is None:
            self._load()
        seen = self.norm.normalize_obs(obs) if self.norm is not None else obs
        action, _ = self.model.predict(seen, deterministic=True)
        return action if self.residual is None else self.residual.action(obs, action)


def run_episode(
    env_id: str,
    agent,
    setting: Setting,
    seed: int,
    env_kwargs: dict,
    max_steps: int | None = None,
    video: str | Path | None = None,
) -> dict:
    """One episode: CoT, average power, achieved and (time-weighted mean) commanded speed,
    fall and its reason, the ground's
    and the controller's friction coefficients, solver failures, the mean action and its
    physical values (``param_<name>``), and the per-step power trace.

    Args:
        video: MP4 file to write the episode to (frames at the env's ``render_fps`` of
            simulated time), or None.
    """
    render = {"render_mode": "rgb_array_list", "width": 320, "height": 240} if video else {}
    env = gym.make(env_id, speed=setting.speed, slope_deg=setting.slope, **env_kwargs, **render)
    ranges = env.unwrapped.action_ranges
    obs, _ = env.reset(seed=seed)
    frames = env.render() if video else []
    energy = distance = duration = commanded = 0.0
    commands = set()
    failures, fell, steps, actions = 0, False, 0, []
    trace = {"time": [], "power": []}
    while True:
        action = np.asarray(agent.act(obs), float)
        actions.append(np.clip(action, -1.0, 1.0))
        obs, _, term, trunc, info = env.step(action)
        energy += info["energy"]
        distance += info["distance"]
        duration += info["duration"]
        commanded += info["commanded_speed"] * info["duration"]
        commands.add(info["commanded_speed"])
        failures += info["solver_failures"]
        trace["time"].append(duration)
        trace["power"].append(info["average_power"])
        frames += env.render() if video else []
        steps += 1
        fell = fell or term
        if term or trunc or (max_steps is not None and steps >= max_steps):
            break
    env.close()
    if video:
        write_video(frames, Path(video), env.metadata["render_fps"])
    mean_action = np.mean(actions, axis=0)
    params = [np.mean([r.value(a[i]) for a in actions]) for i, r in enumerate(ranges)]
    return {
        "cot": cost_of_transport(energy, MASS, distance),  # inf without forward progress
        "average_power_W": energy / duration if duration > 0 else 0.0,
        "achieved_speed": distance / duration if duration > 0 else 0.0,
        # the time-weighted mean command; a command held all episode exactly as it was
        "commanded_speed": mean_command(commands, commanded, duration, setting.speed),
        "fell": fell,
        "termination_reason": info["termination_reason"],  # "" unless it fell or lost ground
        "friction": info["friction"],  # the ground's μ
        "controller_friction": info["controller_friction"],  # the μ the QPs plan with
        "solver_failures": failures,
        "mean_action": mean_action.tolist(),
        **{f"param_{r.name}": float(v) for r, v in zip(ranges, params, strict=True)},
        "power_trace": trace,
    }


def mean_command(commands: set, weighted: float, duration: float, default: float) -> float:
    """An episode's time-weighted mean command [m/s]: ``weighted`` (Σ v* Δt) over
    ``duration`` [s], or exactly the one command where every step had the same (a sum of
    products would round it by an ulp), or ``default`` for an episode without duration."""
    if len(commands) == 1:
        return next(iter(commands))
    return weighted / duration if duration > 0 else default


def write_video(frames: list, path: Path, fps: float) -> None:
    """Frames as an MP4 (moviepy, as gymnasium's RecordVideo uses)."""
    from moviepy import ImageSequenceClip

    path.parent.mkdir(parents=True, exist_ok=True)
    clip = ImageSequenceClip(frames, fps=fps)
    clip.write_videofile(str(path), logger=None)
    clip.close()
