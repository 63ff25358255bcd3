"""Train a PPO or SAC policy on an ElSpider environment (thin CLI over agents.training).

Example:
    python train.py --env hexapod_env/ElSpiderGait-v0 --total-steps 20000 --run-dir runs/gait-ppo-0
    tensorboard --logdir runs/
"""

from __future__ import annotations

import argparse
import json
import sys


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--env",
        default="hexapod_env/ElSpiderGait-v0",
        help="registered env id (hexapod_env/ElSpiderGait-v0 or ElSpiderBody-v0)",
    )
    p.add_argument("--algo", default="ppo", choices=("ppo", "sac"), help="algorithm (default ppo)")
    p.add_argument("--run-dir", required=True, help="run folder; must not exist unless --resume")
    p.add_argument("--total-steps", type=int, default=20000, help="env steps to train")
    p.add_argument("--seed", type=int, default=0, help="base seed (env ranks add 0..n-1)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: YAML)")
    p.add_argument("--env-kwargs", default="{}", help="JSON dict of env keyword arguments")
    p.add_argument("--hyperparams", default=None, help="YAML file (default agents/hyperparams)")
    p.add_argument("--eval-freq", type=int, default=2000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=4, help="episodes per evaluation")
    p.add_argument("--checkpoint-freq", type=int, default=2000, help="env steps per checkpoint")
    p.add_argument("--resume", default="", help="checkpoint .zip to continue (same --run-dir)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from agents.training import TrainConfig, load_hyperparams, train

    try:
        env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as e:
        raise SystemExit(f"--env-kwargs is not valid JSON: {e}") from None
    if args.total_steps < 1:
        raise SystemExit("--total-steps must be >= 1")
    try:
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
            progress=not args.no_progress,
        )
        run = train(cfg, argv=sys.argv if argv is None else ["train.py", *argv])
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    print(f"run folder: {run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
