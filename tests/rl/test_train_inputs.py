"""train.py's flags and input files checked where they enter, before any run folder exists
(review defects 5, 8, 9 and 15), as a user meets them through ``train.main``."""

import json
import re
from pathlib import Path

import pytest

from hexapod_env.rl import train_cli as train

TINY = """\
hexapod_env/ElSpiderBody-v0:
  n_envs: 1
  normalize: true
  policy: MlpPolicy
  n_steps: 8
  batch_size: 8
  n_epochs: 1
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [8, 8]}
"""
ENV = "hexapod_env/ElSpiderBody-v0"


@pytest.fixture
def tiny(tmp_path) -> Path:
    path = tmp_path / "tiny.yml"
    path.write_text(TINY)
    return path


def refused(run: Path, argv: list[str], match: str) -> None:
    """train.py exits with a message matching ``match`` and leaves no run folder."""
    with pytest.raises(SystemExit) as e:
        train.main(
            ["--env", ENV, "--run-dir", str(run), "--total-steps", "8", "--no-progress", *argv]
        )
    assert isinstance(e.value.code, str), e.value.code
    assert e.value.code.startswith("error: ") and re.search(match, e.value.code)
    assert not run.exists()


# --- defect 5: numeric flags ----------------------------------------------------------------


@pytest.mark.parametrize(
    "flag, value",
    [
        ("--n-envs", "-1"),
        ("--n-envs", "0"),
        ("--n-envs", "100000"),
        ("--seed", "-1"),
        ("--eval-episodes", "0"),
        ("--eval-freq", "-5"),
        ("--eval-freq", "0"),
        ("--checkpoint-freq", "-1"),
    ],
)
def test_numeric_flags_out_of_range_are_refused(tmp_path, tiny, flag, value):
    refused(
        tmp_path / "r",
        ["--hyperparams", str(tiny), flag, value],
        rf"{flag} must be an integer within \[",
    )


@pytest.mark.parametrize("value", ["0", "-3"])
def test_total_steps_out_of_range_is_refused_with_its_range(tmp_path, value):
    run = tmp_path / "r"
    with pytest.raises(SystemExit) as e:
        train.main(["--env", ENV, "--run-dir", str(run), "--total-steps", value])
    assert (
        e.value.code == f"error: --total-steps must be an integer within [1, {10**10}], got {value}"
    )
    assert not run.exists()


@pytest.mark.parametrize(
    "flag, value",
    [
        ("--num-samples", "0"),
        ("--total-steps", "0"),
        ("--seed", "-1"),
        ("--n-envs", "0"),
        ("--eval-episodes", "0"),
        ("--eval-freq", "-2"),
        ("--checkpoint-freq", "0"),
    ],
)
def test_sweep_counts_out_of_range_are_refused_with_the_run_ranges(tmp_path, flag, value):
    with pytest.raises(SystemExit) as e:
        train.main(["sweep", "--sweep-dir", str(tmp_path / "s"), flag, value])
    assert re.fullmatch(
        rf"error: {flag} must be an integer within \[\d+, \d+\], got {value}", e.value.code
    )
    assert not (tmp_path / "s").exists()


def test_n_envs_of_the_hyperparameter_file_is_checked(tmp_path):
    path = tmp_path / "nenv0.yml"
    path.write_text(TINY.replace("n_envs: 1", "n_envs: 0"))
    refused(
        tmp_path / "r",
        ["--hyperparams", str(path)],
        r"--hyperparams .*n_envs must be within \[1, 256\]",
    )


# --- defect 8: bad hyperparameter files -----------------------------------------------------


@pytest.mark.parametrize(
    "content, match",
    [
        (b"a: [\n b", "not a YAML file"),
        (bytes(range(128, 256)) * 3, "not a YAML file"),
        (b"- 1\n- 2\n", "must map env ids"),
        (b"hexapod_env/ElSpiderBody-v0: 5\n", "must map hyperparameter names"),
        (TINY.replace("n_steps: 8", "n_steps: abc").encode(), "n_steps must be int, got 'abc'"),
        (TINY.replace("gamma: 0.98", "gamma: 1.5").encode(), r"gamma must be within \[0.0, 1.0\]"),
        (TINY.replace("normalize: true", "normalize: 3").encode(), "normalize must be bool"),
        # What SB3 or torch failed on deep inside before:
        ((TINY + "  bogus_key: 1\n").encode(), r"\['bogus_key'\] are not PPO arguments"),
        (TINY.replace("[8, 8]", "[-1]").encode(), "net_arch must list layer sizes >= 1"),
        (TINY.replace("[8, 8]", "{pi: [8], vf: 8}").encode(), "net_arch must list layer"),
        (TINY.replace("MlpPolicy", "CnnPolicy").encode(), "policy must be one of .'MlpPolicy',."),
    ],
)
def test_a_bad_hyperparameter_file_is_named(tmp_path, content, match):
    path = tmp_path / "bad.yml"
    path.write_bytes(content)
    refused(tmp_path / "r", ["--hyperparams", str(path)], rf"--hyperparams {path}: .*{match}")


