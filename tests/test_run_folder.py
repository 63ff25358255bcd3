"""Run folders: checkpoint order, resume refusals, the kept final model, the eval history."""

import json
import zipfile
from types import SimpleNamespace

import numpy as np
import pytest

from agents.run_folder import (
    check_resume,
    checkpoint_steps,
    keep_final,
    latest_checkpoint,
    restore_eval_history,
    saved_steps,
)


def fake_model(path, steps: int):
    """A zip with the ``data`` member SB3 writes (only ``num_timesteps`` is read)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps({"num_timesteps": steps, "other": [1, 2]}))
    return path


def test_checkpoints_are_ordered_by_steps_not_by_name(tmp_path):
    for n in (64, 512, 1024, 96):
        fake_model(tmp_path / "checkpoints" / f"model_{n}_steps.zip", n)
    (tmp_path / "checkpoints" / "model_vecnormalize_1024_steps.pkl").write_bytes(b"")
    assert checkpoint_steps(tmp_path) == [64, 96, 512, 1024]
    assert latest_checkpoint(tmp_path).name == "model_1024_steps.zip"
    assert checkpoint_steps(tmp_path / "nothing") == []
    assert latest_checkpoint(tmp_path / "x") is None


def test_resume_from_an_earlier_checkpoint_is_refused(tmp_path):
    for n in (100, 200, 300):
        fake_model(tmp_path / "checkpoints" / f"model_{n}_steps.zip", n)
    assert check_resume(tmp_path, tmp_path / "checkpoints" / "model_300_steps.zip") == 300
    with pytest.raises(ValueError, match="up to 300 steps.*model_300_steps.zip"):
        check_resume(tmp_path, tmp_path / "checkpoints" / "model_200_steps.zip")
    outside = fake_model(tmp_path / "elsewhere" / "model.zip", 250)
    with pytest.raises(ValueError, match="at 250 steps"):
        check_resume(tmp_path, outside)
    with pytest.raises(ValueError, match="no such model file"):
        check_resume(tmp_path, tmp_path / "missing.zip")
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model"):
        check_resume(tmp_path, tmp_path / "junk.zip")


def test_keep_final_moves_the_old_final_model_aside(tmp_path):
    assert keep_final(tmp_path) is None
    fake_model(tmp_path / "final" / "model.zip", 512)
    (tmp_path / "final" / "vecnormalize.pkl").write_bytes(b"stats")
    kept = keep_final(tmp_path)
    assert kept == tmp_path / "final-512" and not (tmp_path / "final").exists()
    assert (kept / "vecnormalize.pkl").read_bytes() == b"stats"
    fake_model(tmp_path / "final" / "model.zip", 512)  # the same steps again
    assert keep_final(tmp_path) == tmp_path / "final-512-1"


def callback():
    return SimpleNamespace(
        best_mean_reward=-np.inf,
        evaluations_timesteps=[],
        evaluations_results=[],
        evaluations_length=[],
        evaluations_successes=[],
    )


def test_eval_history_is_restored_with_its_best(tmp_path):
    cb = callback()
    assert restore_eval_history(cb, tmp_path, 2) == 0 and cb.best_mean_reward == -np.inf
    results = [[1.0, 3.0], [5.0, 6.0], [0.0, 1.0]]
    np.savez(
        tmp_path / "evaluations.npz",
        timesteps=[10, 20, 30],
        results=results,
        ep_lengths=[[4, 4], [4, 4], [4, 4]],
    )
    assert restore_eval_history(cb, tmp_path, 2) == 3
    assert cb.best_mean_reward == 5.5
    assert cb.evaluations_timesteps == [10, 20, 30] and cb.evaluations_results == results
    # Another number of episodes per evaluation: only the best carries over, the file is kept.
    other = callback()
    assert restore_eval_history(other, tmp_path, 4) == 0
    assert other.best_mean_reward == 5.5 and other.evaluations_timesteps == []
    assert (tmp_path / "evaluations-30.npz").is_file()
    assert not (tmp_path / "evaluations.npz").exists()


def test_saved_steps_reads_a_real_sb3_zip(tmp_path):
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=16, batch_size=8, n_epochs=1, verbose=0)
    model.learn(16)
    model.save(tmp_path / "m.zip")
    assert saved_steps(tmp_path / "m.zip") == model.num_timesteps == 16
