"""Training callbacks: per-episode energy metrics in TensorBoard; VecNormalize beside the best;
checkpoints with their statistics as ``.npz`` too; a clean stop on a signal."""

from __future__ import annotations

import json
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

from hexapod_env.energy import cost_of_transport
from hexapod_env.model.robot import GEOMETRY
from hexapod_env.rl.model_files import save_npz_beside
from hexapod_env.rl.run_folder import BEST_FILE

MASS = GEOMETRY.total_mass
"""Robot mass for the CoT of logged episodes [kg] (Table 2)."""


class EnergyMetricsCallback(BaseCallback):
    """Logs, for every finished episode, energy [J], CoT, average power [W], speed error
    [m/s], falls and solver failures: under ``episode/``, the means over the episodes that
    finished since the logger last wrote (after each PPO rollout, each evaluation, and
    for SAC every ``log_interval`` episodes),
    and ``episode/count``. A CoT without forward progress (infinite) is left out of its
    mean and counted in ``episode/no_progress``."""

    def __init__(self):
        super().__init__()
        self._episode: dict[int, dict] = {}

    def _on_step(self) -> bool:
        for i, (info, done) in enumerate(
            zip(self.locals["infos"], self.locals["dones"], strict=True)
        ):
            ep = self._episode.setdefault(i, {"failures": 0, "duration": 0.0, "speed_err": 0.0})
            ep["failures"] += info.get("solver_failures", 0)
            dt = info.get("duration", 0.0)
            ep["duration"] += dt
            ep["speed_err"] += abs(info.get("speed", 0.0) - info.get("commanded_speed", 0.0)) * dt
            if done:
                self._record(info, ep)
                self._episode[i] = {"failures": 0, "duration": 0.0, "speed_err": 0.0}
        return True

    def _record(self, info: dict, ep: dict) -> None:
        energy = info.get("episode_energy", 0.0)
        dur = max(ep["duration"], 1e-9)
        cot = cost_of_transport(energy, MASS, info.get("episode_distance", 0.0))
        metrics = {
            "energy_J": energy,
            "average_power_W": energy / dur,
            "speed_error": ep["speed_err"] / dur,
            "fall": float(info.get("termination_reason", "") != ""),
            "solver_failures": ep["failures"],
            "no_progress": float(cot == float("inf")),
        }
        if cot != float("inf"):
            metrics["cot"] = cot
        log = self.logger
        for key, value in metrics.items():
            log.record_mean(f"episode/{key}", float(value))  # averaged until the next dump
        log.record("episode/count", log.name_to_count["episode/energy_J"])


class SameEpisodesEvalCallback(EvalCallback):
    """SB3's EvalCallback, with the eval env re-seeded with ``seed`` before each evaluation,
    so that every evaluation walks the same episodes (the same courses, robots and command
    steps of a randomised task) and ``best/`` is chosen by the policy, not by its luck of the
    draw. Keyword arguments are EvalCallback's."""

    def __init__(self, eval_env, seed: int, **kwargs):
        super().__init__(eval_env, **kwargs)
        self.seed = int(seed)

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.seed)  # taken at the evaluation's first reset
        return super()._on_step()


class SaveBestStateCallback(BaseCallback):
    """Saves, next to a new best model, the training env's VecNormalize statistics and
    ``best.json``: the best mean eval reward [-] and the env steps it was reached at, which
    a resume reads back so that only a better model replaces it."""

    def __init__(self, folder: Path):
        super().__init__()
        self.folder = Path(folder)

    def _on_step(self) -> bool:
        self.folder.mkdir(parents=True, exist_ok=True)
        vec = self.model.get_vec_normalize_env()
        if vec is not None:
            vec.save(str(self.folder / "vecnormalize.pkl"))
            save_npz_beside(vec, self.folder / "vecnormalize.pkl")
        best = {"mean_reward": float(self.parent.best_mean_reward), "steps": self.num_timesteps}
        (self.folder / BEST_FILE).write_text(json.dumps(best))
        return True


class CheckpointWithNpzCallback(CheckpointCallback):
    """SB3's CheckpointCallback (model, ``vecnormalize`` pickle, SAC replay buffer), plus the
    statistics as ``model_vecnormalize_<N>_steps.npz``, which evaluation reads without
    unpickling; ``save_now`` writes a checkpoint at the current step (after an interrupt)."""

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            self.save_now()
        return True

    def save_now(self) -> str:
        """Save a checkpoint at ``num_timesteps``; returns the model zip's path."""
        model_path = self._checkpoint_path(extension="zip")
        self.model.save(model_path)
        if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
            self.model.save_replay_buffer(self._checkpoint_path("replay_buffer_", extension="pkl"))
        vec = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and vec is not None:
            pkl = self._checkpoint_path("vecnormalize_", extension="pkl")
            vec.save(pkl)
            save_npz_beside(vec, pkl)
        return model_path


class StopOnSignalCallback(BaseCallback):
    """Ends ``learn`` at the next env step once ``received`` (a list that a signal handler
    appends the signal number to) is not empty."""

    def __init__(self, received: list[int]):
        super().__init__()
        self.received = received

    def _on_step(self) -> bool:
        return not self.received
