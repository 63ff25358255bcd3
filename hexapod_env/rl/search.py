"""Random search over a residual policy's correction, scored by the deterministic policy's
episode CoT: augmented random search over the network's last layer (ARS V1-t, Mania, Guy
and Recht 2018, "Simple random search provides a competitive approach to reinforcement
learning").

A residual policy (:mod:`hexapod_env.rl.residual`) starts at the tuned constants' optimum,
where PPO's per-step reward and its exploration noise pull the mean away from the episode
CoT the constants were tuned on. This search scores what the evaluation scores instead: each
candidate walks one episode per grid setting on a training seed, deterministically, and its
score is minus the mean CoT change against the start model [%], minus a charge of 100 per
unit of relative speed error beyond ``speed_margin`` and of 10 per fall. Each iteration
draws ``directions`` Gaussian directions δ of the last layer's weights and bias θ, walks
θ ± ν δ and θ itself, and steps θ along the ``top`` directions' score differences, scaled by
their standard deviation. The best θ walked so far is saved as a model after each
iteration.

A search folder holds:

- ``search.json``, the settings;
- ``log.jsonl``, one line per iteration: the score of θ as the iteration found it (after
  ``updates`` steps), its CoT change per setting and its speed errors;
- ``state.npz``: θ, the best θ and its score, the iteration and the direction generator's
  state. ``--resume`` goes on from it and gives what an uninterrupted search gives;
- ``model.zip`` with its statistics: the best model, for ``evaluate.py --model``.

Run as ``python -m hexapod_env.rl.search --model <residual model.zip> --out <folder>``.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

SEARCH_FILE = "search.json"
STATE_FILE = "state.npz"
LOG_FILE = "log.jsonl"
SPEED_CHARGE = 100.0
"""Score charged per unit of relative speed error beyond the margin [%]."""
FALL_CHARGE = 10.0
"""Score charged per fallen episode [%]."""
OBJECTIVES = ("mean", "worst")
"""How a candidate's CoT changes over the settings make its score."""


@dataclass(frozen=True)
class SearchConfig:
    """A search's settings (saved as its ``search.json``).

    Attributes:
        model: The residual policy's ``model.zip`` it starts from (statistics beside it).
        speeds: Commanded speeds of the settings scored [m/s].
        slopes: Slopes of the settings scored [deg].
        seed: Seed of every episode (a training seed) and of the directions [-].
        directions: Directions drawn per iteration [-], >= 1.
        top: Directions, by their better side's score, that make the step [-], in
            [1, directions].
        noise: Size ν of a direction in the last layer's units [-], > 0.
        step_size: Step α of the update [-], > 0.
        iterations: Iterations to run in all [-], >= 1.
        speed_margin: Relative speed error a setting may have free [-], in [0, 0.5).
        env_kwargs: The env's keyword arguments for every episode.
        max_steps: Steps per episode (None: the env's episode length).
        objective: "mean": the score takes the mean CoT change over the settings; "worst":
            the largest, so that no setting may lose what another gains.
        reference: The model whose episodes the CoT changes are against ("": ``model``).
    """

    model: str
    speeds: tuple[float, ...] = (0.1, 0.2, 0.3)
    slopes: tuple[float, ...] = (0.0, 10.0)
    seed: int = 0
    directions: int = 8
    top: int = 4
    noise: float = 0.01
    step_size: float = 0.003
    iterations: int = 10
    speed_margin: float = 0.045
    env_kwargs: dict = field(default_factory=lambda: {"qp_every": 4})
    max_steps: int | None = None
    objective: str = "mean"
    reference: str = ""

    def __post_init__(self):
        positive_int = {"directions": self.directions, "iterations": self.iterations}
        for name, value in positive_int.items():
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if isinstance(self.top, bool) or not isinstance(self.top, int):
            raise ValueError(f"top must be an integer, got {self.top!r}")
        if not 1 <= self.top <= self.directions:
            raise ValueError(
                f"top must be within [1, directions={self.directions}], got {self.top}"
            )
        for name in ("noise", "step_size"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.speed_margin) and 0 <= self.speed_margin < 0.5):
            raise ValueError(f"speed_margin must be within [0, 0.5), got {self.speed_margin!r}")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        if not self.speeds or not self.slopes:
            raise ValueError("speeds and slopes must each hold at least one value")

    @property
    def settings(self) -> list[tuple[float, float]]:
        """(speed [m/s], slope [deg]) of every setting scored."""
        return [(v, a) for v in self.speeds for a in self.slopes]


_LOADED: dict = {}
"""Per process: model path → its loaded PolicyAgent, loaded once per worker."""


def _policy(path: str):
    """The policy of ``path`` with the statistics beside it, loaded once per process."""
    if path not in _LOADED:
        from hexapod_env.rl.model_files import find_statistics
        from hexapod_env.rl.policy_agent import PolicyAgent

        _LOADED[path] = PolicyAgent(path, find_statistics(Path(path))).load()
    return _LOADED[path]


