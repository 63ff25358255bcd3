"""Evaluate policies and the pure-QP baselines over a grid of speeds and slopes.

Agents: a saved SB3 policy (with its ``vecnormalize.pkl``), the zero action under each
controller (energy, torque, pinv, pd: the paper's nominal planner, the "pure QP" baselines),
and optionally a tuned-constant baseline (the best fixed action per setting from a black-box
search on a training seed, energy QP underneath; :mod:`hexapod_env.rl.tuning`). Each agent runs N
held-out episodes per setting; results go to CSV, a Markdown table and PNG plots.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import hexapod_env  # noqa: F401  (registers the ids)
from hexapod_env.rl.episodes import HELD_OUT_SEED, ConstantAgent, Setting, run_episode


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
    seed_offset: int = 0


def run_job(job: EpisodeJob) -> dict:
    """The row of one episode job (with its ``power_trace``)."""
    seed = HELD_OUT_SEED + job.seed_offset + job.episode
    res = run_episode(
        job.env_id, job.agent, job.setting, seed, job.env_kwargs, job.max_steps, job.video
    )
    return {
        "agent": job.agent_name,
        **asdict(job.setting),
        "episode": job.episode,
        "seed": seed,
        **res,
    }


def grid_jobs(
    env_id,
    agents,
    settings,
    episodes,
    env_kwargs,
    max_steps,
    video_dir=None,
    video_agents=(),
    seed_offset=0,
) -> list[EpisodeJob]:
    """Every (agent, setting, episode); ``baseline:<c>`` agents run under controller ``c``;
    episode e walks held-out seed :data:`HELD_OUT_SEED` + ``seed_offset`` + e.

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
                job = (env_id, name, per_setting, s, e, kwargs, max_steps, video, seed_offset)
                jobs.append(EpisodeJob(*job))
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
    tune_seeds: int = 1,
    tuned: dict | None = None,
    record: dict | None = None,
    seed_offset: int = 0,
) -> list[dict]:
    """Run every agent on every setting; write CSV, Markdown and plots into ``out_dir``.

    Each finished episode is appended to ``episodes.jsonl`` at once, so an interrupted grid
    keeps what it computed; jobs that failed are listed in ``failures.json`` and in the
    Markdown table, and the other rows are still written.

    Args:
        runner: A :mod:`hexapod_env.experiments.runners` runner (default: this process). It
            must be open.
        tune_candidates: Episodes of the tuned-constant search per setting (0: none; see
            :func:`hexapod_env.rl.tuning.tune_constant`).
        tune_seeds: Training seeds each tuned-constant candidate is scored on (their mean
            CoT: the best single constant of a setting whose episodes differ).
        seed_offset: Added to every held-out seed: another offset walks another set of
            held-out episodes (for example to choose among policies on episodes that the
            final comparison does not use).
        tune_steps: Env steps of each of those episodes (None: the env's episode length;
            capped by ``max_steps``).
        tuned: Tuned constants found earlier (``{Setting: action}``, see
            :func:`hexapod_env.rl.tuning.load_tuned`), used instead of a new search.
        max_steps: Cap on env steps per episode (None: the env's own limit).
        video_agents: Agents whose episode 0 in every setting is filmed into ``videos/``.
        record: The folder's provenance
            (:func:`hexapod_env.experiments.provenance.run_record`), written as
            ``run.json`` before any job runs (default: one made here, without a command line).
    """
    from hexapod_env.experiments.runners import LocalRunner

    runner = runner or LocalRunner()
    env_kwargs = env_kwargs or {}
    names = set(agents) | ({"tuned_constant"} if tune_candidates > 0 or tuned else set())
    if set(video_agents) - names:
        raise ValueError(f"video agents {sorted(set(video_agents) - names)} not in {sorted(names)}")
    from hexapod_env.experiments.provenance import run_record, write_run_record

    out_dir.mkdir(parents=True, exist_ok=False)
    write_run_record(out_dir, record or run_record([], env_id, env_kwargs))
    agents = dict(agents)
    failures = []
    if tune_candidates > 0 and not tuned:
        from hexapod_env.rl.tuning import TuneJob, run_tune_jobs

        tjobs = [
            TuneJob(env_id, s, env_kwargs, tune_candidates, max_steps, tune_steps, tune_seeds)
            for s in settings
        ]
        actions, failed = run_tune_jobs(runner, tjobs, progress)
        failures += failed
        tuned = {s: a for s, a in zip(settings, actions, strict=True) if a is not None}
    if tuned:
        from hexapod_env.rl.tuning import save_tuned

        save_tuned(out_dir, env_id, tuned, env_kwargs, tune_seeds)
        agents["tuned_constant"] = {s: ConstantAgent(a) for s, a in tuned.items()}
    videos = (out_dir / "videos").resolve()
    extra = {"video_dir": videos, "video_agents": tuple(video_agents), "seed_offset": seed_offset}
    jobs = grid_jobs(env_id, agents, settings, episodes, env_kwargs, max_steps, **extra)
    log = (out_dir / "episodes.jsonl").open("a")

    def keep(i: int, row: dict) -> None:
        log.write(json.dumps(row) + "\n")
        log.flush()

    try:
        rows, failed = runner.map(run_job, jobs, desc="episodes", progress=progress, on_result=keep)
    finally:
        log.close()
    failures += failed
    from hexapod_env.rl.evaluation_report import summarise, write_outputs

    rows = [r for r in rows if r is not None]
    summary = summarise(rows)
    write_outputs(out_dir, env_id, rows, summary, failures, env_kwargs)
    return summary
