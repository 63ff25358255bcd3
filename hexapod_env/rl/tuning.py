"""The tuned-constant baseline: the best fixed action per setting, by black-box search.

An expert's first question about a learned gait policy is whether simply tuning the constant
parameters would do as well. :func:`tune_constant` answers it per setting with a coordinate
scan of the action box followed by CMA-ES (pycma), with the energy QP underneath, on a
training seed (the held-out evaluation seeds of :mod:`hexapod_env.rl.evaluation` are never used).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from hexapod_env.checks import is_real
from hexapod_env.rl.episodes import ConstantAgent, Setting, run_episode
from hexapod_env.rl.evaluation_report import SPEED_TOLERANCE

INFEASIBLE = 1e3
"""Search score offset of a candidate that fell or missed the speed by more than 5 % [-]; its
violation is added, so the search still moves towards the feasible set."""
TUNE_SIGMA = 0.3
"""Initial CMA-ES step size, in action units ([-1, 1] box), around the scan's best point."""
SCAN_LEVELS = (-1.0, -0.5, 0.5, 1.0)
"""Values each action component takes in the coordinate scan, the others at zero."""


def episode_steps(env_id: str, steps: int | None, max_steps: int | None = None) -> int:
    """Candidate episode length: ``steps``, else the env's own episode length, capped by
    ``max_steps`` [env steps]."""
    if steps is None:
        steps = gym.spec(env_id).max_episode_steps or 16
    return min(steps, max_steps) if max_steps else steps


def tune_constant(
    env_id: str,
    setting: Setting,
    env_kwargs: dict,
    candidates: int,
    seed: int = 0,
    steps: int | None = None,
    sigma: float = TUNE_SIGMA,
    on_candidate=None,
    seeds: int = 1,
) -> np.ndarray:
    """Best fixed action on training seeds: minimum CoT with no fall and the achieved speed
    within 5 % of the command.

    The search spends ``candidates`` candidates, each scored on ``seeds`` episodes of
    ``steps`` env steps (None: the env's own episode length, so a candidate pays for its
    posture change over as many steps as a held-out episode does), on the training seeds
    ``seed`` … ``seed + seeds - 1``. One seed tunes to one episode of a setting; several
    make it the best single constant of a setting whose episodes differ (a terrain course,
    a speed schedule or a robot drawn per episode), scored by the mean CoT over them:

    1. the zero action (the nominal plan), so the result is never worse than it there;
    2. where the budget allows (``candidates`` >= :func:`scan_budget` = 4 n + 2 for n action
       components), a coordinate scan: each component at :data:`SCAN_LEVELS` with the
       others at zero, then the combination of every component's best level;
    3. CMA-ES from the best point so far with step size ``sigma``, for the rest.

    A candidate that falls or misses the speed in any of its episodes scores
    :data:`INFEASIBLE` plus its mean violation (1 for a fall, plus the relative speed error
    beyond 5 %): where no candidate is feasible,
    the least infeasible one is returned. ``on_candidate`` (no arguments) is called after
    each scored candidate, e.g. to move a progress bar.

    Raises:
        ValueError: ``candidates``, ``steps`` or ``seeds`` below 1, or ``sigma`` outside
            (0, 1].
    """
    steps = episode_steps(env_id, steps)
    if candidates < 1 or steps < 1 or seeds < 1:
        raise ValueError(
            f"candidates, steps and seeds must be >= 1, got {candidates}, {steps}, {seeds}"
        )
    if not 0.0 < sigma <= 1.0:
        raise ValueError(f"sigma must be in (0, 1] (the action box is [-1, 1]), got {sigma}")
    search = _Search(env_id, setting, env_kwargs, seed, steps, candidates, on_candidate, seeds)
    n = search.n
    zero = search.score(np.zeros(n))
    if candidates >= scan_budget(n):
        _coordinate_scan(search, zero)
    if search.left >= 2:
        _cma(search, sigma)
    return search.best.astype(np.float32)


def scan_budget(n: int) -> int:
    """Candidates a search needs for its coordinate scan of an ``n``-D action: the zero
    action, :data:`SCAN_LEVELS` per component and their combination (4 n + 2)."""
    return len(SCAN_LEVELS) * n + 2


def scan_note(n: int, candidates: int) -> str | None:
    """What a user should know about a budget too small for the coordinate scan, or None."""
    if 0 < candidates < scan_budget(n):
        return (
            f"--tune {candidates} is below the {scan_budget(n)} candidates the coordinate scan "
            f"of this {n}-D action needs: the search is the zero action then CMA-ES only"
        )
    return None


