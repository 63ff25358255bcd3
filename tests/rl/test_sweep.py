"""Sweep configuration: search-space YAML, its checks and the Tune objects (no trials run)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from hexapod_env.rl import train_cli as train
from hexapod_env.rl.sweep import SPACE_FILE, load_space, to_tune, trial_metrics

GAIT = "hexapod_env/ElSpiderGait-v0"


def write_space(tmp_path, space):
    path = tmp_path / "space.yml"
    path.write_text(yaml.safe_dump({GAIT: {"ppo": space}}))
    return str(path)


@pytest.mark.parametrize("env_id", [GAIT, "hexapod_env/ElSpiderBody-v0"])
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_shipped_space_has_every_env_and_algo(env_id, algo):
    space = load_space(env_id, algo)
    assert "seed" in space and to_tune(space)


def test_samplers_become_tune_objects(tmp_path):
    from ray.tune.search.sample import Categorical, Float

    space = {
        "seed": {"grid": [0, 1]},
        "gamma": {"choice": [0.9, 0.99]},
        "learning_rate": {"loguniform": [1e-4, 1e-3]},
        "n_epochs": 5,
    }
    tuned = to_tune(load_space(GAIT, "ppo", write_space(tmp_path, space)))
    assert tuned["seed"] == {"grid_search": [0, 1]}
    assert isinstance(tuned["gamma"], Categorical) and isinstance(tuned["learning_rate"], Float)
    assert tuned["n_epochs"] == 5


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"grid": []}, "non-empty"),
        ({"uniform": [1.0, 0.5]}, "low < high"),
        ({"loguniform": [1e-4]}, "low < high"),
    ],
)
def test_bad_sampler_specs_name_the_key(tmp_path, spec, match):
    with pytest.raises(ValueError, match=f"'learning_rate'.*{match}"):
        load_space(GAIT, "ppo", write_space(tmp_path, {"learning_rate": spec}))


def test_missing_space_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="no sac search space"):
        load_space(GAIT, "sac", write_space(tmp_path, {"seed": 0}))
    assert SPACE_FILE.exists()


def test_sweep_cli_refuses_bad_input_before_starting_ray(tmp_path):
    existing = tmp_path / "sweep"
    existing.mkdir()
    (existing / "keep.txt").write_text("earlier results")
    with pytest.raises(SystemExit, match="exists"):
        train.main(["sweep", "--env", GAIT, "--sweep-dir", str(existing)])
    assert (existing / "keep.txt").read_text() == "earlier results"
    with pytest.raises(SystemExit, match="unknown env id"):
        train.main(["sweep", "--env", "hexapod_env/Nope-v0", "--sweep-dir", str(tmp_path / "a")])
    with pytest.raises(SystemExit, match="num-samples"):
        train.main(["sweep", "--sweep-dir", str(tmp_path / "b"), "--num-samples", "0"])


def test_trial_metrics_from_eval_file(tmp_path):
    assert trial_metrics(tmp_path)["evaluations"] == 0
    (tmp_path / "eval").mkdir()
    results = np.array([[1.0, 3.0], [5.0, 7.0], [0.0, 2.0]])
    np.savez(tmp_path / "eval" / "evaluations.npz", timesteps=[8, 16, 24], results=results)
    m = trial_metrics(tmp_path)
    assert m["eval_reward_best"] == 6.0 and m["eval_reward_last"] == 1.0 and m["timesteps"] == 24
