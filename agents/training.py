"""Stable-Baselines3 training on the ElSpider environments (driven by ``train.py``).

One folder per run: ``config.json`` (the command line and every setting), ``checkpoints/``
(model + ``vecnormalize.pkl`` at each checkpoint), ``best/`` (best model on a held-out eval
env, with its ``vecnormalize.pkl``), ``final/`` and TensorBoard logs under ``tb/`` with the
energy metrics of every episode (energy, CoT, average power, speed error, falls, solver
failures), not only the reward.
"""

from __future__ import annotations

import json
import math
import pickle
import shutil
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

import hexapod_env  # noqa: F401  (registers the environments)
from agents.run_folder import (
    check_resume,
    keep_final,
    replay_buffer_for,
    restore_eval_history,
    resume_statistics,
    vecnormalize_for,
)

ALGOS = ("ppo", "sac")
HYPERPARAM_DIR = Path(__file__).resolve().parent / "hyperparams"
REQUIRED_KEYS = {
    "ppo": (
        "n_envs",
        "normalize",
        "policy",
        "n_steps",
        "batch_size",
        "n_epochs",
        "gamma",
        "gae_lambda",
        "learning_rate",
        "clip_range",
        "ent_coef",
        "policy_kwargs",
    ),
    "sac": (
        "n_envs",
        "normalize",
        "policy",
        "learning_rate",
        "buffer_size",
        "batch_size",
        "learning_starts",
        "gamma",
        "tau",
        "train_freq",
        "gradient_steps",
        "policy_kwargs",
    ),
}
EVAL_SEED_OFFSET = 10_000
"""Eval env seeds start here, away from the training seeds."""


@dataclass
class TrainConfig:
    """Everything a training run needs (saved as the run's config.json).

    Attributes:
        env_id: Registered environment id. algo: "ppo" or "sac".
        run_dir: Folder of this run (must not exist unless resuming).
        total_steps: Environment steps to train for. seed: Base seed.
        n_envs: Parallel environments (None: from the hyperparameters).
        env_kwargs: Keyword arguments of the environment.
        hyperparams: Algorithm hyperparameters (loaded from YAML when empty).
        eval_freq: Env steps between evaluations. eval_episodes: Episodes per evaluation.
        checkpoint_freq: Env steps between checkpoints.
        resume: Checkpoint zip to continue from ("" for a fresh run).
        init_from: Model zip whose weights (and observation statistics) start a new run,
            a warm start on this run's env id and hyperparameters ("" for random weights).
        init_log_std: With ``init_from`` (PPO): set the policy's log standard deviation to
            this value [-] after loading the weights, so that fine-tuning explores again
            (a warm start otherwise keeps the source's, which PPO has shrunk; the
            ``log_std_init`` hyperparameter applies to fresh weights only). None keeps it.
        progress: Show a progress bar.
    """

    env_id: str
    algo: str = "ppo"
    run_dir: str = ""
    total_steps: int = 20_000
    seed: int = 0
    n_envs: int | None = None
    env_kwargs: dict = field(default_factory=dict)
    hyperparams: dict = field(default_factory=dict)
    eval_freq: int = 2_000
    eval_episodes: int = 4
    checkpoint_freq: int = 2_000
    resume: str = ""
    init_from: str = ""
    init_log_std: float | None = None
    progress: bool = True


def load_hyperparams(env_id: str, algo: str, path: str | None = None) -> dict:
    """Hyperparameters of ``algo`` for ``env_id`` from YAML, checking every required key.

    Raises:
        ValueError: unknown algorithm, env id missing from the file, or a missing key.
    """
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    file = Path(path) if path else HYPERPARAM_DIR / f"{algo}.yml"
    if not file.is_file():
        raise ValueError(f"--hyperparams {file}: the hyperparameter file does not exist")
    table = yaml.safe_load(file.read_text()) or {}
    if env_id not in table:
        raise ValueError(f"no hyperparameters for env id {env_id!r} in {file}")
    params = dict(table[env_id])
    missing = [k for k in REQUIRED_KEYS[algo] if k not in params]
    if missing:
        raise ValueError(f"hyperparameters for {env_id!r} in {file} lack keys {missing}")
    return params


LOG_STD_RANGE = (-5.0, 1.0)
"""Allowed ``init_log_std`` [-]: standard deviations of about 0.007 to 2.7 on the [-1, 1] box."""