class _Search:
    """Scores candidates within a budget and keeps the best one."""

    def __init__(
        self, env_id, setting, env_kwargs, seed, steps, candidates, on_candidate=None, seeds=1
    ):
        self.env_id, self.setting, self.env_kwargs = env_id, setting, env_kwargs
        self.seed, self.steps, self.left, self.seeds = seed, steps, candidates, seeds
        self.on_candidate = on_candidate
        env = gym.make(env_id)
        self.n = env.action_space.shape[0]
        env.close()
        self.best, self.best_score = np.zeros(self.n), math.inf

    def score(self, a: np.ndarray) -> float:
        """Mean CoT of a feasible candidate over the seeds, else INFEASIBLE + its mean
        violation (one candidate of budget)."""
        cots, violations = [], []
        for k in range(self.seeds):
            res = run_episode(
                self.env_id,
                ConstantAgent(a),
                self.setting,
                self.seed + k,
                self.env_kwargs,
                self.steps,
            )
            commanded = res["commanded_speed"]  # the setting's, unless a schedule steps it
            miss = abs(res["achieved_speed"] - commanded) / commanded
            violations.append(float(res["fell"]) + max(miss - SPEED_TOLERANCE, 0.0))
            cots.append(float(res["cot"]))
        self.left -= 1
        if self.on_candidate is not None:
            self.on_candidate()
        if max(violations) == 0.0 and all(math.isfinite(c) for c in cots):
            f = float(np.mean(cots))
        else:
            f = INFEASIBLE + float(np.mean(violations))
        if f < self.best_score:
            self.best, self.best_score = np.array(a, dtype=float), f
        return f


def _coordinate_scan(search: _Search, zero: float) -> None:
    """Each component alone at every scan level, then the per-component best levels together."""
    combined = np.zeros(search.n)
    for i in range(search.n):
        best_level, best_f = 0.0, zero
        for level in SCAN_LEVELS:
            a = np.zeros(search.n)
            a[i] = level
            f = search.score(a)
            if f < best_f:
                best_level, best_f = level, f
        combined[i] = best_level
    if np.count_nonzero(combined) > 1:  # a single non-zero component was scored already
        search.score(combined)


def _cma(search: _Search, sigma: float) -> None:
    """CMA-ES (pycma) inside the [-1, 1] box from the best point so far."""
    import cma

    popsize = min(4 + int(3 * math.log(search.n)), search.left)
    es = cma.CMAEvolutionStrategy(
        search.best.clip(-1, 1),
        sigma,
        {"bounds": [-1, 1], "popsize": popsize, "seed": search.seed + 1, "verbose": -9},
    )
    while search.left > 0:
        xs = es.ask()[: search.left]
        fs = [search.score(np.asarray(x)) for x in xs]
        if len(xs) == popsize:
            es.tell(xs, fs)


@dataclass(frozen=True)
class TuneJob:
    """Tuned-constant search for one setting (see :func:`tune_constant`)."""

    env_id: str
    setting: Setting
    env_kwargs: dict
    candidates: int
    max_steps: int | None = None
    steps: int | None = None
    seeds: int = 1


def run_tune_job(job: TuneJob, on_candidate=None) -> list[float]:
    steps = episode_steps(job.env_id, job.steps, job.max_steps)
    best = tune_constant(
        job.env_id,
        job.setting,
        job.env_kwargs,
        job.candidates,
        steps=steps,
        on_candidate=on_candidate,
        seeds=job.seeds,
    )
    return best.tolist()


def run_tune_jobs(runner, jobs: list[TuneJob], progress: bool = True):
    """Every search on ``runner``, with a progress bar that counts candidates: one by one
    where the searches run in this process, a search's whole budget as it finishes where
    they run in other processes or on Ray. Returns the runner's (results, failures)."""
    from functools import partial

    from tqdm import tqdm

    from hexapod_env.experiments.runners import LocalRunner

    total = sum(j.candidates for j in jobs)
    with tqdm(total=total, desc="tuning", unit="candidate", disable=not progress) as bar:
        if isinstance(runner, LocalRunner) and runner.workers == 1:
            fn, on_result = partial(run_tune_job, on_candidate=lambda: bar.update(1)), None
        else:
            fn = run_tune_job

            def on_result(i, _):
                bar.update(jobs[i].candidates)

        return runner.map(fn, jobs, desc="tuning", progress=False, on_result=on_result)


TUNED_FILE = "tuned_actions.json"
"""Where :func:`hexapod_env.rl.evaluation.evaluate` writes a results folder's tuned constants."""


def _canonical(kwargs: dict) -> dict:
    """Env kwargs as JSON gives them back (tuples as lists), for comparison."""
    return json.loads(json.dumps(kwargs, sort_keys=True))


def save_tuned(
    out_dir: Path, env_id: str, actions: dict, env_kwargs: dict | None = None, seeds: int = 1
) -> Path:
    """Write the tuned constant of every setting (``{Setting: action}``) to ``out_dir``, with
    the env id and env kwargs they were tuned under and the training seeds each candidate was
    scored on."""
    rows = [
        {"speed": s.speed, "slope": s.slope, "action": np.asarray(a, float).tolist()}
        for s, a in actions.items()
    ]
    path = Path(out_dir) / TUNED_FILE
    record = {
        "env_id": env_id,
        "env_kwargs": _canonical(env_kwargs or {}),
        "tune_seeds": seeds,
        "settings": rows,
    }
    path.write_text(json.dumps(record, indent=2))
    return path


