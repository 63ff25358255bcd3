"""Run folders: checkpoint order, resume refusals, the kept final model, the eval history."""

import json
import zipfile
from types import SimpleNamespace

import numpy as np
import pytest

from hexapod_env.rl.run_folder import (
    BEST_FILE,
    check_resume,
    checkpoint_steps,
    free_name,
    keep_final,
    latest_checkpoint,
    latest_steps,
    restore_eval_history,
    run_settings,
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


def test_resume_from_an_earlier_model_is_refused(tmp_path):
    for n in (100, 200, 300):
        fake_model(tmp_path / "checkpoints" / f"model_{n}_steps.zip", n)
    assert check_resume(tmp_path, tmp_path / "checkpoints" / "model_300_steps.zip") == 300
    with pytest.raises(ValueError, match="up to 300 steps.*model_300_steps.zip"):
        check_resume(tmp_path, tmp_path / "checkpoints" / "model_200_steps.zip")
    # A final model past the last checkpoint is the one to resume from.
    fake_model(tmp_path / "final" / "model.zip", 320)
    assert latest_steps(tmp_path) == 320
    with pytest.raises(ValueError, match=r"up to 320 steps.*final/model.zip"):
        check_resume(tmp_path, tmp_path / "checkpoints" / "model_300_steps.zip")
    assert check_resume(tmp_path, tmp_path / "final" / "model.zip") == 320
    with pytest.raises(ValueError, match="no such model file"):
        check_resume(tmp_path, tmp_path / "missing.zip")
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="--resume: .*not a Stable-Baselines3 model"):
        check_resume(tmp_path, tmp_path / "junk.zip")


def test_a_model_from_elsewhere_resumes_only_into_a_run_without_results(tmp_path):
    outside = fake_model(tmp_path / "shipped" / "model.zip", 5000)
    assert check_resume(tmp_path / "new-run", outside) == 5000
    fake_model(tmp_path / "run" / "checkpoints" / "model_100_steps.zip", 100)
    with pytest.raises(ValueError, match="not a model of .*new --run-dir"):
        check_resume(tmp_path / "run", outside)


def test_keep_final_moves_the_old_final_model_aside(tmp_path):
    assert keep_final(tmp_path) is None
    fake_model(tmp_path / "final" / "model.zip", 512)
    (tmp_path / "final" / "vecnormalize.pkl").write_bytes(b"stats")
    kept = keep_final(tmp_path)
    assert kept == tmp_path / "final-512" and not (tmp_path / "final").exists()
    assert (kept / "vecnormalize.pkl").read_bytes() == b"stats"
    fake_model(tmp_path / "final" / "model.zip", 512)  # the same steps again
    assert keep_final(tmp_path) == tmp_path / "final-512-1"
    assert free_name(tmp_path / "final-512") == tmp_path / "final-512-2"


def callback():
    return SimpleNamespace(
        best_mean_reward=-np.inf,
        evaluations_timesteps=[],
        evaluations_results=[],
        evaluations_length=[],
        evaluations_successes=[],
    )


def history(run, timesteps, results):
    (run / "eval").mkdir(parents=True, exist_ok=True)
    lengths = [[4] * len(r) for r in results]
    file = run / "eval" / "evaluations.npz"
    np.savez(file, timesteps=timesteps, results=results, ep_lengths=lengths)


def test_eval_history_is_restored_with_its_best(tmp_path):
    cb = callback()
    assert restore_eval_history(cb, tmp_path, 2, 100) == 0 and cb.best_mean_reward == -np.inf
    results = [[1.0, 3.0], [5.0, 6.0], [0.0, 1.0]]
    history(tmp_path, [10, 20, 30], results)
    assert restore_eval_history(cb, tmp_path, 2, 30) == 3
    assert cb.best_mean_reward == 5.5
    assert cb.evaluations_timesteps == [10, 20, 30] and cb.evaluations_results == results
    # best.json keeps a best that the history no longer shows.
    (tmp_path / "best").mkdir()
    (tmp_path / "best" / BEST_FILE).write_text(json.dumps({"mean_reward": 9.0, "steps": 5}))
    again = callback()
    assert restore_eval_history(again, tmp_path, 2, 30) == 3
    assert again.best_mean_reward == 9.0


def test_evaluations_after_the_resumed_model_are_set_aside(tmp_path):
    history(tmp_path, [10, 20, 30], [[1.0], [2.0], [3.0]])
    cb = callback()
    assert restore_eval_history(cb, tmp_path, 1, 20) == 2
    assert cb.evaluations_timesteps == [10, 20]
    aside = np.load(tmp_path / "eval" / "evaluations-after-20.npz")
    assert aside["timesteps"].tolist() == [30] and aside["results"].tolist() == [[3.0]]
    assert cb.best_mean_reward == 3.0  # the best stays the best of all, for best/'s sake


def test_a_history_of_other_episode_counts_is_kept_aside_never_overwritten(tmp_path):
    history(tmp_path, [10, 30], [[1.0, 2.0], [5.0, 6.0]])
    other = callback()
    assert restore_eval_history(other, tmp_path, 4, 30) == 0
    assert other.best_mean_reward == 5.5 and other.evaluations_timesteps == []
    assert (tmp_path / "eval" / "evaluations-30.npz").is_file()
    history(tmp_path, [10, 30], [[0.0], [1.0]])  # a second history ending at 30 steps
    assert restore_eval_history(callback(), tmp_path, 4, 30) == 0
    assert (tmp_path / "eval" / "evaluations-30.npz").is_file()
    assert (tmp_path / "eval" / "evaluations-30-1.npz").is_file()


def test_saved_steps_reads_a_real_sb3_zip(tmp_path):
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=16, batch_size=8, n_epochs=1, verbose=0)
    model.learn(16)
    model.save(tmp_path / "m.zip")
    assert saved_steps(tmp_path / "m.zip") == model.num_timesteps == 16


def test_run_settings_are_the_newest_configs(tmp_path):
    assert run_settings(tmp_path) == (None, {})
    (tmp_path / "config.json").write_text(json.dumps({"env_id": "a", "env_kwargs": {"x": 1}}))
    assert run_settings(tmp_path) == ("a", {"x": 1})
    (tmp_path / "config-resume-1.json").write_text(json.dumps({"env_id": "a", "env_kwargs": {}}))
    (tmp_path / "config-resume-2.json").write_text(
        json.dumps({"env_id": "a", "env_kwargs": {"x": 2}})
    )
    assert run_settings(tmp_path) == ("a", {"x": 2})