def check_init_log_std(cfg: TrainConfig) -> None:
    """Raise ValueError for an ``init_log_std`` without a PPO warm start or out of range."""
    value = cfg.init_log_std
    if value is None:
        return
    if not cfg.init_from or cfg.algo != "ppo":
        raise ValueError("--init-log-std needs --init-from and --algo ppo")
    lo, hi = LOG_STD_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"--init-log-std must be within [{lo}, {hi}], got {value!r}")


def check_env_id(env_id: str) -> None:
    """Raise ValueError for an id that is not registered."""
    import gymnasium as gym

    if env_id not in gym.registry:
        ours = [k for k in gym.registry if k.startswith("hexapod_env/")]
        raise ValueError(f"unknown env id {env_id!r}; registered here: {ours}")


def check_env_kwargs(env_id: str, env_kwargs: dict) -> None:
    """Make the env once with ``env_kwargs``, so that a bad keyword or value is reported as
    such before any run folder or worker process exists.

    Raises:
        ValueError: the env refuses the keyword arguments (its message names the parameter).
    """
    import gymnasium as gym

    steps = env_kwargs.get("max_episode_steps")
    if steps is not None and (not isinstance(steps, int) or steps < 1):
        raise ValueError(f"--env-kwargs: max_episode_steps must be an integer >= 1, got {steps!r}")
    try:
        env = gym.make(env_id, **env_kwargs)
    except Exception as e:  # noqa: BLE001 - whatever the env raises, say it here, before a run
        msg = f"--env-kwargs {json.dumps(env_kwargs)} for {env_id}: {type(e).__name__}: {e}"
        raise ValueError(msg) from None
    env.close()


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict, subproc: bool):
    """A Monitor-wrapped VecEnv (SubprocVecEnv when ``subproc`` and n_envs > 1)."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cls = SubprocVecEnv if subproc and n_envs > 1 else DummyVecEnv
    # "module:id" makes every worker process import the package, which registers the ids.
    full_id = env_id if ":" in env_id else f"hexapod_env:{env_id}"
    return sb3_make(full_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls)


def build_model(cfg: TrainConfig, env, tb_dir: Path):
    from stable_baselines3 import PPO, SAC

    params = {k: v for k, v in cfg.hyperparams.items() if k not in ("n_envs", "normalize")}
    cls = PPO if cfg.algo == "ppo" else SAC
    if cfg.resume:
        model = cls.load(cfg.resume, env=env, tensorboard_log=str(tb_dir))
        buffer = replay_buffer_for(Path(cfg.resume)) if cfg.algo == "sac" else None
        if buffer is not None:  # else SAC goes on learning from an empty buffer
            model.load_replay_buffer(str(buffer))
        return model
    model = cls(env=env, seed=cfg.seed, tensorboard_log=str(tb_dir), verbose=0, **params)
    if cfg.init_from:
        try:
            model.set_parameters(cfg.init_from, exact_match=True)
        except (RuntimeError, ValueError) as e:  # other net shape or spaces
            msg = f"--init-from {cfg.init_from}: weights do not fit this run: {e}"
            raise ValueError(msg) from e
        if cfg.init_log_std is not None:
            model.policy.log_std.data.fill_(cfg.init_log_std)
    return model


def warm_start_statistics(venv, model_zip: Path):
    """Copy the observation statistics saved with ``model_zip`` into a new VecNormalize.

    Raises:
        ValueError: no statistics beside the model, or observations of another shape.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    found = vecnormalize_for(model_zip)
    if found is None:
        raise ValueError(f"--init-from {model_zip}: no vecnormalize.pkl (or checkpoint statistics)")
    with open(found, "rb") as f:
        saved = pickle.load(f)
    if not isinstance(saved, VecNormalize) or saved.obs_rms.mean.shape != venv.obs_rms.mean.shape:
        raise ValueError(f"--init-from {model_zip}: its statistics {found} do not fit this env")
    venv.obs_rms = saved.obs_rms
    venv.ret_rms = saved.ret_rms
    return venv


def normalise(cfg: TrainConfig, env, eval_env):
    """Wrap both envs in VecNormalize when the hyperparameters ask for it: new statistics,
    the resumed checkpoint's, or (``init_from``) the warm-start model's. A resume goes by
    the checkpoint: its statistics whenever it has them, whatever the YAML says now."""
    from stable_baselines3.common.vec_env import VecNormalize

    wanted = cfg.hyperparams.get("normalize", True)
    if cfg.resume:
        found = vecnormalize_for(Path(cfg.resume))
        if found is None and not wanted:
            return env, eval_env
        env = VecNormalize.load(str(resume_statistics(Path(cfg.resume))), env)
    elif not wanted:
        return env, eval_env
    else:
        env = VecNormalize(env, gamma=float(cfg.hyperparams["gamma"]))
        if cfg.init_from:
            env = warm_start_statistics(env, Path(cfg.init_from))
    return env, VecNormalize(eval_env, training=False, norm_reward=False)