def load_tuned(
    folder: Path,
    env_id: str,
    settings: list[Setting],
    env_kwargs: dict | None = None,
    action_space=None,
) -> dict:
    """The tuned constants an earlier evaluation found, for reuse without a new search.

    Constants tuned under other env kwargs (another friction, ``qp_every``, controller...)
    are the best fixed actions of another problem and are refused. A file written before the
    kwargs were recorded (no ``"env_kwargs"`` key) is refused too: nothing says what it was
    tuned under. Whoever knows can add ``"env_kwargs": {...}`` to it by hand.

    Args:
        action_space: The env's action space (a Gymnasium ``Box``); when given, every
            constant must have its shape, be finite and lie within its bounds.

    Raises:
        ValueError: no tuned constants in ``folder``, a file that is not JSON or lacks its
            keys, another env id, other or unrecorded env kwargs, a missing setting, or a
            constant that does not fit ``action_space``; the message names ``--tuned-from``
            and the file.
    """
    path = Path(folder) / TUNED_FILE
    where = f"--tuned-from {folder}: {path}"
    if not path.is_file():
        raise ValueError(f"--tuned-from {folder}: no {TUNED_FILE} there")
    _, tuned_kwargs, found = read_tuned(path, env_id, where)
    if tuned_kwargs is None:
        raise ValueError(
            f"--tuned-from {folder}: {path} does not record the env kwargs it was tuned under "
            '(written before they were recorded); tune again, or add the "env_kwargs" it '
            "was tuned with to the file"
        )
    wanted = _canonical(env_kwargs or {})
    if not isinstance(tuned_kwargs, dict) or _canonical(tuned_kwargs) != wanted:
        raise ValueError(
            f"--tuned-from {folder}: tuned under --env-kwargs {json.dumps(tuned_kwargs)}, "
            f"not {json.dumps(wanted)}; constants tuned for other env settings do not carry over"
        )
    missing = [s for s in settings if s not in found]
    if missing:
        raise ValueError(f"--tuned-from {folder}: no tuned constant for {missing}")
    if action_space is not None:
        for s in settings:
            check_constant(where, s, found[s], action_space)
    return {s: found[s] for s in settings}


def read_tuned(
    path: Path, env_id: str, where: str, also: tuple[str, ...] = ()
) -> tuple[str, dict | None, dict]:
    """The env id it was tuned on, the env kwargs (None where the file does not record them)
    and the ``{Setting: action}`` rows of a tuned-constants file, which must be of ``env_id``
    or one of ``also``.

    Raises:
        ValueError: a file that does not read or is not JSON, lacks its keys, or is of
            another env id; the message starts with ``where``.
    """
    return parse_tuned(read_record(path, where), env_id, where, also)


def read_record(path: Path, where: str):
    """A tuned-constants file's JSON, as read (unchecked).

    Raises:
        ValueError: starting with ``where``, a file that does not read or is not JSON.
    """
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{where} is not JSON (or does not read): {e}") from None


def parse_tuned(
    data, env_id: str, where: str, also: tuple[str, ...] = ()
) -> tuple[str, dict | None, dict]:
    """:func:`read_tuned` of a tuned-constants record already read (a dict, as the file holds
    it).

    Raises:
        ValueError: not such a record, or one of another env id; the message starts with
            ``where``.
    """
    if not isinstance(data, dict) or not isinstance(data.get("env_id"), str):
        raise ValueError(f'{where} is not a tuned-constants file (no "env_id")')
    if data["env_id"] != env_id and data["env_id"] not in also:
        wanted = " or ".join((env_id, *also))
        raise ValueError(f"{where}: tuned on {data['env_id']}, not {wanted}")
    found = {}
    rows = data.get("settings")
    for r in rows if isinstance(rows, list) and rows else [None]:
        try:
            numbers = (r["speed"], r["slope"], *r["action"])  # JSON numbers, not strings
            if not all(is_real(v) for v in numbers) or not isinstance(r["action"], list):
                raise TypeError
            setting, action = (
                Setting(float(r["speed"]), float(r["slope"])),
                np.array(r["action"], float),
            )
        except (KeyError, TypeError, ValueError):
            raise ValueError(
                f'{where}: "settings" must be a non-empty list of {{"speed", "slope", '
                f'"action"}} objects with numbers, got {r!r}'
            ) from None
        found[setting] = action
    return data["env_id"], data.get("env_kwargs"), found


def check_constant(where: str, setting: Setting, action: np.ndarray, action_space) -> None:
    """Raise ValueError unless ``action`` has the shape of ``action_space`` (a ``Box``), is
    finite and lies within its bounds; ``where`` names the file in the message."""
    shape = tuple(action_space.shape)
    if action.shape != shape:
        raise ValueError(
            f"{where}: the constant for {setting} has shape {action.shape}, the env's "
            f"actions {shape}"
        )
    low, high = action_space.low, action_space.high
    if not np.all(np.isfinite(action)) or np.any(action < low) or np.any(action > high):
        raise ValueError(
            f"{where}: the constant for {setting} must be finite and within the action box "
            f"[{low.min():g}, {high.max():g}], got {action.tolist()}"
        )
