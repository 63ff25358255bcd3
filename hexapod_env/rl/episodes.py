"""One episode of an agent in one setting: the plain agents (zero action, a constant; a saved
policy is :class:`hexapod_env.rl.policy_agent.PolicyAgent`), the setting, the episode's
metrics and its video. The evaluation grids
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
