"""Training callbacks: per-episode energy metrics in TensorBoard; VecNormalize beside the best."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

MASS = 319.9
"""Robot mass for the CoT of logged episodes [kg] (Table 2)."""


class EnergyMetricsCallback(BaseCallback):
    """Logs, for every finished episode, energy [J], CoT, average power [W], speed error
    [m/s], falls and solver failures (means over the episodes of each rollout)."""

    def __init__(self):
        super().__init__()
        self._acc: list[dict] = []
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
                energy = info.get("episode_energy", 0.0)
                dist = info.get("episode_distance", 0.0)
                dur = max(ep["duration"], 1e-9)
                self._acc.append(
                    {
                        "energy_J": energy,
                        "cot": energy / (MASS * 9.81 * dist) if dist > 1e-6 else math.nan,
                        "average_power_W": energy / dur,
                        "speed_error": ep["speed_err"] / dur,
                        "fall": float(info.get("termination_reason", "") != ""),
                        "solver_failures": ep["failures"],
                    }
                )
                self._episode[i] = {"failures": 0, "duration": 0.0, "speed_err": 0.0}
        return True

    def _on_rollout_end(self) -> None:
        if not self._acc:
            return
        for key in self._acc[0]:
            values = np.array([a[key] for a in self._acc], dtype=float)
            finite = values[np.isfinite(values)]
            if finite.size:
                self.logger.record(f"episode/{key}", float(finite.mean()))
        self.logger.record("episode/count", len(self._acc))
        self._acc = []


class SaveVecNormalizeCallback(BaseCallback):
    """Saves the training env's VecNormalize statistics next to a new best model."""

    def __init__(self, folder: Path):
        super().__init__()
        self.folder = Path(folder)

    def _on_step(self) -> bool:
        vec = self.model.get_vec_normalize_env()
        if vec is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
            vec.save(str(self.folder / "vecnormalize.pkl"))
        return True
