"""Evaluate policies and the pure-QP baselines over a grid of speeds and slopes.

Agents: a saved SB3 policy (with its ``vecnormalize.pkl``), the zero action under each
controller (energy, torque, pinv, pd: the paper's nominal planner, the "pure QP" baselines),
and optionally a tuned-constant baseline (the best fixed action per setting from a random
search on the training seeds, energy QP underneath). Each agent runs N held-out episodes per
setting; results go to CSV, a Markdown table and PNG plots.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import hexapod_env  # noqa: F401  (registers the ids)

HELD_OUT_SEED = 1_000_000
"""Evaluation seeds start here (training uses small seeds)."""
MASS = 319.9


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
    """A saved SB3 model with its observation normalisation (deterministic actions)."""

    def __init__(self, model_path: str | Path, vecnormalize_path: str | Path | None):
        import pickle

        from stable_baselines3 import PPO, SAC

        path = Path(model_path)
        self.model = None
        for cls in (PPO, SAC):
            try:
                self.model = cls.load(str(path), device="cpu")
                break
            except Exception:  # noqa: BLE001 - try the next algorithm class
                continue
        if self.model is None:
            raise ValueError(f"{path} is not a PPO or SAC model")
        self.norm = None
        if vecnormalize_path and Path(vecnormalize_path).exists():
            with open(vecnormalize_path, "rb") as f:
                self.norm = pickle.load(f)
            self.norm.training = False
            self.norm.norm_reward = False

    def act(self, obs):
        if self.norm is not None:
            obs = self.norm.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        return action


def run_episode(
    env_id: str, agent, setting: Setting, seed: int, env_kwargs: dict, max_steps: int | None = None
) -> dict:
    """One episode; returns CoT, average power, achieved speed, fall and solver failures."""
    env = gym.make(env_id, speed=setting.speed, slope_deg=setting.slope, **env_kwargs)
    obs, _ = env.reset(seed=seed)
    energy = distance = duration = 0.0
    failures, fell, steps, actions = 0, False, 0, []
    while True:
        action = agent.act(obs)
        actions.append(np.asarray(action, float))
        obs, _, term, trunc, info = env.step(action)
        energy += info["energy"]
        distance += info["distance"]
        duration += info["duration"]
        failures += info["solver_failures"]
        steps += 1
        if term:
            fell = True
        if term or trunc or (max_steps is not None and steps >= max_steps):
            break
    env.close()
    return {
        "cot": energy / (MASS * 9.81 * distance) if distance > 1e-6 else math.inf,
        "average_power_W": energy / duration if duration > 0 else 0.0,
        "achieved_speed": distance / duration if duration > 0 else 0.0,
        "fell": fell,
        "solver_failures": failures,
        "mean_action": np.mean(actions, axis=0).tolist(),
    }


def tune_constant(
    env_id: str, setting: Setting, env_kwargs: dict, candidates: int, seed: int = 0, steps: int = 4
) -> np.ndarray:
    """Best fixed action by random search on a training seed (minimum CoT, no fall, speed
    within 5 %); every candidate runs on the same seed, and the zero action is one of them."""
    env = gym.make(env_id)
    shape = env.action_space.shape
    env.close()
    rng = np.random.default_rng(seed)
    best, best_cot = np.zeros(shape, np.float32), math.inf
    pool = [np.zeros(shape)] + [rng.uniform(-1, 1, shape) for _ in range(candidates - 1)]
    for a in pool:
        res = run_episode(env_id, ConstantAgent(a), setting, seed, env_kwargs, steps)
        ok = not res["fell"] and abs(res["achieved_speed"] - setting.speed) <= 0.05 * setting.speed
        if ok and res["cot"] < best_cot:
            best, best_cot = np.asarray(a, np.float32), res["cot"]
    return best


def evaluate(
    env_id: str,
    agents: dict,
    settings: list[Setting],
    episodes: int,
    out_dir: Path,
    env_kwargs: dict | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run every agent on every setting; write CSV, Markdown and plots into ``out_dir``."""
    env_kwargs = env_kwargs or {}
    out_dir.mkdir(parents=True, exist_ok=False)
    rows = []
    jobs = [(name, s, e) for name in agents for s in settings for e in range(episodes)]
    for name, s, e in tqdm(jobs, desc="episodes", disable=not progress):
        agent = agents[name](s) if callable(agents[name]) else agents[name]
        kwargs = dict(env_kwargs)
        if name.startswith("baseline:"):
            kwargs["controller"] = name.split(":", 1)[1]
        res = run_episode(env_id, agent, s, HELD_OUT_SEED + e, kwargs)
        rows.append({"agent": name, **asdict(s), "episode": e, **res})
    summary = summarise(rows)
    write_outputs(out_dir, env_id, rows, summary)
    return summary


def summarise(rows: list[dict]) -> list[dict]:
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["agent"], r["speed"], r["slope"]), []).append(r)
    out = []
    for (agent, speed, slope), rs in groups.items():
        cots = [r["cot"] for r in rs if math.isfinite(r["cot"])]
        out.append(
            {
                "agent": agent,
                "speed": speed,
                "slope": slope,
                "episodes": len(rs),
                "cot": float(np.mean(cots)) if cots else math.inf,
                "average_power_W": float(np.mean([r["average_power_W"] for r in rs])),
                "achieved_speed": float(np.mean([r["achieved_speed"] for r in rs])),
                "falls": int(sum(r["fell"] for r in rs)),
                "solver_failures": int(sum(r["solver_failures"] for r in rs)),
                "mean_action": np.mean([r["mean_action"] for r in rs], axis=0).round(3).tolist(),
            }
        )
    return out


def write_outputs(out: Path, env_id: str, rows: list[dict], summary: list[dict]) -> None:
    with (out / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    cols = [
        "agent",
        "speed",
        "slope",
        "episodes",
        "cot",
        "average_power_W",
        "achieved_speed",
        "falls",
        "solver_failures",
    ]
    lines = [
        f"# Evaluation on `{env_id}`",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    for r in summary:
        lines.append(
            "| "
            + " | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols)
            + " |"
        )
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    plot_summary(out, summary)


def plot_summary(out: Path, summary: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    slopes = sorted({r["slope"] for r in summary})
    fig, axes = plt.subplots(1, len(slopes), figsize=(4.5 * len(slopes), 3.6), squeeze=False)
    for ax, slope in zip(axes[0], slopes, strict=True):
        for agent in sorted({r["agent"] for r in summary}):
            pts = sorted(
                (r["speed"], r["cot"])
                for r in summary
                if r["agent"] == agent and r["slope"] == slope
            )
            ax.plot(*zip(*pts, strict=True), marker="o", label=agent)
        ax.set(xlabel="commanded speed [m/s]", ylabel="CoT [-]", title=f"slope {slope}°")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "cot_vs_speed.png", dpi=110)
    plt.close(fig)
