"""Train a PPO or SAC policy on an ElSpider environment (thin CLI over hexapod_env.rl.training).

Example:
    python train.py --env hexapod_env/ElSpiderGait-v1 --total-steps 20000 --run-dir runs/gait-ppo-0
    tensorboard --logdir runs/

Seed and hyperparameter sweeps on Ray Tune (see `python train.py sweep --help`):
    python train.py sweep --env hexapod_env/ElSpiderBody-v0 --sweep-dir runs/sweep-0

Ctrl-C (SIGINT) or SIGTERM: the run saves a checkpoint at the step it reached and final/,
prints the --resume command that continues it, and exits with 128 + the signal number.
Every run folder has run.json: command line, env id and kwargs, start files with sha256,
package version, git commit.

SAFETY: model zips and vecnormalize.pkl files are Python pickles; loading one (--resume,
--init-from) runs the code its author put in it. Use models only from sources you trust.
"""

from __future__ import annotations

import argparse
import json
import sys


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--env",
        default="hexapod_env/ElSpiderGait-v1",
        help="registered env id (hexapod_env/ElSpiderGait-v0 or -v1, ElSpiderBody-v0 or -v1, "
        "ElSpiderCourse-v0)",
    )
    p.add_argument("--algo", default="ppo", choices=("ppo", "sac"), help="algorithm (default ppo)")
    p.add_argument("--run-dir", required=True, help="run folder; must not exist unless --resume")
    p.add_argument(
        "--total-steps",
        type=int,
        default=20000,
        help="env steps to train (with --resume: steps to add to the checkpoint's)",
    )
    p.add_argument("--seed", type=int, default=0, help="base seed (env ranks add 0..n-1)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: YAML)")
    p.add_argument(
        "--env-kwargs",
        default=None,
        help="JSON dict of env keyword arguments (default {}; with --resume into the same run "
        "folder: the run's own, from its config)",
    )
    p.add_argument(
        "--hyperparams",
        default=None,
        help="YAML file of hyperparameters per env id (default agents/hyperparams/<algo>.yml)",
    )
    p.add_argument("--eval-freq", type=int, default=2000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=4, help="episodes per evaluation")
    p.add_argument("--checkpoint-freq", type=int, default=2000, help="env steps per checkpoint")
    p.add_argument(
        "--init-from",
        default="",
        help="model .zip whose weights and vecnormalize statistics start this new run "
        "(warm start; same network and observation size). A zip is a pickle: one from "
        "elsewhere runs its author's code when loaded",
    )
    p.add_argument(
        "--init-log-std",
        type=float,
        default=None,
        help="with --init-from (PPO): reset the policy's log std to this value in [-5, 1], "
        "so that fine-tuning explores again (default: keep the warm start's); with "
        "--clone-from: the cloned policy's, with --residual-of the correction's (default -1.6)",
    )
    p.add_argument(
        "--clone-from",
        default="",
        help="tuned_actions.json of this env id, or of Gait-v1 for ElSpiderCourse-v0 (from "
        "evaluate.py compare --tune): before PPO "
        "trains, the fresh policy is cloned from its constants, interpolated over the commanded "
        "speed and slope; saved in <run-dir>/cloned/ (PPO only; excludes --init-from, --resume)",
    )
    p.add_argument(
        "--clone-episodes",
        type=int,
        default=32,
        help="episodes walked for --clone-from, or for --residual-of's value warm-up (default 32)",
    )
    p.add_argument(
        "--residual-of",
        default="",
        help="tuned_actions.json (as --clone-from): train a residual policy, whose action is "
        "that scheduled constant plus a learned correction of at most --residual-scale per "
        "entry; it starts with zero correction, after a value warm-up over --clone-episodes "
        "episodes saved in <run-dir>/cloned/ (PPO only; excludes --clone-from, --init-from, "
        "--resume)",
    )
    p.add_argument(
        "--residual-scale",
        type=float,
        default=None,
        help="with --residual-of: the largest correction of each action entry, in (0, 2] "
        "(default 0.25)",
    )
    p.add_argument(
        "--resume",
        default="",
        help="checkpoint .zip to continue: the run's latest checkpoint (same --run-dir: the "
        "curve, checkpoints and eval history go on, the old final/ is kept as "
        "final-<steps>/), or a model such as a shipped one (a new --run-dir starts at its "
        "step count); trains with the checkpoint's own hyperparameters. The zip and its "
        "vecnormalize.pkl are pickles: from elsewhere, they run their author's code",
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def build_sweep_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="train.py sweep",
        description="Seed / hyperparameter sweep with Ray Tune: one SB3 run folder per trial "
        "under <sweep-dir>/trials/, trials.csv and sweep.json, the best trial's model in "
        "<sweep-dir>/best/.",
    )
    p.add_argument("--env", default="hexapod_env/ElSpiderGait-v1", help="registered env id")
    p.add_argument("--algo", default="ppo", choices=("ppo", "sac"), help="algorithm (default ppo)")
    p.add_argument("--sweep-dir", required=True, help="sweep folder; must not exist")
    p.add_argument(
        "--space",
        default=None,
        help="search-space YAML (default agents/hyperparams/sweep.yml)",
    )
    p.add_argument("--num-samples", type=int, default=1, help="samples of the space (default 1)")
    p.add_argument("--total-steps", type=int, default=20000, help="env steps per trial")
    p.add_argument("--seed", type=int, default=0, help="seed where the space sets none")
    p.add_argument("--n-envs", type=int, default=1, help="envs (= Ray CPUs) per trial")
    p.add_argument("--env-kwargs", default="{}", help="JSON dict of env keyword arguments")
    p.add_argument("--eval-freq", type=int, default=2000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=4, help="episodes per evaluation")
    p.add_argument("--checkpoint-freq", type=int, default=2000, help="env steps per checkpoint")
    p.add_argument("--max-failures", type=int, default=0, help="retries of a crashed trial")
    p.add_argument("--max-concurrent", type=int, default=0, help="trials at once (0: no cap)")
    p.add_argument("--workers", type=int, default=None, help="CPUs of a local Ray (default all)")
    p.add_argument("--ray-address", default=None, help="running Ray cluster to use instead")
    return p