def last_layer(model) -> np.ndarray:
    """A PPO policy's last layer as one array θ: its weights with the bias as the last
    column, shape (action size, features + 1)."""
    net = model.policy.action_net
    weight = net.weight.detach().numpy().astype(np.float64)
    return np.column_stack([weight, net.bias.detach().numpy().astype(np.float64)])


def set_last_layer(model, theta: np.ndarray) -> None:
    """Write θ (:func:`last_layer`'s layout) into a PPO policy's last layer."""
    import torch

    net = model.policy.action_net
    with torch.no_grad():
        net.weight.copy_(torch.as_tensor(theta[:, :-1], dtype=torch.float32))
        net.bias.copy_(torch.as_tensor(theta[:, -1], dtype=torch.float32))


@dataclass(frozen=True)
class _Job:
    cfg: SearchConfig
    model: str
    theta: np.ndarray
    speed: float
    slope: float


def walk(job: _Job) -> tuple[float, float, bool]:
    """One candidate's episode in one setting: its CoT, relative speed error and fall."""
    from hexapod_env.rl.episodes import Setting, run_episode

    agent = _policy(job.model)  # the candidate: that policy with last layer θ
    set_last_layer(agent.model, job.theta)
    row = run_episode(
        agent.residual.env_id,
        agent,
        Setting(job.speed, job.slope),
        job.cfg.seed,
        job.cfg.env_kwargs,
        job.cfg.max_steps,
    )
    commanded = row.get("commanded_speed", job.speed)
    return float(row["cot"]), float(row["achieved_speed"] / commanded - 1), bool(row["fell"])


def changes_pct(walked: list[tuple[float, float, bool]], base: list[float]) -> list[float]:
    """Each setting's CoT change against ``base`` [%] (:func:`walk`'s results, in order)."""
    return [100.0 * (c / b - 1.0) for (c, _, _), b in zip(walked, base, strict=True)]


def score(walked: list[tuple[float, float, bool]], base: list[float], cfg: SearchConfig):
    """A candidate's score and its CoT change against ``base`` [%] over its settings'
    episodes (:func:`walk`'s results, in the order of ``base``): the mean change, or the
    largest for the "worst" objective."""
    changes = changes_pct(walked, base)
    change = float(np.mean(changes) if cfg.objective == "mean" else np.max(changes))
    margin = cfg.speed_margin
    if not math.isfinite(change):
        change = math.inf
    slow = sum(SPEED_CHARGE * max(abs(e) - margin, 0.0) for _, e, _ in walked)
    falls = sum(FALL_CHARGE for *_, fell in walked if fell)
    return -change - slow - falls, change


class SearchError(RuntimeError):
    """An episode of the search raised (its traceback in the message)."""


def _walk_all(
    cfg: SearchConfig, thetas: list, runner, progress: bool, desc: str, model: str = ""
) -> list:
    """Each θ's episodes at every setting, as the policy of ``model`` (default
    ``cfg.model``) with that last layer."""
    jobs = [_Job(cfg, model or cfg.model, t, v, a) for t in thetas for v, a in cfg.settings]
    results, failures = runner.map(walk, jobs, desc=desc, progress=progress)
    if failures:
        raise SearchError(f"{len(failures)} episodes raised; the first: {failures[0].error}")
    n = len(cfg.settings)
    return [results[i * n : (i + 1) * n] for i in range(len(thetas))]


def run_search(cfg: SearchConfig, out: Path, runner, progress: bool = True) -> dict:
    """Run (or, where ``out`` holds a state, go on with) a search; returns the best
    candidate's record: ``updates`` (the steps θ had taken, 0 for the start model),
    ``score`` and ``change_pct`` (its mean CoT change against the start [%]).

    Raises:
        ValueError: a model that is not a residual policy, or a state of other settings.
        SearchError: an episode raised (the state of the last whole iteration is kept).
    """
    from hexapod_env.rl.model_files import load_model

    out = Path(out)
    start = load_model(cfg.model)
    residual = _check_residual("--model", cfg.model, start)
    _check_env(cfg, residual)
    if cfg.reference:
        other = _check_residual("--reference", cfg.reference, load_model(cfg.reference))
        other.check_env(residual.env_id, residual.structure, f"--reference {cfg.reference}")
    state = _read_state(out, cfg)
    if state is None:  # nothing is written before the start has walked
        theta = last_layer(start)
        rng = np.random.default_rng(cfg.seed)
        start_walk = _walk_all(cfg, [theta], runner, progress, "start")[0]
        base_walk = start_walk
        if cfg.reference:
            own = last_layer(load_model(cfg.reference))
            base_walk = _walk_all(cfg, [own], runner, progress, "reference", cfg.reference)[0]
        _check_base(cfg, base_walk)
        base = [c for c, _, _ in base_walk]
        best_score, best_change = score(start_walk, base, cfg)
        state = {
            "theta": theta,
            "best_theta": theta.copy(),
            "best": {"updates": 0, "score": best_score, "change_pct": best_change},
            "base": base,
            "iteration": 0,
            "rng": rng.bit_generator.state,
        }
        out.mkdir(parents=True, exist_ok=True)
        (out / SEARCH_FILE).write_text(json.dumps(asdict(cfg), indent=2))
        _save_model(start, state["best_theta"], cfg, out)
        _write_state(out, state)
    rng = np.random.default_rng()
    rng.bit_generator.state = state["rng"]
    for it in range(state["iteration"], cfg.iterations):
        record = _iterate(cfg, state, rng, runner, progress, it)
        if record["new_best"]:
            _save_model(start, state["best_theta"], cfg, out)
        with open(out / LOG_FILE, "a") as f:
            f.write(json.dumps(record) + "\n")
        state.update(iteration=it + 1, rng=rng.bit_generator.state)
        _write_state(out, state)
    return state["best"]


