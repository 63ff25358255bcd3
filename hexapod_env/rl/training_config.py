"""A training run's settings: the config dataclass, hyperparameters from YAML, and the
checks of a run's inputs (env id, env keyword arguments, warm-start options) made before
anything is written.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

import hexapod_env  # noqa: F401  (registers the environments)
from hexapod_env.resources import AGENTS

ALGOS = ("ppo", "sac")
HYPERPARAM_DIR = AGENTS / "hyperparams"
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
CLONE_LOG_STD = -1.6
"""Log std of a cloned policy unless ``init_log_std`` says otherwise: std 0.2 in action units,
enough for PPO to move the mean, little enough to keep the cloned gait walking [-]."""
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
            With ``clone_from``: the cloned policy's log std (default
            :data:`CLONE_LOG_STD`); with ``residual_of``, the correction's (its noise in
            action units is ``residual_scale`` times its std).
        clone_from: A tuned-constants file (``tuned_actions.json``) of this env id (or of
            its plane task, :data:`hexapod_env.PLANE_TASKS`) whose
            scheduled constant (:mod:`hexapod_env.rl.scheduled`) the fresh policy is cloned
            from before PPO trains (:mod:`hexapod_env.rl.imitation`; "" for none).
        clone_episodes: Episodes walked for the cloning [-], or for a residual policy's
            value warm-up.
        residual_of: A tuned-constants file (as ``clone_from``) whose scheduled constant the
            policy learns a correction of (:mod:`hexapod_env.rl.residual`; "" for a plain
            policy). The fresh policy starts with zero correction, after its value function
            was fitted on ``clone_episodes`` episodes of the scheduled constant.
        residual_scale: Largest correction of each action entry [action units], in (0, 2].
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
    clone_from: str = ""
    clone_episodes: int = 32
    residual_of: str = ""
    residual_scale: float = 0.25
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
    try:
        table = yaml.safe_load(file.read_text(encoding="utf-8")) or {}
    except (UnicodeDecodeError, yaml.YAMLError) as e:
        msg = f"--hyperparams {file}: not a YAML file: {type(e).__name__}: {e}"
        raise ValueError(msg) from None
    if not isinstance(table, dict):
        raise ValueError(f"--hyperparams {file}: must map env ids to hyperparameters")
    if env_id not in table:
        raise ValueError(f"--hyperparams {file}: no hyperparameters for env id {env_id!r}")
    if not isinstance(table[env_id], dict):
        raise ValueError(
            f"--hyperparams {file}: {env_id!r} must map hyperparameter names to values, "
            f"got {table[env_id]!r}"
        )
    params = dict(table[env_id])
    missing = [k for k in REQUIRED_KEYS[algo] if k not in params]
    if missing:
        raise ValueError(f"--hyperparams {file}: {env_id!r} lacks keys {missing}")
    for key, (kinds, lo, hi) in HYPERPARAM_TYPES.items():
        if key not in params:
            continue
        value = params[key]
        if isinstance(value, bool) and bool not in kinds or not isinstance(value, kinds):
            names = " or ".join(k.__name__ for k in kinds)
            raise ValueError(f"--hyperparams {file}: {env_id} {key} must be {names}, got {value!r}")
        if lo is not None and not (lo <= value <= hi):
            raise ValueError(
                f"--hyperparams {file}: {env_id} {key} must be within [{lo}, {hi}], got {value!r}"
            )
    check_model_keys(params, algo, f"--hyperparams {file}: {env_id}")
    return params


RUN_KEYS = ("n_envs", "normalize")
"""Hyperparameters the run itself takes (env count, VecNormalize), not the algorithm."""

POLICIES = ("MlpPolicy",)
"""The SB3 policies that fit these envs' flat vector observations."""


def check_model_keys(params: dict, algo: str, where: str) -> None:
    """Refuse what SB3 would fail on deep inside: a key that is neither ours (``n_envs``,
    ``normalize``) nor an argument of the algorithm's constructor, a policy other than
    :data:`POLICIES`, and a ``net_arch`` of anything but layer sizes >= 1.

    Raises:
        ValueError: naming ``where`` and the key.
    """
    import inspect

    from stable_baselines3 import PPO, SAC

    cls = PPO if algo == "ppo" else SAC
    known = set(inspect.signature(cls.__init__).parameters) - {"self", "env"}
    unknown = sorted(k for k in params if k not in known | set(RUN_KEYS))
    if unknown:
        raise ValueError(
            f"{where}: {unknown} are not {cls.__name__} arguments (it takes {sorted(known)})"
        )
    if params.get("policy", POLICIES[0]) not in POLICIES:
        raise ValueError(f"{where} policy must be one of {POLICIES}, got {params['policy']!r}")
    arch = (params.get("policy_kwargs") or {}).get("net_arch", [])
    parts = list(arch.values()) if isinstance(arch, dict) else [arch]
    if not all(
        isinstance(part, list)
        and all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in part)
        for part in parts
    ):
        raise ValueError(
            f"{where} policy_kwargs net_arch must list layer sizes >= 1 (or map pi / vf / qf "
            f"to such lists), got {arch!r}"
        )