# --- defect 9: output folders that cannot be made -------------------------------------------


@pytest.mark.parametrize("where", ["under_a_file", "read_only"])
def test_a_folder_that_cannot_be_made_is_named(tmp_path, tiny, where):
    from hexapod_env.rl import evaluate_cli as evaluate

    if where == "under_a_file":
        (tmp_path / "afile").write_text("x")
        parent = tmp_path / "afile"
    else:
        parent = Path("/proc")  # no folder can be made there, not even by root
    refused(parent / "r", ["--hyperparams", str(tiny)], r"--run-dir .*cannot create the folder")
    for argv, flag in (
        (["sweep", "--env", ENV, "--sweep-dir", str(parent / "s")], "--sweep-dir"),
        (["--env", ENV, "--run-dir", str(parent / "r2")], "--run-dir"),
    ):
        with pytest.raises(SystemExit, match=rf"{flag} .*cannot create the folder"):
            train.main(argv)
    for argv in (
        ["compare", "--env", ENV, "--speeds", "0.1", "--slopes", "0", "--episodes", "1"],
        ["paper", "--quick"],
    ):
        with pytest.raises(SystemExit, match=r"--out .*cannot create the folder"):
            evaluate.main([*argv, "--no-progress", "--out", str(parent / "o" / "p")])
    assert not (parent / "o").exists()


def test_an_existing_out_is_refused_by_both_evaluations(tmp_path):
    """``paper`` wrote into an existing folder and failed with a raw NotADirectoryError on a
    file; ``compare`` refused both."""
    from hexapod_env.rl import evaluate_cli as evaluate

    folder, file = tmp_path / "folder", tmp_path / "file"
    folder.mkdir()
    file.write_text("not a folder\n")
    for argv in (
        ["compare", "--env", ENV, "--speeds", "0.1", "--slopes", "0", "--episodes", "1"],
        ["paper", "--quick"],
    ):
        for out in (folder, file):
            with pytest.raises(SystemExit, match=f"--out {out} exists; choose a new"):
                evaluate.main([*argv, "--no-progress", "--out", str(out)])
    assert list(folder.iterdir()) == [] and file.read_text() == "not a folder\n"


# --- defect 15: a resume into a new folder writes config.json --------------------------------


def test_a_resume_into_a_new_folder_has_config_json(tmp_path, tiny):
    first = tmp_path / "first"
    common = ["--env", ENV, "--hyperparams", str(tiny), "--total-steps", "8", "--no-progress"]
    common += ["--eval-freq", "1000", "--checkpoint-freq", "1000"]
    assert train.main([*common, "--run-dir", str(first)]) == 0
    new = tmp_path / "new"
    argv = [*common, "--run-dir", str(new), "--resume", str(first / "final" / "model.zip")]
    assert train.main(argv) == 0
    config = json.loads((new / "config.json").read_text())
    assert config["resume"] == str(first / "final" / "model.zip")
    assert not list(new.glob("config-resume-*.json"))
    # a resume into the run's own folder keeps its config.json and adds config-resume-1.json
    before = (first / "config.json").read_text()
    steps = sorted((first / "checkpoints").glob("model_*_steps.zip"))
    latest = steps[-1] if steps else first / "final" / "model.zip"
    assert train.main([*common, "--run-dir", str(first), "--resume", str(latest)]) == 0
    assert (first / "config.json").read_text() == before
    assert (first / "config-resume-1.json").is_file()


@pytest.mark.parametrize("name", ["ppo.yml", "sac.yml", "ppo_finetune.yml", "ppo_residual.yml"])
def test_every_shipped_hyperparameter_file_loads_for_each_id_it_names(name):
    import gymnasium as gym
    import yaml

    from hexapod_env.rl.training_config import HYPERPARAM_DIR, load_hyperparams

    path = HYPERPARAM_DIR / name
    ids = list(yaml.safe_load(path.read_text()))
    assert ids, f"{name} names no env id"
    algo = "sac" if name.startswith("sac") else "ppo"
    for env_id in ids:
        assert env_id in gym.registry, f"{name}: {env_id} is not registered"
        assert load_hyperparams(env_id, algo, str(path))["n_envs"] >= 1


def test_residual_scale_without_residual_of_is_refused(tmp_path, tiny):
    """It was accepted and ignored, even at 0, outside its range (0, 2]."""
    for value in ("0", "0.5"):
        argv = ["--hyperparams", str(tiny), "--residual-scale", value]
        refused(tmp_path / "r", argv, "--residual-scale needs --residual-of")