def _iterate(cfg: SearchConfig, state: dict, rng, runner, progress: bool, it: int) -> dict:
    """One iteration: walk θ and θ ± ν δ, keep θ where it is the best so far, step θ;
    updates ``state`` and returns the iteration's log record."""
    theta, n = state["theta"], cfg.directions
    deltas = rng.standard_normal((n, *theta.shape))
    thetas = [theta, *(theta + cfg.noise * d for d in deltas)]
    thetas += [theta - cfg.noise * d for d in deltas]
    walked = _walk_all(cfg, thetas, runner, progress, f"iteration {it + 1}")
    scored = [score(w, state["base"], cfg) for w in walked]
    (center, change), scores = scored[0], [s for s, _ in scored]
    plus, minus = scores[1 : 1 + n], scores[1 + n :]
    new_best = center > state["best"]["score"]
    if new_best:
        state["best_theta"] = theta.copy()
        state["best"] = {"updates": it, "score": center, "change_pct": change}
    better = [max(p, m) for p, m in zip(plus, minus, strict=True)]
    order = np.argsort([-b for b in better], kind="stable")[: cfg.top]
    spread = float(np.std([plus[k] for k in order] + [minus[k] for k in order]))
    if spread > 0:
        step = sum((plus[k] - minus[k]) * deltas[k] for k in order)
        state["theta"] = theta + cfg.step_size / (cfg.top * spread) * step
    return {
        "iteration": it + 1,
        "updates": it,
        "score": center,
        "change_pct": change,
        "changes_pct": changes_pct(walked[0], state["base"]),
        "speed_errors": [e for _, e, _ in walked[0]],
        "best_side_scores": better,
        "new_best": bool(new_best),
    }


def _check_residual(flag: str, path: str, model):
    """The model's residual; ValueError naming ``flag`` for a model that is none."""
    from hexapod_env.rl.residual import residual_of

    residual = residual_of(model, f"{flag} {path}")
    if residual is None:
        raise ValueError(
            f"{flag} {path}: not a residual policy (train one with train.py --residual-of)"
        )
    if not hasattr(model.policy, "action_net"):
        raise ValueError(f"{flag} {path}: not a PPO policy with an action_net layer")
    return residual


def _check_env(cfg: SearchConfig, residual) -> None:
    """Make the env once with ``cfg.env_kwargs`` and check the residual against it: a bad
    keyword or value, or kwargs that change the observation's layout, are refused here,
    naming ``--env-kwargs``, not deep inside a worker."""
    import gymnasium as gym

    reserved = sorted({"speed", "slope_deg", "render_mode"} & set(cfg.env_kwargs))
    if reserved:
        raise ValueError(f"--env-kwargs: {reserved} are set by the search itself")
    try:
        env = gym.make(residual.env_id, **cfg.env_kwargs)
    except (TypeError, ValueError) as e:
        raise ValueError(f"--env-kwargs {cfg.env_kwargs}: {e}") from None
    try:
        structure = env.unwrapped.observation_structure
    finally:
        env.close()
    residual.check_env(residual.env_id, structure, f"--env-kwargs {cfg.env_kwargs}")


def _check_base(cfg: SearchConfig, walked: list) -> None:
    """Refuse a reference that fell or walked no distance at a setting: no change against
    it would mean anything."""
    for (v, a), (cot, _, fell) in zip(cfg.settings, walked, strict=True):
        if fell or not (math.isfinite(cot) and cot > 0):
            raise ValueError(
                f"the reference model's episode at {v:g} m/s, {a:g}° fell or walked no "
                f"distance (CoT {cot!r}); choose settings where it walks"
            )


