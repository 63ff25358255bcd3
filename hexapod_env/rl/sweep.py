"""Seed and hyperparameter sweeps with Ray Tune (``python train.py sweep``).

Each trial is one ordinary SB3 run (:func:`hexapod_env.rl.training.train`) with its own run folder
under ``<sweep_dir>/trials/<trial name>/`` (config, checkpoints, best model with its
``vecnormalize.pkl``, TensorBoard logs), so a trial's folder is used like any other run
folder. The search space lives in YAML beside the hyperparameters
(``agents/hyperparams/sweep.yml``); a trial's value overrides that key of the algorithm's
hyperparameters, and ``seed`` sets the run's base seed.

A trial that raises is recorded as failed (Tune retries it ``max_failures`` times, into a new
folder) and the other trials go on. At the end, ``trials.csv`` and ``sweep.json`` list every
trial, and the best trial's model is exported to ``<sweep_dir>/best/`` (``model.zip``,
``vecnormalize.pkl``, ``trial.json``), ready for ``evaluate.py --model``.
"""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import yaml

from hexapod_env.rl.training import train
from hexapod_env.rl.training_config import (
    HYPERPARAM_DIR,
    TrainConfig,
    check_env_id,
    load_hyperparams,
)

SPACE_FILE = HYPERPARAM_DIR / "sweep.yml"
SAMPLERS = ("grid", "choice", "uniform", "loguniform", "randint")
METRIC = "eval_reward_best"
"""Sweep objective: the best mean reward of the trial's held-out evaluations (EvalCallback)."""


@dataclass
class SweepConfig:
    """Settings shared by every trial of a sweep (saved as ``sweep_config.json``).

    Attributes:
        env_id: Registered environment id. algo: "ppo" or "sac".
        sweep_dir: Folder of the sweep (must not exist).
        space: Search space (key -> sampler spec or constant); empty: from ``sweep.yml``.
        num_samples: Samples of the space (each grid point is run ``num_samples`` times).
        total_steps: Env steps per trial. seed: Seed where the space has no ``seed``.
        n_envs: Envs per trial (one Ray CPU each). env_kwargs: Environment keyword arguments.
        eval_freq: Env steps between evaluations. eval_episodes: Episodes per evaluation.
        checkpoint_freq: Env steps between checkpoints.
        max_failures: Retries of a crashed trial. max_concurrent: Trials at once (0: no cap).
    """

    env_id: str
    algo: str = "ppo"
    sweep_dir: str = ""
    space: dict = field(default_factory=dict)
    num_samples: int = 1
    total_steps: int = 20_000
    seed: int = 0
    n_envs: int = 1
    env_kwargs: dict = field(default_factory=dict)
    eval_freq: int = 2_000
    eval_episodes: int = 4
    checkpoint_freq: int = 2_000
    max_failures: int = 0
    max_concurrent: int = 0


def load_space(env_id: str, algo: str, path: str | None = None) -> dict:
    """The search space of ``algo`` on ``env_id`` from YAML (checked, not yet Tune objects)."""
    file = Path(path) if path else SPACE_FILE
    table = yaml.safe_load(file.read_text()) or {}
    space = (table.get(env_id) or {}).get(algo)
    if not space:
        raise ValueError(f"no {algo} search space for env id {env_id!r} in {file}")
    for key, spec in space.items():
        _check_spec(key, spec)
    return dict(space)


def _check_spec(key: str, spec) -> None:
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in SAMPLERS:
        return  # a constant
    kind, values = next(iter(spec.items()))
    if not isinstance(values, list) or not values:
        raise ValueError(f"search space key {key!r}: {kind} needs a non-empty list")
    if kind in ("uniform", "loguniform", "randint") and (
        len(values) != 2 or not values[0] < values[1]
    ):
        raise ValueError(f"search space key {key!r}: {kind} needs [low, high] with low < high")


def to_tune(space: dict) -> dict:
    """Sampler specs as Ray Tune search-space objects."""
    from ray import tune

    make = {
        "grid": tune.grid_search,
        "choice": tune.choice,
        "uniform": lambda v: tune.uniform(*v),
        "loguniform": lambda v: tune.loguniform(*v),
        "randint": lambda v: tune.randint(*v),
    }
    out = {}
    for key, spec in space.items():
        if isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in make:
            kind, values = next(iter(spec.items()))
            out[key] = make[kind](values)
        else:
            out[key] = spec
    return out


def trial_metrics(run_dir: Path) -> dict:
    """Best and last mean evaluation reward of a finished run (from ``eval/evaluations.npz``)."""
    file = run_dir / "eval" / "evaluations.npz"
    if not file.exists():
        return {METRIC: float("nan"), "eval_reward_last": float("nan"), "evaluations": 0}
    data = np.load(file)
    means = data["results"].mean(axis=1)
    return {
        METRIC: float(means.max()),
        "eval_reward_last": float(means[-1]),
        "evaluations": int(len(means)),
        "timesteps": int(data["timesteps"][-1]),
    }