HYPERPARAM_TYPES: dict[str, tuple[tuple[type, ...], float | None, float | None]] = {
    "n_envs": ((int,), 1, 256),
    "normalize": ((bool,), None, None),
    "policy": ((str,), None, None),
    "policy_kwargs": ((dict,), None, None),
    "n_steps": ((int,), 1, 1_000_000),
    "batch_size": ((int,), 1, 10_000_000),
    "n_epochs": ((int,), 1, 10_000),
    "buffer_size": ((int,), 1, 100_000_000),
    "learning_starts": ((int,), 0, 100_000_000),
    "gradient_steps": ((int,), -1, 10_000),
    "train_freq": ((int, list), None, None),
    "gamma": ((int, float), 0.0, 1.0),
    "gae_lambda": ((int, float), 0.0, 1.0),
    "learning_rate": ((int, float), 0.0, 1.0),
    "clip_range": ((int, float), 0.0, 10.0),
    "ent_coef": ((int, float, str), None, None),
    "tau": ((int, float), 0.0, 1.0),
}
"""Per hyperparameter: the YAML types it may have and its allowed range (None: any)."""

COUNT_RANGES = {
    "seed": (0, 2**31 - 1),
    "n_envs": (1, 256),
    "eval_freq": (1, 10**9),
    "eval_episodes": (1, 10_000),
    "checkpoint_freq": (1, 10**9),
    "total_steps": (1, 10**10),
    "num_samples": (1, 10_000),
    "clone_episodes": (1, 100_000),
}
"""Allowed range of each integer setting of a run or a sweep (the flag is ``--`` + the name
with dashes); a run's ``n_envs`` may also be None (from the hyperparameters)."""

RUN_COUNTS = (
    "seed",
    "n_envs",
    "eval_freq",
    "eval_episodes",
    "checkpoint_freq",
    "total_steps",
    "clone_episodes",
)
"""The :data:`COUNT_RANGES` settings a :class:`TrainConfig` has."""


def check_count(name: str, value) -> None:
    """Raise ValueError naming the flag unless ``value`` is an integer within
    ``COUNT_RANGES[name]``."""
    lo, hi = COUNT_RANGES[name]
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        flag = "--" + name.replace("_", "-")
        raise ValueError(f"{flag} must be an integer within [{lo}, {hi}], got {value!r}")


def check_counts(cfg: TrainConfig) -> None:
    """Raise ValueError naming the flag for an integer setting out of :data:`COUNT_RANGES`."""
    for name in RUN_COUNTS:
        value = getattr(cfg, name)
        if not (name == "n_envs" and value is None):
            check_count(name, value)


LOG_STD_RANGE = (-5.0, 1.0)
"""Allowed ``init_log_std`` [-]: standard deviations of about 0.007 to 2.7 on the [-1, 1] box."""


def check_init_log_std(cfg: TrainConfig) -> None:
    """Raise ValueError for an ``init_log_std`` without a PPO warm start or out of range."""
    value = cfg.init_log_std
    if value is None:
        return
    if not (cfg.init_from or cfg.clone_from or cfg.residual_of) or cfg.algo != "ppo":
        raise ValueError(
            "--init-log-std needs --init-from, --clone-from or --residual-of, and --algo ppo"
        )
    lo, hi = LOG_STD_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"--init-log-std must be within [{lo}, {hi}], got {value!r}")


def check_clone(cfg: TrainConfig) -> None:
    """Raise ValueError for a ``clone_from`` with another start or another algorithm than PPO
    (the file itself is read, and refused, by
    :meth:`~hexapod_env.rl.scheduled.ConstantTable.from_file`)."""
    if not cfg.clone_from:
        return
    if cfg.resume or cfg.init_from:
        raise ValueError("--clone-from starts fresh weights: it excludes --resume and --init-from")
    if cfg.algo != "ppo":
        raise ValueError(f"--clone-from needs --algo ppo, got {cfg.algo!r}")


def check_residual(cfg: TrainConfig) -> None:
    """Raise ValueError for a ``residual_of`` with another start, with ``clone_from`` or with
    another algorithm than PPO, or for a residual scale outside (0, 2] (the file itself is
    read, and refused, by :meth:`~hexapod_env.rl.scheduled.ConstantTable.from_file`)."""
    from hexapod_env.rl.residual import check_scale

    if not cfg.residual_of:
        return
    if cfg.resume or cfg.init_from or cfg.clone_from:
        raise ValueError(
            "--residual-of starts a fresh residual policy: it excludes --resume, --init-from "
            "and --clone-from (a residual model resumed or warm-started keeps its own residual)"
        )
    if cfg.algo != "ppo":
        raise ValueError(f"--residual-of needs --algo ppo, got {cfg.algo!r}")
    try:
        check_scale(cfg.residual_scale)
    except ValueError as e:
        raise ValueError(f"--residual-scale: {e}") from None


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
