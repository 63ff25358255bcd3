"""Evaluate policies and the pure-QP baselines over a grid of speeds and slopes.

Agents: a saved SB3 policy (with its ``vecnormalize.pkl``), the zero action under each
controller (energy, torque, pinv, pd: the paper's nominal planner, the "pure QP" baselines),
and optionally a tuned-constant baseline (the best fixed action per setting from a black-box
search on a training seed, energy QP underneath; :mod:`agents.tuning`). Each agent runs N
held-out episodes per setting; results go to CSV, a Markdown table and PNG plots.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import hexapod_env  # noqa: F401  (registers the ids)
from hexapod_env.energy import cost_of_transport
from hexapod_env.robot import GEOMETRY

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
    a worker process or a Ray task as two paths, not as a model.
    """

    def __init__(self, model_path: str | Path, vecnormalize_path: str | Path | None):
        self.model_path = Path(model_path)
        self.vecnormalize_path = Path(vecnormalize_path) if vecnormalize_path else None
        if not self.model_path.exists():
            raise ValueError(f"model_path {self.model_path} does not exist")
        if self.vecnormalize_path is not None and not self.vecnormalize_path.is_file():
            raise ValueError(f"vecnormalize_path {self.vecnormalize_path} does not exist")
        self.model = self.norm = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "model": None, "norm": None}

    def __repr__(self) -> str:
        return f"PolicyAgent({str(self.model_path)!r})"

    def _load(self) -> None:
        import pickle

        import torch
        from stable_baselines3 import PPO, SAC

        torch.set_num_threads(1)
        for cls in (PPO, SAC):
            try:
                self.model = cls.load(str(self.model_path), device="cpu")
                break
            except Exception:  # noqa: BLE001 - try the next algorithm class
                continue
        if self.model is None:
            raise ValueError(f"{self.model_path} is not a PPO or SAC model")
        if self.vecnormalize_path is not None:
            with open(self.vecnormalize_path, "rb") as f:
                self.norm = pickle.load(f)
            self.norm.training = False
            self.norm.norm_reward = False

    def act(self, obs):
        if self.model is None:
            self._load()
        if self.norm is not None:
            obs = self.norm.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        return action


