"""Behaviour cloning of the scheduled constant: a PPO policy's warm start at the tuned actions.

PPO from random weights can miss a region of the action box that a black-box search finds
(the body env's tall stance with long, low steps at 0.1 m/s). :func:`clone_schedule` starts
the policy there instead: it walks the training envs with the
:class:`~hexapod_env.rl.scheduled.ScheduledAgent`'s actions plus Gaussian noise of the std
PPO will explore with (so that the data covers the states PPO's samples reach, and the
labels say how to get back), then fits

- the policy's action mean to the scheduled (noise-free) action, by mean squared error;
- the value function to the discounted returns of the normalised rewards PPO will see,
  with the value of the last state added where an episode was cut by its time limit;

and sets the policy's log std. The env's VecNormalize statistics are updated by the walk, as
PPO's first rollouts would update them.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from hexapod_env.envs.task import observed
from hexapod_env.rl.scheduled import ScheduledAgent

CLONE_STEPS = 3000
"""Adam steps of each fit [-] (about 75 passes over the 10k steps of 32 body-env episodes)."""
CLONE_BATCH = 256
"""Samples per gradient step [-]."""
CLONE_LEARNING_RATE = 1e-3
"""Adam's learning rate of the fit [-]."""


@dataclass(frozen=True)
class CloneReport:
    """What a cloning did (saved as the run's ``clone.json``).

    Attributes:
        source: The tuned-constants file cloned.
        episodes: Complete episodes walked [-]. env_steps: Env steps walked [-].
        noise_std: Std of the Gaussian noise on the walked actions [-].
        falls: Episodes that ended by termination [-].
        action_rmse: Root mean squared error of the fitted action mean against the scheduled
            action, over the data [-] (action units).
        value_rmse: Root mean squared error of the fitted value against its targets [-].
        log_std: The policy's log std afterwards [-].
        wall_s: Wall time of the walk and the fit [s].
    """

    source: str
    episodes: int
    env_steps: int
    noise_std: float
    falls: int
    action_rmse: float
    value_rmse: float
    log_std: float
    wall_s: float

    def as_dict(self) -> dict:
        return asdict(self)


def clone_schedule(
    model, venv, agent: ScheduledAgent, episodes: int, log_std: float, seed: int, progress=None
) -> CloneReport:
    """Fit ``model``'s policy (an SB3 PPO) to ``agent`` on ``venv`` (the training VecNormalize).

    Args:
        episodes: Complete episodes to walk (over all envs) [-], >= 1.
        log_std: The policy's log std afterwards; the walk's noise std is exp(log_std) [-].
        seed: Seed of the noise and of the fit's shuffles.
        progress: Called with the number of env steps after each vector step, or None.
    """
    import torch

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    noise = math.exp(log_std)
    data = _walk(venv, agent, episodes, noise, rng, progress)
    walked = len(data["obs"])
    raw, target = _relabelled(agent, data["obs"], data["action"], rng)
    obs = torch.as_tensor(_normalised(venv, raw), dtype=torch.float32)
    target = torch.as_tensor(target, dtype=torch.float32)
    rewards = venv.normalize_reward(data["reward"]) if _normalises(venv) else data["reward"]
    last = torch.as_tensor(_normalised(venv, data["last_obs"]), dtype=torch.float32)
    policy = model.policy
    tail = np.zeros(len(last))  # first fit: the cut episodes' tails count as nothing
    for _ in range(2):  # then bootstrap them with the value fitted so far
        returns = _returns(rewards, data["end"], data["cut"], tail, float(model.gamma))
        value_rmse = _fit(policy, obs, target, torch.as_tensor(returns, dtype=torch.float32), rng)
        with torch.no_grad():
            tail = policy.predict_values(last).numpy()[:, 0]
    policy.log_std.data.fill_(log_std)
    with torch.no_grad():
        mean = policy.get_distribution(obs[:walked]).distribution.mean
    return CloneReport(
        source=agent.table.source,
        episodes=int(data["episodes"]),
        env_steps=walked,
        noise_std=noise,
        falls=int(data["falls"]),
        action_rmse=float(torch.sqrt(torch.mean((mean - target[:walked]) ** 2))),
        value_rmse=value_rmse,
        log_std=log_std,
        wall_s=time.perf_counter() - start,
    )


def _relabelled(agent: ScheduledAgent, obs: np.ndarray, actions: np.ndarray, rng):
    """The walked observations and their scheduled actions, followed by a copy of them with
    the commanded speed and slope entries redrawn uniformly over the table's grid and
    relabelled: the table's action depends on those two entries only, so the copy teaches the
    network the whole schedule, not only at the commands the walk happened to draw."""
    table, structure = agent.table, agent.structure
    copy = obs.copy()
    speeds = rng.uniform(table.speeds[0], table.speeds[-1], len(obs))
    slopes = rng.uniform(table.slopes[0], table.slopes[-1], len(obs))
    for row, v, a in zip(copy, speeds, slopes, strict=True):
        observed(row, structure, "commanded_speed")[0] = v
        observed(row, structure, "slope")[0] = math.radians(a)
    labels = np.array([agent.act(row) for row in copy], dtype=np.float32)
    return np.concatenate([obs, copy]), np.concatenate([actions, labels])