def _read_state(out: Path, cfg: SearchConfig) -> dict | None:
    """The state saved in ``out``, or None where there is none yet."""
    path = out / STATE_FILE
    if not path.is_file():
        return None
    saved = json.loads((out / SEARCH_FILE).read_text())
    if saved != json.loads(json.dumps(asdict(cfg))) | {"iterations": saved["iterations"]}:
        raise ValueError(
            f"{out}: a search of other settings ({out / SEARCH_FILE}); only --iterations may change"
        )
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        state = {"theta": z["theta"], "best_theta": z["best_theta"], **meta}
    log = out / LOG_FILE  # a line written after the last saved state is walked again
    lines = log.read_text().splitlines(keepends=True) if log.is_file() else []
    log.write_text("".join(lines[: state["iteration"]]))
    return state


def _write_state(out: Path, state: dict) -> None:
    """Write the state in one rename, so that a Ctrl-C never leaves half of it."""
    meta = {k: state[k] for k in ("best", "base", "iteration", "rng")}
    tmp = out / (STATE_FILE + ".new.npz")
    np.savez(tmp, theta=state["theta"], best_theta=state["best_theta"], meta=json.dumps(meta))
    tmp.replace(out / STATE_FILE)


def _save_model(start, theta: np.ndarray, cfg: SearchConfig, out: Path) -> None:
    """The start model with last layer ``theta`` as ``out/model.zip``, with the start's
    statistics files beside it."""
    from hexapod_env.rl.model_files import find_statistics
    from hexapod_env.rl.run_folder import vecnormalize_for

    set_last_layer(start, theta)
    start.save(out / "model.zip")
    model = Path(cfg.model)  # beside a shipped or final model, or a checkpoint's own
    for suffix, found in ((".npz", find_statistics(model)), (".pkl", vecnormalize_for(model))):
        if found is not None:
            shutil.copy(found, out / f"vecnormalize{suffix}")


def main(argv: list[str] | None = None) -> int:
    from hexapod_env.experiments.runners import LocalRunner
    from hexapod_env.rl.cli_args import env_kwargs

    p = argparse.ArgumentParser(
        prog="python -m hexapod_env.rl.search",
        description="Random search (ARS) over a residual policy's last layer, scored by its "
        "deterministic episodes' CoT against the start model at each grid setting.",
    )
    p.add_argument("--model", required=True, help="residual policy model.zip to start from")
    p.add_argument("--out", required=True, help="search folder (with --resume: go on in it)")
    p.add_argument("--resume", action="store_true", help="go on with the search in --out")
    p.add_argument("--speeds", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    p.add_argument("--slopes", type=float, nargs="+", default=[0.0, 10.0])
    p.add_argument("--iterations", type=int, default=10, help="iterations in all (default 10)")
    p.add_argument("--directions", type=int, default=8)
    p.add_argument("--top", type=int, default=4)
    p.add_argument("--noise", type=float, default=0.01)
    p.add_argument("--step-size", type=float, default=0.003)
    p.add_argument("--speed-margin", type=float, default=0.045)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--objective", choices=OBJECTIVES, default="mean")
    p.add_argument(
        "--reference", default="", help="model the CoT changes are against (default --model)"
    )
    p.add_argument("--env-kwargs", type=env_kwargs, default={"qp_every": 4})
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not args.resume:
        raise SystemExit(f"error: --out {out} exists; pass --resume to go on with its search")
    if args.resume and not (out / STATE_FILE).is_file():
        raise SystemExit(f"error: --resume: no search state in {out}")
    if args.max_steps is not None and args.max_steps < 1:
        raise SystemExit(f"error: --max-steps must be >= 1, got {args.max_steps}")
    for flag, path in (("--model", args.model), ("--reference", args.reference)):
        if path and not Path(path).is_file():
            raise SystemExit(f"error: {flag} {path}: no such file")
    from hexapod_env.rl.evaluate_cli import check_grid

    try:
        check_grid(args.speeds, args.slopes)
        cfg = SearchConfig(
            model=str(args.model),
            speeds=tuple(args.speeds),
            slopes=tuple(args.slopes),
            seed=args.seed,
            directions=args.directions,
            top=args.top,
            noise=args.noise,
            step_size=args.step_size,
            iterations=args.iterations,
            speed_margin=args.speed_margin,
            env_kwargs=args.env_kwargs,
            max_steps=args.max_steps,
            objective=args.objective,
            reference=args.reference,
        )
        best = run_search(cfg, out, LocalRunner(args.workers), not args.no_progress)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    except KeyboardInterrupt:
        print(
            f"interrupted: SIGINT; the state after the last whole iteration is in {out}; "
            "go on with the same command and --resume",
            file=sys.stderr,
        )
        return 130
    except SearchError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps(best))
    print(f"best model: {out / 'model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