def train(cfg: TrainConfig, argv: list[str] | None = None) -> Path:
    """Run (or resume) a training run; returns the run folder."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.callbacks import EnergyMetricsCallback, SaveBestStateCallback

    torch.set_num_threads(1)  # the env step bounds training here; extra threads only contend
    check_env_id(cfg.env_id)
    if not cfg.hyperparams:
        cfg.hyperparams = load_hyperparams(cfg.env_id, cfg.algo)
    n_envs = cfg.n_envs = cfg.n_envs or int(cfg.hyperparams["n_envs"])
    run = Path(cfg.run_dir)
    if cfg.resume and cfg.init_from:
        raise ValueError("--resume and --init-from exclude each other")
    if cfg.init_from and not Path(cfg.init_from).is_file():
        raise ValueError(f"--init-from {cfg.init_from}: no such model file")
    check_init_log_std(cfg)
    resume_steps = 0
    if cfg.resume:  # into its own run folder, or a new one (e.g. from a shipped model)
        resume_steps = check_resume(run, Path(cfg.resume))
    elif run.exists():
        raise ValueError(f"run folder {run} exists; pick a new --run-dir (or --resume)")
    check_env_kwargs(cfg.env_id, cfg.env_kwargs)
    created = not run.exists()
    run.mkdir(parents=True, exist_ok=True)
    config = write_config(run, cfg, argv)
    env = eval_env = None
    try:
        env = make_vec_env(cfg.env_id, n_envs, cfg.seed, cfg.env_kwargs, subproc=True)
        eval_env = make_vec_env(cfg.env_id, 1, cfg.seed + EVAL_SEED_OFFSET, cfg.env_kwargs, False)
        env, eval_env = normalise(cfg, env, eval_env)
        model = build_model(cfg, env, run / "tb")
    except Exception:  # statistics or weights that do not fit: no half-made run left behind
        for e in (env, eval_env):
            if e is not None:
                e.close()
        if created:
            shutil.rmtree(run)
        else:
            config.unlink()
        raise
    per_env = lambda steps: max(steps // n_envs, 1)  # noqa: E731
    checkpoint = CheckpointCallback(
        per_env(cfg.checkpoint_freq),
        str(run / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
        save_replay_buffer=cfg.algo == "sac",
    )
    best = EvalCallback(
        eval_env,
        best_model_save_path=str(run / "best"),
        log_path=str(run / "eval"),
        eval_freq=per_env(cfg.eval_freq),
        n_eval_episodes=cfg.eval_episodes,
        deterministic=True,
        callback_on_new_best=SaveBestStateCallback(run / "best"),
    )
    if cfg.resume:  # append to the evaluation history; beat its best to replace best/
        restore_eval_history(best, run, cfg.eval_episodes, resume_steps)
    callbacks = CallbackList([EnergyMetricsCallback(), checkpoint, best])
    model.learn(
        cfg.total_steps,
        callback=callbacks,
        progress_bar=cfg.progress,
        tb_log_name="run",
        reset_num_timesteps=not cfg.resume,
    )
    if cfg.resume:
        keep_final(run)  # the final model before this resume stays, as final-<steps>/
    final = run / "final"
    final.mkdir(exist_ok=True)
    model.save(final / "model.zip")
    if isinstance(env, VecNormalize):
        env.save(str(final / "vecnormalize.pkl"))
    if cfg.algo == "sac":
        model.save_replay_buffer(final / "replay_buffer.pkl")
    env.close()
    eval_env.close()
    return run


def write_config(run: Path, cfg: TrainConfig, argv: list[str] | None) -> Path:
    """Write ``config.json`` (``config-resume-<n>.json`` for a resume) with the command line
    and every setting; returns the file. A resume trains with the checkpoint's own
    hyperparameters, which its file says instead of the YAML's."""
    record = {"argv": argv or sys.argv, **asdict(cfg)}
    if cfg.resume:
        record["hyperparams"] = {
            "from_checkpoint": cfg.resume,
            **{k: cfg.hyperparams[k] for k in ("n_envs", "normalize") if k in cfg.hyperparams},
        }
        n = 1
        while (run / f"config-resume-{n}.json").exists():
            n += 1
        file = run / f"config-resume-{n}.json"
    else:
        file = run / "config.json"
    file.write_text(json.dumps(record, indent=2))
    return file