def _walk(venv, agent, episodes, noise, rng, progress) -> dict:
    """Walk until ``episodes`` episodes have ended; per env step: the raw observation, the
    scheduled action, the raw reward, whether the env's episode ended there and whether it
    was cut by the time limit, and (for the cut ends) the raw last observation."""
    n = venv.num_envs
    obs_raw = _current(venv, venv.reset())
    per_env = [{"obs": [], "action": [], "reward": [], "end": [], "cut": []} for _ in range(n)]
    last = [[] for _ in range(n)]
    done_episodes = falls = steps = 0
    low, high = venv.action_space.low, venv.action_space.high
    while done_episodes < episodes:
        actions = np.array([agent.act(o) for o in obs_raw], dtype=np.float32)
        walked = np.clip(actions + noise * rng.standard_normal(actions.shape), low, high)
        obs, rewards, dones, infos = venv.step(walked.astype(np.float32))
        if _normalises(venv):
            rewards = venv.get_original_reward()
        for i in range(n):
            cut = bool(dones[i] and infos[i].get("TimeLimit.truncated", False))
            rec = per_env[i]
            rec["obs"].append(obs_raw[i])
            rec["action"].append(actions[i])
            rec["reward"].append(float(rewards[i]))
            rec["end"].append(bool(dones[i]))
            rec["cut"].append(cut)
            if cut:
                last[i].append(_raw(venv, infos[i]["terminal_observation"]))
            if dones[i]:
                done_episodes += 1
                falls += int(not cut)
        obs_raw = _current(venv, obs)
        steps += n
        if progress is not None:
            progress(steps)
    for i in range(n):  # an episode still running is cut where the walk stopped
        if per_env[i]["end"] and not per_env[i]["end"][-1]:
            per_env[i]["end"][-1] = per_env[i]["cut"][-1] = True
            last[i].append(obs_raw[i])
    join = {k: np.concatenate([np.asarray(r[k]) for r in per_env]) for k in per_env[0]}
    tails = [o for rows in last for o in rows]
    join["last_obs"] = np.asarray(tails, dtype=np.float32).reshape(-1, len(obs_raw[0]))
    return {**join, "episodes": done_episodes, "falls": falls}


def _normalises(venv) -> bool:
    from stable_baselines3.common.vec_env import VecNormalize

    return isinstance(venv, VecNormalize)


def _current(venv, obs) -> np.ndarray:
    """The envs' own observations behind ``obs``, what ``venv`` returned last."""
    return venv.get_original_obs() if _normalises(venv) else np.asarray(obs)


def _raw(venv, obs) -> np.ndarray:
    """An episode's ``terminal_observation`` as the env gave it (VecNormalize hands it out
    normalised, and clipped at its ``clip_obs`` standard deviations)."""
    return venv.unnormalize_obs(obs) if _normalises(venv) else np.asarray(obs)


def _normalised(venv, obs) -> np.ndarray:
    """Raw observations as the policy sees them, with ``venv``'s statistics now."""
    return venv.normalize_obs(obs) if _normalises(venv) else np.asarray(obs)


def _returns(rewards, end, cut, tail_values, gamma: float) -> np.ndarray:
    """Discounted returns per step, run backwards over each env's segments: an episode that
    ended by termination adds nothing after its end; one cut by the time limit adds its
    last state's value (``tail_values``, one per cut end, in order)."""
    out = np.zeros(len(rewards))
    tails = iter(tail_values[::-1])
    g = 0.0
    for k in range(len(rewards) - 1, -1, -1):
        if end[k]:
            g = gamma * next(tails) if cut[k] else 0.0
        g = rewards[k] + g
        out[k] = g
    return out


def _fit(policy, obs, target, returns, rng) -> float:
    """:data:`CLONE_STEPS` Adam steps on the squared errors of the action mean (all of
    ``obs``) and of the value (the first ``len(returns)`` observations, the walked ones),
    over shuffled minibatches; returns the value's RMSE."""
    import torch

    optimiser = torch.optim.Adam(policy.parameters(), lr=CLONE_LEARNING_RATE)
    n, walked, done = len(obs), len(returns), 0
    while done < CLONE_STEPS:
        for batch in torch.as_tensor(rng.permutation(n)).split(CLONE_BATCH):
            mean = policy.get_distribution(obs[batch]).distribution.mean
            loss = torch.mean((mean - target[batch]) ** 2)
            own = batch[batch < walked]
            if len(own):
                values = policy.predict_values(obs[own])[:, 0]
                loss = loss + torch.mean((values - returns[own]) ** 2)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            done += 1
            if done == CLONE_STEPS:
                break
    with torch.no_grad():
        values = policy.predict_values(obs[:walked])[:, 0]
        return float(torch.sqrt(torch.mean((values - returns) ** 2)))