def run_episode(
    env_id: str,
    agent,
    setting: Setting,
    seed: int,
    env_kwargs: dict,
    max_steps: int | None = None,
    video: str | Path | None = None,
) -> dict:
    """One episode: CoT, average power, achieved speed, fall and its reason, the ground's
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
    energy = distance = duration = 0.0
    failures, fell, steps, actions = 0, False, 0, []
    trace = {"time": [], "power": []}
    while True:
        action = np.asarray(agent.act(obs), float)
        actions.append(np.clip(action, -1.0, 1.0))
        obs, _, term, trunc, info = env.step(action)
        energy += info["energy"]
        distance += info["distance"]
        duration += info["duration"]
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
        "fell": fell,
        "termination_reason": info["termination_reason"],  # "" unless it fell or lost ground
        "friction": info["friction"],  # the ground's μ
        "controller_friction": info["controller_friction"],  # the μ the QPs plan with
        "solver_failures": failures,
        "mean_action": mean_action.tolist(),
        **{f"param_{r.name}": float(v) for r, v in zip(ranges, params, strict=True)},
        "power_trace": trace,
    }


def write_video(frames: list, path: Path, fps: float) -> None:
    """Frames as an MP4 (moviepy, as gymnasium's RecordVideo uses)."""
    from moviepy import ImageSequenceClip

    path.parent.mkdir(parents=True, exist_ok=True)
    clip = ImageSequenceClip(frames, fps=fps)
    clip.write_videofile(str(path), logger=None)
    clip.close()


@dataclass(frozen=True)
class EpisodeJob:
    """One held-out episode of one agent in one setting (a picklable unit of a grid)."""

    env_id: str
    agent_name: str
    agent: object
    setting: Setting
    episode: int
    env_kwargs: dict
    max_steps: int | None = None
    video: str | None = None


def run_job(job: EpisodeJob) -> dict:
    """The row of one episode job (with its ``power_trace``)."""
    res = run_episode(
        job.env_id,
        job.agent,
        job.setting,
        HELD_OUT_SEED + job.episode,
        job.env_kwargs,
        job.max_steps,
        job.video,
    )
    return {"agent": job.agent_name, **asdict(job.setting), "episode": job.episode, **res}


def grid_jobs(
    env_id, agents, settings, episodes, env_kwargs, max_steps, video_dir=None, video_agents=()
) -> list[EpisodeJob]:
    """Every (agent, setting, episode); ``baseline:<c>`` agents run under controller ``c``.

    An agent is either one object for every setting or a dict from Setting to object.
    Episode 0 of each agent in ``video_agents`` is filmed into ``video_dir`` in every setting.
    """
    jobs = []
    for name, agent in agents.items():
        kwargs = dict(env_kwargs)
        if name.startswith("baseline:"):
            kwargs["controller"] = name.split(":", 1)[1]
        for s in settings:
            if isinstance(agent, dict) and s not in agent:
                continue  # e.g. the tuned-constant search failed there (reported as such)
            per_setting = agent[s] if isinstance(agent, dict) else agent
            for e in range(episodes):
                film = video_dir is not None and e == 0 and name in video_agents
                tag = f"{name.replace(':', '-')}_v{s.speed:g}_slope{s.slope:g}.mp4"
                video = str(Path(video_dir) / tag) if film else None
                jobs.append(EpisodeJob(env_id, name, per_setting, s, e, kwargs, max_steps, video))
    return jobs


def evaluate(
    env_id: str,
    agents: dict,
    settings: list[Setting],
    episodes: int,
    out_dir: Path,
    env_kwargs: dict | None = None,
    progress: bool = True,
    runner=None,
    tune_candidates: int = 0,
    max_steps: int | None = None,
    video_agents: tuple[str, ...] = (),
    tune_steps: int | None = None,
    tuned: dict | None = None,
) -> list[dict]:
    """Run every agent on every setting; write CSV, Markdown and plots into ``out_dir``.

    Each finished episode is appended to ``episodes.jsonl`` at once, so an interrupted grid
    keeps what it computed; jobs that failed are listed in ``failures.json`` and in the
    Markdown table, and the other rows are still written.

    Args:
        runner: A :mod:`agents.runners` runner (default: this process). It must be open.
        tune_candidates: Episodes of the tuned-constant search per setting (0: none; see
            :func:`agents.tuning.tune_constant`).
        tune_steps: Env steps of each of those episodes (None: the env's episode length;
            capped by ``max_steps``).
        tuned: Tuned constants found earlier (``{Setting: action}``, see
            :func:`agents.tuning.load_tuned`), used instead of a new search.
        max_steps: Cap on env steps per episode (None: the env's own limit).
        video_agents: Agents whose episode 0 in every setting is filmed into ``videos/``.
    """
    from agents.runners import LocalRunner

    runner = runner or LocalRunner()
    env_kwargs = env_kwargs or {}
    names = set(agents) | ({"tuned_constant"} if tune_candidates > 0 or tuned else set())
    if set(video_agents) - names:
        raise ValueError(f"video agents {sorted(set(video_agents) - names)} not in {sorted(names)}")
    out_dir.mkdir(parents=True, exist_ok=False)
    agents = dict(agents)
    failures = []
    if tune_candidates > 0 and not tuned:
        from agents.tuning import TuneJob, run_tune_job

        tjobs = [
            TuneJob(env_id, s, env_kwargs, tune_candidates, max_steps, tune_steps) for s in settings
        ]
        actions, failed = runner.map(run_tune_job, tjobs, desc="tuning", progress=progress)
        failures += failed
        tuned = {s: a for s, a in zip(settings, actions, strict=True) if a is not None}
    if tuned:
        from agents.tuning import save_tuned

        save_tuned(out_dir, env_id, tuned)
        agents["tuned_constant"] = {s: ConstantAgent(a) for s, a in tuned.items()}
    videos = (out_dir / "videos").resolve()
    jobs = grid_jobs(
        env_id, agents, settings, episodes, env_kwargs, max_steps, videos, tuple(video_agents)
    )
    log = (out_dir / "episodes.jsonl").open("a")

    def keep(i: int, row: dict) -> None:
        log.write(json.dumps(row) + "\n")
        log.flush()

    try:
        rows, failed = runner.map(run_job, jobs, desc="episodes", progress=progress, on_result=keep)
    finally:
        log.close()
    failures += failed
    from agents.evaluation_report import summarise, write_outputs

    rows = [r for r in rows if r is not None]
    summary = summarise(rows)
    write_outputs(out_dir, env_id, rows, summary, failures)
    return summary