def sweep_main(argv: list[str]) -> int:
    args = build_sweep_parser().parse_args(argv)
    from hexapod_env.rl.cli_args import check_creatable
    from hexapod_env.rl.sweep import SweepConfig, load_space, run_sweep
    from hexapod_env.rl.training_config import check_count, check_env_id

    env_kwargs = env_kwargs_arg(args.env_kwargs)
    counts = ("num_samples", "total_steps", "seed", "n_envs", "eval_episodes", "eval_freq")
    try:
        for name in (*counts, "checkpoint_freq"):
            check_count(name, getattr(args, name))
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    check_creatable(args.sweep_dir, "--sweep-dir")
    try:
        check_env_id(args.env)
        cfg = SweepConfig(
            env_id=args.env,
            algo=args.algo,
            sweep_dir=args.sweep_dir,
            space=load_space(args.env, args.algo, args.space),
            num_samples=args.num_samples,
            total_steps=args.total_steps,
            seed=args.seed,
            n_envs=args.n_envs,
            env_kwargs=env_kwargs,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            max_failures=args.max_failures,
            max_concurrent=args.max_concurrent,
        )
        from hexapod_env.experiments.provenance import program_name, run_record

        record = run_record([program_name("train.py"), "sweep", *argv], args.env, env_kwargs, {})
        summary = run_sweep(cfg, address=args.ray_address, workers=args.workers, record=record)
    except (ValueError, FileNotFoundError) as e:
        raise SystemExit(f"error: {e}") from None
    print(json.dumps(summary, indent=2))
    print(f"sweep folder: {cfg.sweep_dir}")
    return 0 if summary["best"] is not None else 1


def env_kwargs_arg(text: str) -> dict:
    """``--env-kwargs`` as a dict (an error for anything but a JSON object)."""
    from hexapod_env.rl.cli_args import env_kwargs

    return env_kwargs(text, reserved=("render_mode",))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "sweep":
        return sweep_main(argv[1:])
    args = build_parser().parse_args(argv)
    from hexapod_env.rl.run_folder import run_settings
    from hexapod_env.rl.training import InterruptedRunError, TrainingFailedError, train
    from hexapod_env.rl.training_config import (
        TrainConfig,
        check_count,
        check_env_id,
        load_hyperparams,
    )

    if args.env_kwargs is not None:
        env_kwargs = env_kwargs_arg(args.env_kwargs)
    elif args.resume:  # the run goes on in the env it was trained in
        env_id, env_kwargs = run_settings(args.run_dir)
        if env_id not in (None, args.env):
            raise SystemExit(f"--env {args.env}: the run in {args.run_dir} trained on {env_id}")
    else:
        env_kwargs = {}
    if args.residual_scale is not None and not args.residual_of:
        raise SystemExit("error: --residual-scale needs --residual-of (it scales that correction)")
    try:  # before anything else: with --resume, the steps to add
        check_count("total_steps", args.total_steps)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    from hexapod_env.rl.cli_args import check_creatable

    check_creatable(args.run_dir, "--run-dir")
    try:
        check_env_id(args.env)
        cfg = TrainConfig(
            env_id=args.env,
            algo=args.algo,
            run_dir=args.run_dir,
            total_steps=args.total_steps,
            seed=args.seed,
            n_envs=args.n_envs,
            env_kwargs=env_kwargs,
            hyperparams=load_hyperparams(args.env, args.algo, args.hyperparams),
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            resume=args.resume,
            init_from=args.init_from,
            init_log_std=args.init_log_std,
            clone_from=args.clone_from,
            clone_episodes=args.clone_episodes,
            residual_of=args.residual_of,
            **({} if args.residual_scale is None else {"residual_scale": args.residual_scale}),
            progress=not args.no_progress,
        )
        from hexapod_env.experiments.provenance import program_name

        run = train(cfg, argv=[program_name("train.py"), *argv])
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    except InterruptedRunError as e:
        print(f"interrupted: {e}", file=sys.stderr)
        return 128 + e.signum
    except TrainingFailedError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"run folder: {run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
