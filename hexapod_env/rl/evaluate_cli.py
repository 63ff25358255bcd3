"""Evaluate controllers and policies on ElSpider. Sub-commands:

- ``compare`` (the default): a saved policy (``--model``, or the shipped one under
  ``agents/pretrained/<env id>/`` when present) against the pure-QP baselines (zero action
  under energy, torque, pinv and pd) and optionally a tuned-constant baseline, over a grid of
  speeds and slopes: ``episodes.csv``, ``summary.md``, ``cot_vs_speed.png``.
- ``paper``: reproduce the paper's tables and figures (energy vs torque vs pseudo-inverse vs PD)
  into a results folder: CSV per figure, ``report.md``, PNG plots.

Both run their grid in this process, in ``--workers`` local processes, or as Ray tasks
(``--ray`` for a local Ray instance, ``--ray-address`` for a running cluster) with the same
results; see docs/ray.md. Run ``python evaluate.py <command> --help`` for the options.

Every results folder gets ``run.json``: the command line, env id and kwargs, the model files
with their sha256, the package version and git commit.

SAFETY: a policy's model.zip and vecnormalize.pkl are Python pickles, and loading a pickle
runs the code its author put in it. Load policies only from sources you trust. By default the
statistics are read from vecnormalize.npz (plain arrays, no code); a .pkl is unpickled only
when named with --vecnormalize. The shipped policies' files are checked against the sha256 in
their folder's manifest.json before loading.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from hexapod_env.resources import AGENTS
from hexapod_env.rl.cli_args import check_creatable


def paper(args: argparse.Namespace) -> int:
    import dataclasses

    from hexapod_env.experiments.paper import CampaignConfig, run_campaign
    from hexapod_env.experiments.provenance import program_name, run_record
    from hexapod_env.experiments.runners import make_runner

    cfg = CampaignConfig.quick() if args.quick else CampaignConfig()
    cfg = dataclasses.replace(cfg, workers=args.workers)
    out = Path(args.out or f"results/paper-{time.strftime('%Y%m%d-%H%M%S')}")
    if out.exists():
        raise SystemExit(f"--out {out} exists; choose a new results folder")
    check_creatable(out, "--out")
    start = time.perf_counter()
    runner = make_runner(args.ray, args.ray_address, args.workers)
    try:
        record = run_record(
            [program_name("evaluate.py"), *args.argv], None, None, command_name="paper"
        )
        summary = run_campaign(
            out, cfg, progress=not args.no_progress, runner=runner, record=record
        )
    except (FileExistsError, RuntimeError) as e:
        raise SystemExit(f"error: {e}") from None
    except KeyboardInterrupt:
        return interrupted(out, "what was written so far")
    print((out / "report.md").read_text())
    print(f"numerical study: energy QP lowest everywhere: {summary['numerical_energy_lowest']}")
    print(f"closed loop: energy QP lowest everywhere: {summary['closed_energy_lowest']}")
    print(f"wrote {out} in {time.perf_counter() - start:.0f} s")
    return 0


def interrupted(kept: Path, what: str) -> int:
    """Report a Ctrl-C (SIGINT) on stderr, saying where ``what`` is kept; returns 130."""
    found = kept.is_dir() or (kept.is_file() and kept.stat().st_size > 0)
    where = f"{what} are in {kept}" if found else "nothing had finished yet"
    print(f"interrupted: SIGINT; {where}", file=sys.stderr)
    return 130


def check_settings(env_id: str, env_kwargs: dict, speeds, slopes) -> None:
    """Make the env once at each (speed, slope) of the grid (with ``env_kwargs``), so that a
    setting the env refuses (a slope on a terrain course, a fixed speed under random command
    steps drawn from the ``speed`` range) is reported before any job runs.

    Raises:
        ValueError: naming the setting (``--speeds`` and ``--slopes`` values) and the env's
            message.
    """
    import gymnasium as gym

    for speed in dict.fromkeys(speeds):
        for slope in dict.fromkeys(slopes):
            try:
                gym.make(env_id, speed=speed, slope_deg=slope, **env_kwargs).close()
            except (TypeError, ValueError) as e:
                raise ValueError(
                    f"the setting --speeds {speed:g} --slopes {slope:g}: {env_id} refuses it: {e}"
                ) from None


def compare(args: argparse.Namespace) -> int:
    from hexapod_env.experiments.provenance import program_name, run_record
    from hexapod_env.experiments.runners import make_runner
    from hexapod_env.rl.episodes import Setting, ZeroAgent
    from hexapod_env.rl.evaluation import evaluate
    from hexapod_env.rl.training_config import check_env_id, check_env_kwargs

    env_kwargs = env_kwargs_arg(args.env_kwargs)
    try:
        check_env_id(args.env)
        if not args.env.startswith("hexapod_env/"):
            raise ValueError(
                f"--env must be one of this package's hexapod_env/ ids, got {args.env!r}"
            )
        check_grid(args.speeds, args.slopes)
        check_env_kwargs(args.env, env_kwargs)
        check_settings(args.env, env_kwargs, args.speeds, args.slopes)
    except (TypeError, ValueError) as e:
        raise SystemExit(f"error: {e}") from None
    import gymnasium as gym

    probe = gym.make(args.env, **env_kwargs)  # the observation depends on a speed schedule
    action_space, obs_shape = probe.action_space, probe.observation_space.shape
    shape = action_space.shape
    probe_structure = probe.unwrapped.observation_structure
    probe.close()
    settings = [Setting(v, s) for v in args.speeds for s in args.slopes]
    agents = {f"baseline:{c}": ZeroAgent(shape) for c in args.controllers}
    model = Path(args.model) if args.model else PRETRAINED / args.env.split("/")[-1] / "model.zip"
    out = Path(args.out or f"results/compare-{time.strftime('%Y%m%d-%H%M%S')}")
    if out.exists():
        raise SystemExit(f"--out {out} exists; choose a new results folder")
    check_creatable(out, "--out")
    if args.tune < 0 or (args.tune_steps is not None and args.tune_steps < 1):
        raise SystemExit(
            f"--tune must be >= 0 and --tune-steps >= 1, got {args.tune}, {args.tune_steps}"
        )
    if not 0 <= args.seed_offset <= MAX_SEED_OFFSET:
        raise SystemExit(
            f"--seed-offset must be within [0, {MAX_SEED_OFFSET}], got {args.seed_offset}"
        )
    if not 1 <= args.tune_seeds <= MAX_TUNE_SEEDS:
        raise SystemExit(
            f"--tune-seeds must be within [1, {MAX_TUNE_SEEDS}], got {args.tune_seeds}"
        )
    if model.exists():
        agents["policy"] = policy_agent(model, args.vecnormalize, args.no_vecnormalize)
        try:  # before any episode: a bad file must not cost a grid of baselines
            agents["policy"].check(obs_shape, shape, args.env, probe_structure)
        except ValueError as e:
            raise SystemExit(f"error: {e}") from None
    elif args.model:
        raise SystemExit(f"--model {model} does not exist")
    if args.scheduled_from:
        from hexapod_env.rl.scheduled import ConstantTable, ScheduledAgent

        try:
            table = ConstantTable.from_file(
                args.scheduled_from, args.env, action_space, "--scheduled-from"
            )
        except ValueError as e:
            raise SystemExit(f"error: {e}") from None
        agents["scheduled_constant"] = ScheduledAgent(table, probe_structure)
    tuned = None
    if args.tuned_from:
        from hexapod_env.rl.tuning import load_tuned

        try:
            tuned = load_tuned(Path(args.tuned_from), args.env, settings, env_kwargs, action_space)
        except ValueError as e:
            raise SystemExit(f"error: {e}") from None
    note = None
    if not args.tuned_from and args.tune > 0:
        from hexapod_env.rl.tuning import scan_note

        note = scan_note(shape[0], args.tune)
        if note:
            print(f"note: {note}", file=sys.stderr)
    try:
        filmed = video_agents(args.video, agents, args.tune > 0 or tuned is not None)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    policy = agents.get("policy")
    files = {
        "model": policy.model_path if policy else None,
        "vecnormalize": policy.vecnormalize_path if policy else None,
        "tuned_from": Path(args.tuned_from) / "tuned_actions.json" if args.tuned_from else None,
    }
    record = run_record(
        [program_name("evaluate.py"), *args.argv],
        args.env,
        env_kwargs,
        files,
        command_name="compare",
        tuning_note=note,
    )
    try:
        with make_runner(args.ray, args.ray_address, args.workers) as runner:
            summary = evaluate(
                args.env,
                agents,
                settings,
                args.episodes,
                out,
                progress=not args.no_progress,
                runner=runner,
                tune_candidates=args.tune,
                max_steps=args.max_steps,
                video_agents=filmed,
                tune_steps=args.tune_steps,
                tune_seeds=args.tune_seeds,
                tuned=tuned,
                env_kwargs=env_kwargs,
                record=record,
                seed_offset=args.seed_offset,
            )
    except KeyboardInterrupt:
        return interrupted(out / "episodes.jsonl", "the episodes that finished")
    print((out / "summary.md").read_text())
    failures = json.loads((out / "failures.json").read_text())
    print(f"wrote {out} ({len(summary)} rows, {len(failures)} failed jobs)")
    return 1 if failures else 0


def env_kwargs_arg(text: str) -> dict:
    """``--env-kwargs`` of ``compare``: anything but the grid's and the video's settings."""
    from hexapod_env.rl.cli_args import env_kwargs

    return env_kwargs(text, reserved=("speed", "slope_deg", "render_mode"))


def policy_agent(model: Path, vecnormalize: str | None, without: bool):
    """The policy with its observation statistics: ``--vecnormalize`` (a ``.npz``, or a
    ``.pkl`` named outright: trusted files only), else the ``vecnormalize.npz`` saved beside
    the model, never a pickle found there; an error where none are found, unless
    ``--no-vecnormalize`` says the model was trained without them (a normalised policy fed
    raw observations walks badly, and silently)."""
    from hexapod_env.rl.model_files import beside, find_statistics
    from hexapod_env.rl.policy_agent import PolicyAgent

    if without and vecnormalize:
        raise SystemExit("--vecnormalize and --no-vecnormalize exclude each other")
    if without:
        return PolicyAgent(model.resolve(), None)
    found = Path(vecnormalize) if vecnormalize else find_statistics(model)
    if found is None and beside(model, ".pkl") is not None:
        raise SystemExit(
            f"beside {model} only the pickle {beside(model, '.pkl')} holds its statistics, and "
            "a pickle runs code when loaded, so it is not read by default: pass it with "
            "--vecnormalize if you trust its source (or write a .npz beside it once with "
            "`python -m hexapod_env.rl.ship_policy npz <file>`)"
        )
    if found is None or not found.is_file():
        where = (
            f"--vecnormalize {vecnormalize}" if vecnormalize else f"no statistics beside {model}"
        )
        raise SystemExit(
            f"{where}: not found; pass the model's vecnormalize.npz (or a trusted .pkl) with "
            "--vecnormalize, or --no-vecnormalize for a model trained without VecNormalize"
        )
    return PolicyAgent(model.resolve(), found.resolve())


def check_grid(speeds: list[float], slopes: list[float]) -> None:
    """``--speeds`` [m/s] and ``--slopes`` [deg] within the envs' ranges
    (:func:`hexapod_env.envs.base.speed_range`, :func:`~hexapod_env.envs.base.slope_range`).

    Raises:
        ValueError: a value outside its range or not finite, named with its flag.
    """
    from hexapod_env.envs.base import slope_range, speed_range

    for flag, values, check in (
        ("--speeds", speeds, speed_range),
        ("--slopes", slopes, slope_range),
    ):
        for v in values:
            try:
                check(v)
            except (TypeError, ValueError) as e:
                raise ValueError(f"{flag}: {e}") from None


def video_agents(requested: list[str] | None, agents: dict, tuned: bool) -> tuple[str, ...]:
    """Agents to film: none without --video; the policy (else the energy baseline) with a bare
    --video; "all" for every agent.

    Raises:
        ValueError: a requested name that is no agent of this comparison.
    """
    if requested is None:
        return ()
    if not requested:
        return ("policy",) if "policy" in agents else (next(iter(agents)),)
    names = (*agents, "tuned_constant") if tuned else tuple(agents)
    if requested == ["all"]:
        return names
    unknown = [r for r in requested if r not in names]
    if unknown:
        raise ValueError(f"--video: unknown agents {unknown}; choose from {[*names, 'all']}")
    return tuple(requested)


def add_runner_options(p: argparse.ArgumentParser, default_workers: int) -> None:
    """--workers, --ray and --ray-address, shared by the sub-commands."""
    p.add_argument(
        "--workers",
        type=int,
        default=default_workers,
        help=f"local worker processes, or CPUs of a local Ray instance (default {default_workers})",
    )
    p.add_argument("--ray", action="store_true", help="run the jobs as Ray tasks (local Ray)")
    p.add_argument(
        "--ray-address",
        help="run the jobs on this running Ray cluster (e.g. auto, host:6379, ray://host:10001)",
    )


CONTROLLER_NAMES = ("energy", "torque", "pinv", "pd")
"""The pure-QP baselines' controllers (:data:`hexapod_env.control.CONTROLLERS`)."""
PRETRAINED = AGENTS / "pretrained"
MAX_EPISODES = 1000
"""Upper bound of ``compare --episodes`` (held-out episodes per setting and agent): the
documented comparisons use 20, and a number beyond 1000 is taken for a typo rather than a
run that would go on for days."""
MAX_TUNE_SEEDS = 100
"""Upper bound of ``compare --tune-seeds`` (training episodes per tuned-constant candidate)."""
MAX_SEED_OFFSET = 10**8
"""Largest ``--seed-offset`` (held-out seeds stay below 2^31 with a thousand episodes)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    sub = parser.add_subparsers(dest="command")
    c = sub.add_parser("compare", help="policy vs pure-QP baselines (default)")
    c.add_argument("--env", default="hexapod_env/ElSpiderGait-v1", help="env id")
    c.add_argument(
        "--model",
        help="policy .zip (default: agents/pretrained/<env>/model.zip). A model zip is a "
        "pickle: loading one from elsewhere runs its author's code",
    )
    c.add_argument(
        "--vecnormalize",
        help="VecNormalize statistics: .npz (no code) or .pkl (a pickle: it runs code, trusted "
        "files only) (default: vecnormalize.npz beside the model, or the checkpoint's "
        "model_vecnormalize_<N>_steps.npz; a pickle is never read by default)",
    )
    c.add_argument("--speeds", type=float, nargs="+", default=[0.1, 0.2], help="m/s")
    c.add_argument("--slopes", type=float, nargs="+", default=[0.0, 10.0], help="deg")
    c.add_argument(
        "--episodes",
        type=int,
        default=2,
        help=f"held-out episodes per setting and agent, 1 to {MAX_EPISODES}",
    )
    c.add_argument(
        "--no-vecnormalize",
        action="store_true",
        help="the model was trained without VecNormalize (else its statistics are required)",
    )
    c.add_argument(
        "--env-kwargs",
        default="{}",
        help="JSON dict of env keyword arguments for every agent, e.g. the policy's training "
        'settings (\'{"qp_every": 4}\'); a "controller" there is the policy\'s and the '
        "tuned constant's, the baselines keep their own",
    )
    c.add_argument(
        "--controllers",
        nargs="+",
        default=list(CONTROLLER_NAMES),
        choices=CONTROLLER_NAMES,
        help="zero-action baselines, one per controller (default: all four)",
    )
    c.add_argument(
        "--tune",
        type=int,
        default=0,
        help="tuned-constant baseline: search episodes per setting: the zero action, a "
        "coordinate scan of the action box where the budget holds it (4 n + 2 candidates for "
        "an n-D action: 26 for Gait-v1's 6-D, 18 for Body-v0's 4-D; below that CMA-ES only, "
        "as a note says), then CMA-ES (0: none)",
    )
    c.add_argument(
        "--tune-steps",
        type=int,
        default=None,
        help="env steps of each tuned-constant candidate episode, on a training seed "
        "(default: the env's episode length, as the held-out episodes)",
    )
    c.add_argument(
        "--tune-seeds",
        type=int,
        default=1,
        help="training seeds each tuned-constant candidate is scored on, by its mean CoT "
        f"(default 1; within [1, {MAX_TUNE_SEEDS}]): several give the best single constant of "
        "a setting whose episodes differ (a course, a speed schedule, a randomised robot)",
    )
    c.add_argument(
        "--tuned-from",
        metavar="DIR",
        help="reuse the tuned constants of an earlier results folder (its tuned_actions.json) "
        "instead of a new search; refused unless they were tuned on the same env id and "
        "--env-kwargs",
    )
    c.add_argument(
        "--scheduled-from",
        metavar="FILE",
        help="scheduled-constant baseline: the tuned constants of a tuned_actions.json "
        "(a full grid of speeds and slopes; for ElSpiderCourse-v0, Gait-v1's), interpolated "
        "at each step from the observed command and slope",
    )
    c.add_argument("--max-steps", type=int, help="cap on env steps per episode (default: none)")
    c.add_argument(
        "--seed-offset",
        type=int,
        default=0,
        help="held-out episode e walks seed 1000000 + OFFSET + e (default 0), within [0, 10^8]: "
        "another offset gives other held-out episodes, e.g. to choose among policies on "
        "episodes the final comparison does not use",
    )
    c.add_argument(
        "--video",
        nargs="*",
        metavar="AGENT",
        help="film episode 0 of every setting into <out>/videos/ for these agents (bare: the "
        "policy, else the first baseline; 'all': every agent)",
    )
    c.add_argument("--out", help="results folder (default results/compare-<time>); must not exist")
    c.add_argument("--no-progress", action="store_true", help="hide progress bars")
    add_runner_options(c, default_workers=1)
    c.set_defaults(func=compare)
    p = sub.add_parser("paper", help="reproduce the paper's experiments")
    p.add_argument("--quick", action="store_true", help="reduced campaign (one speed and slope)")
    p.add_argument("--out", help="results folder (default results/paper-<time>); must not exist")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    add_runner_options(p, default_workers=2)
    p.set_defaults(func=paper)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv = ["compare", *argv]
    args = build_parser().parse_args(argv)
    args.argv = argv
    if getattr(args, "workers", 1) < 1:
        raise SystemExit("--workers must be >= 1")
    if getattr(args, "max_steps", None) is not None and args.max_steps < 1:
        raise SystemExit("--max-steps must be >= 1")
    if not 1 <= getattr(args, "episodes", 1) <= MAX_EPISODES:
        raise SystemExit(f"--episodes must be within [1, {MAX_EPISODES}], got {args.episodes}")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