def run_trial(config: dict, sweep: dict) -> None:
    """Tune trainable: one SB3 run with this trial's hyperparameters, then report."""
    from ray import tune

    cfg = SweepConfig(**sweep)
    name = tune.get_context().get_trial_name()
    run_dir = Path(cfg.sweep_dir) / "trials" / name
    attempt = 1
    while run_dir.exists():  # a retried trial never overwrites its earlier attempt
        attempt += 1
        run_dir = Path(cfg.sweep_dir) / "trials" / f"{name}-attempt{attempt}"
    hyper = load_hyperparams(cfg.env_id, cfg.algo)
    hyper.update({k: v for k, v in config.items() if k != "seed"})
    train_cfg = TrainConfig(
        env_id=cfg.env_id,
        algo=cfg.algo,
        run_dir=str(run_dir),
        total_steps=cfg.total_steps,
        seed=int(config.get("seed", cfg.seed)),
        n_envs=cfg.n_envs,
        env_kwargs=cfg.env_kwargs,
        hyperparams=hyper,
        eval_freq=cfg.eval_freq,
        eval_episodes=cfg.eval_episodes,
        checkpoint_freq=cfg.checkpoint_freq,
        progress=False,
    )
    train(train_cfg, argv=["train.py", "sweep", f"trial={name}"])
    tune.report({**trial_metrics(run_dir), "run_dir": str(run_dir)})


def run_sweep(
    cfg: SweepConfig,
    address: str | None = None,
    workers: int | None = None,
    record: dict | None = None,
) -> dict:
    """Run the sweep on Ray (local, or the cluster at ``address``); returns ``sweep.json``.
    ``record`` (:func:`hexapod_env.experiments.provenance.run_record`) becomes the sweep folder's
    ``run.json``; each trial's run folder gets its own."""
    from ray import tune

    from hexapod_env.experiments.runners import RayRunner

    check_env_id(cfg.env_id)
    load_hyperparams(cfg.env_id, cfg.algo)  # fail before Ray starts on a bad YAML
    if not cfg.space:
        cfg.space = load_space(cfg.env_id, cfg.algo)
    for key, spec in cfg.space.items():
        _check_spec(key, spec)
    out = Path(cfg.sweep_dir).resolve()
    if out.exists():
        raise ValueError(f"sweep folder {out} exists; pick a new --sweep-dir")
    out.mkdir(parents=True)
    cfg.sweep_dir = str(out)
    from hexapod_env.experiments.provenance import run_record, write_run_record

    write_run_record(out, record or run_record([], cfg.env_id, cfg.env_kwargs))
    (out / "sweep_config.json").write_text(json.dumps(asdict(cfg), indent=2))
    trainable = tune.with_resources(
        tune.with_parameters(run_trial, sweep=asdict(cfg)), {"cpu": cfg.n_envs}
    )
    with RayRunner(address=address, workers=workers):
        tuner = tune.Tuner(
            trainable,
            param_space=to_tune(cfg.space),
            tune_config=tune.TuneConfig(
                metric=METRIC,
                mode="max",
                num_samples=cfg.num_samples,
                max_concurrent_trials=cfg.max_concurrent or None,
            ),
            run_config=tune.RunConfig(
                name="tune",
                storage_path=str(out),
                failure_config=tune.FailureConfig(max_failures=cfg.max_failures),
                verbose=1,
            ),
        )
        grid = tuner.fit()
    return write_sweep_results(out, grid)


def write_sweep_results(out: Path, grid) -> dict:
    """``trials.csv``, ``sweep.json`` and the best trial's export under ``best/``."""
    rows = []
    for result in grid:
        m = result.metrics or {}
        rows.append(
            {
                "trial": Path(result.path).name if result.path else "",
                "status": "error" if result.error else "ok",
                "config": json.dumps(result.config, sort_keys=True),
                METRIC: m.get(METRIC, float("nan")),
                "eval_reward_last": m.get("eval_reward_last", float("nan")),
                "run_dir": m.get("run_dir", ""),
                "error": str(result.error).strip().splitlines()[-1] if result.error else "",
            }
        )
    with (out / "trials.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["trial"])
        w.writeheader()
        w.writerows(rows)
    ok = [r for r in rows if r["status"] == "ok" and np.isfinite(r[METRIC])]
    summary = {"trials": len(rows), "failed": len(rows) - len(ok), "best": None}
    if ok:
        best = max(ok, key=lambda r: r[METRIC])
        summary["best"] = best
        export_best(Path(best["run_dir"]), out / "best", best)
    (out / "sweep.json").write_text(json.dumps(summary, indent=2))
    return summary


def export_best(run_dir: Path, dest: Path, row: dict) -> None:
    """Copy the trial's best model (``best/``, else ``final/``) with its statistics (the
    ``vecnormalize.pkl`` and the ``.npz`` that evaluation reads by default) and run.json."""
    src = run_dir / "best" if (run_dir / "best" / "best_model.zip").exists() else run_dir / "final"
    dest.mkdir(parents=True)
    model = src / ("best_model.zip" if src.name == "best" else "model.zip")
    shutil.copy2(model, dest / "model.zip")
    for name in ("vecnormalize.pkl", "vecnormalize.npz"):
        if (src / name).exists():
            shutil.copy2(src / name, dest / name)
    for name in ("config.json", "run.json"):
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, dest / name)
    (dest / "trial.json").write_text(json.dumps({**row, "source": str(src)}, indent=2))


__all__ = ["METRIC", "SweepConfig", "load_space", "run_sweep", "to_tune", "trial_metrics"]
