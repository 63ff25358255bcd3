"""A training run's folder: what a resume may write there without losing earlier results.

A resume appends to the run: its TensorBoard curve, its checkpoints, the evaluation history
(``eval/evaluations.npz``) and the best model so far. It is refused where it would write over
checkpoints made after the one it resumes from (resuming an earlier checkpoint belongs in a
new run, ``--init-from``), and the previous ``final/`` model is kept as ``final-<steps>/``.
Also where a model's VecNormalize statistics are found.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np

CHECKPOINT_NAME = re.compile(r"model_(\d+)_steps\.zip")
"""CheckpointCallback's file names (``name_prefix="model"``)."""


def vecnormalize_for(model_zip: Path) -> Path | None:
    """The VecNormalize statistics saved with a model, or None.

    ``vecnormalize.pkl`` beside it (best, final and shipped models), else the file
    CheckpointCallback writes beside ``model_<N>_steps.zip``: ``model_vecnormalize_<N>_steps.pkl``.
    """
    model_zip = Path(model_zip)
    beside = model_zip.with_name("vecnormalize.pkl")
    if beside.exists():
        return beside
    m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", model_zip.name)
    if m:
        checkpoint = model_zip.with_name(f"{m[1]}_vecnormalize_{m[2]}_steps.pkl")
        if checkpoint.exists():
            return checkpoint
    return None


def resume_statistics(model_zip: Path) -> Path:
    """Statistics to resume a normalised run with; never silently start new ones."""
    found = vecnormalize_for(model_zip)
    if found is None:
        raise ValueError(
            f"--resume {model_zip}: no vecnormalize.pkl (or checkpoint statistics) beside it; "
            "a normalised run cannot continue without its observation statistics"
        )
    return found


def checkpoint_steps(run: Path) -> list[int]:
    """The env steps of the run's checkpoints, in increasing order."""
    folder = Path(run) / "checkpoints"
    if not folder.is_dir():
        return []
    found = (CHECKPOINT_NAME.fullmatch(p.name) for p in folder.iterdir())
    return sorted(int(m[1]) for m in found if m)


def latest_checkpoint(run: Path) -> Path | None:
    """The run's checkpoint with the most env steps (by number, not by name), or None."""
    steps = checkpoint_steps(run)
    return Path(run) / "checkpoints" / f"model_{steps[-1]}_steps.zip" if steps else None


def saved_steps(model_zip: Path) -> int:
    """The ``num_timesteps`` an SB3 model zip was saved at.

    Raises:
        ValueError: not an SB3 model zip.
    """
    try:
        with zipfile.ZipFile(model_zip) as z:
            return int(json.loads(z.read("data"))["num_timesteps"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        raise ValueError(f"{model_zip} is not a Stable-Baselines3 model zip: {e}") from None


def check_resume(run: Path, model_zip: Path) -> int:
    """Refuse a resume that would write over the run's later checkpoints; returns the
    model's env steps.

    Raises:
        ValueError: the model is missing or not a model, or the run has checkpoints past it.
    """
    if not Path(model_zip).is_file():
        raise ValueError(f"--resume {model_zip}: no such model file")
    steps = saved_steps(model_zip)
    later = [s for s in checkpoint_steps(run) if s > steps]
    if later:
        raise ValueError(
            f"--resume {model_zip} is at {steps} steps, but {run} has checkpoints up to "
            f"{later[-1]} steps that the resumed run would overwrite; resume from "
            f"{latest_checkpoint(run)} or start a new run with --init-from"
        )
    return steps


def keep_final(run: Path) -> Path | None:
    """Move the run's ``final/`` out of the way of a resume, to ``final-<its steps>/``;
    returns the new folder (None when there was no final model)."""
    final = Path(run) / "final"
    if not (final / "model.zip").is_file():
        return None
    kept = final.with_name(f"final-{saved_steps(final / 'model.zip')}")
    n = 1
    while kept.exists():  # the same steps kept before: number the copies
        kept = final.with_name(f"final-{saved_steps(final / 'model.zip')}-{n}")
        n += 1
    final.rename(kept)
    return kept


def restore_eval_history(callback, log_path: Path, n_episodes: int) -> int:
    """Load a resumed run's ``evaluations.npz`` into an SB3 ``EvalCallback``, so that its
    next save appends to the history and only a better mean reward replaces ``best/``;
    returns the number of evaluations restored.

    A history of another number of episodes per evaluation cannot be appended to (the file
    holds one array); it is kept as ``evaluations-<last steps>.npz`` and only its best mean
    reward carries over.
    """
    file = Path(log_path) / "evaluations.npz"
    if not file.is_file():
        return 0
    with np.load(file) as saved:
        timesteps, results = saved["timesteps"], saved["results"]
        lengths = saved["ep_lengths"]
        successes = saved.get("successes")
    if len(results):
        callback.best_mean_reward = float(np.max(np.mean(results, axis=1)))
    if results.ndim != 2 or results.shape[1] != n_episodes:
        last = int(timesteps[-1]) if len(timesteps) else 0
        file.rename(file.with_name(f"evaluations-{last}.npz"))
        return 0
    callback.evaluations_timesteps = [int(t) for t in timesteps]
    callback.evaluations_results = [list(r) for r in results]
    callback.evaluations_length = [list(n) for n in lengths]
    if successes is not None:
        callback.evaluations_successes = [list(s) for s in successes]
    return len(results)
