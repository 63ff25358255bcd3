"""A training run's folder: what a resume may write there without losing earlier results.

A resume appends to the run: its TensorBoard curve, its checkpoints, the evaluation history
(``eval/evaluations.npz``) and the best model so far (``best/best.json`` keeps its mean
reward). It is refused where it would write over the results of a later model of the run
(resuming an earlier checkpoint belongs in a new run, ``--init-from``) and for a model from
elsewhere into a run that has results; the previous ``final/`` is kept as ``final-<steps>/``.
Also where a model's VecNormalize statistics and (SAC) replay buffer are found.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np

BEST_FILE = "best.json"
"""Beside the best model: its mean eval reward and step count."""
CHECKPOINT_NAME = re.compile(r"model_(\d+)_steps\.zip")
"""CheckpointCallback's file names (``name_prefix="model"``)."""


def saved_beside(model_zip: Path, name: str, suffix: str = ".pkl") -> Path | None:
    """A file saved with a model, or None: ``<name><suffix>`` beside it (best, final and
    shipped models), else the one CheckpointCallback writes beside ``model_<N>_steps.zip``,
    ``model_<name>_<N>_steps<suffix>``."""
    model_zip = Path(model_zip)
    beside = model_zip.with_name(f"{name}{suffix}")
    if beside.is_file():
        return beside
    m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", model_zip.name)
    checkpoint = model_zip.with_name(f"{m[1]}_{name}_{m[2]}_steps{suffix}") if m else None
    return checkpoint if checkpoint is not None and checkpoint.is_file() else None


def vecnormalize_for(model_zip: Path) -> Path | None:
    """The VecNormalize statistics saved with a model, or None."""
    return saved_beside(model_zip, "vecnormalize")


def replay_buffer_for(model_zip: Path) -> Path | None:
    """The replay buffer saved with an off-policy (SAC) model, or None."""
    return saved_beside(model_zip, "replay_buffer")


def resume_statistics(model_zip: Path) -> Path:
    """Statistics to resume a normalised run with; never silently start new ones."""
    found = vecnormalize_for(model_zip)
    if found is None:
        raise ValueError(
            f"--resume {model_zip}: no vecnormalize.pkl (or checkpoint statistics) beside it; "
            "a normalised run cannot continue without its observation statistics"
        )
    return found


def run_settings(run: Path) -> tuple[str | None, dict]:
    """The env id and env kwargs the run's last (re)start was made with, from its newest
    ``config.json`` / ``config-resume-<n>.json``; (None, {}) for a folder without one."""
    run = Path(run)
    found = [(0, run / "config.json")] if (run / "config.json").is_file() else []
    n = 1
    while (run / f"config-resume-{n}.json").is_file():
        found.append((n, run / f"config-resume-{n}.json"))
        n += 1
    if not found:
        return None, {}
    config = json.loads(max(found)[1].read_text())
    return config.get("env_id"), dict(config.get("env_kwargs", {}))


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


def latest_steps(run: Path) -> int:
    """The most env steps any saved model of the run has: its checkpoints and ``final/``
    (0 for a run without either)."""
    steps = checkpoint_steps(run)
    final = Path(run) / "final" / "model.zip"
    return max([*steps, saved_steps(final) if final.is_file() else 0, 0])


def check_resume(run: Path, model_zip: Path) -> int:
    """Refuse a resume that would write over the run's results; returns the model's steps.

    A run that already has results resumes only from one of its own models, with at least
    as many steps as its latest (a checkpoint or ``final/``): from an earlier one, the new
    checkpoints would write over later ones and the curve would run back. A model from
    elsewhere (a shipped policy) resumes into a new run folder.

    Raises:
        ValueError: the model is missing or not a model, comes from elsewhere, or is behind.
    """
    run, model_zip = Path(run), Path(model_zip)
    if not model_zip.is_file():
        raise ValueError(f"--resume {model_zip}: no such model file")
    try:
        steps = saved_steps(model_zip)
        latest = latest_steps(run)
    except ValueError as e:
        raise ValueError(f"--resume: {e}") from None
    if latest and not model_zip.resolve().is_relative_to(run.resolve()):
        raise ValueError(
            f"--resume {model_zip} is not a model of {run}, which has results of its own; "
            "resume it into a new --run-dir"
        )
    if steps < latest:
        newest = latest_checkpoint(run)
        if newest is None or saved_steps(newest) < latest:
            newest = run / "final" / "model.zip"
        raise ValueError(
            f"--resume {model_zip} is at {steps} steps, but {run} has models up to {latest} "
            f"steps whose results the resumed run would overwrite; resume from {newest} or "
            "start a new run with --init-from"
        )
    return steps


def free_name(path: Path) -> Path:
    """``path``, or ``<stem>-<n><suffix>`` for the first n that does not exist yet."""
    n, free = 1, Path(path)
    while free.exists():
        free = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return free


def keep_final(run: Path) -> Path | None:
    """Move the run's ``final/`` out of the way of a resume, to ``final-<its steps>/``;
    returns the new folder (None when there was no final model)."""
    final = Path(run) / "final"
    if not (final / "model.zip").is_file():
        return None
    kept = free_name(final.with_name(f"final-{saved_steps(final / 'model.zip')}"))
    final.rename(kept)
    return kept


def restore_eval_history(callback, run: Path, n_episodes: int, resume_steps: int) -> int:
    """Load a resumed run's ``eval/evaluations.npz`` and ``best/best.json`` into an SB3
    ``EvalCallback``, so that its next save appends to the history and only a better mean
    reward than the best so far replaces ``best/``; returns the evaluations restored.

    Evaluations after ``resume_steps`` (a run stopped between an evaluation and its next
    checkpoint) are set aside in ``evaluations-after-<steps>.npz``, so the history stays in
    order. A history of another number of episodes per evaluation cannot be appended to (the
    file holds one array) and is set aside whole in ``evaluations-<last steps>.npz``.
    """
    best = Path(run) / "best" / BEST_FILE
    if best.is_file():
        callback.best_mean_reward = float(json.loads(best.read_text())["mean_reward"])
    file = Path(run) / "eval" / "evaluations.npz"
    if not file.is_file():
        return 0
    with np.load(file) as saved:
        history = {k: saved[k] for k in saved.files}
    times = history["timesteps"]
    if len(times):
        means = np.mean(history["results"], axis=1)
        callback.best_mean_reward = max(callback.best_mean_reward, float(np.max(means)))
    if history["results"].ndim != 2 or history["results"].shape[1] != n_episodes:
        last = int(times[-1]) if len(times) else 0
        file.rename(free_name(file.with_name(f"evaluations-{last}.npz")))
        return 0
    keep = times <= resume_steps
    if not keep.all():
        after = {k: v[~keep] for k, v in history.items()}
        np.savez(free_name(file.with_name(f"evaluations-after-{resume_steps}.npz")), **after)
    callback.evaluations_timesteps = [int(t) for t in times[keep]]
    callback.evaluations_results = [list(r) for r in history["results"][keep]]
    callback.evaluations_length = [list(n) for n in history["ep_lengths"][keep]]
    if "successes" in history:
        callback.evaluations_successes = [list(x) for x in history["successes"][keep]]
    return int(keep.sum())
