"""Stable-Baselines3 training on the ElSpider environments (driven by ``train.py``).

One folder per run: ``config.json`` (the command line and every setting), ``checkpoints/``
(model + ``vecnormalize.pkl`` at each checkpoint), ``best/`` (best model on a held-out eval
env, with its ``vecnormalize.pkl``), ``final/`` and TensorBoard logs under ``tb/`` with the
energy metrics of every episode (energy, CoT, average power, speed error, falls, solver
failures), not only the reward. ``run.json`` records how the run was made (command line,
env id and kwargs, the files it started from with their sha256, package version, git commit;
a resume appends its own record).

Every ``vecnormalize.pkl`` written here gets a ``vecnormalize.npz`` beside it (the same
statistics as plain arrays), which ``evaluate.py`` reads by default without unpickling.

SIGINT (Ctrl-C) and SIGTERM stop the run cleanly: the step in progress finishes, then a
checkpoint (``checkpoints/model_<steps>_steps.zip`` with its statistics and, for SAC, its
replay buffer) and ``final/`` are saved, so ``--resume`` goes on from the interrupted step,
and :class:`InterruptedRunError` says so; a second signal during the saving is ignored.

An error during training (a worker that dies, a policy whose weights became NaN) ends the run
with :class:`TrainingFailedError`: the env workers are stopped, a checkpoint of the model as
it was is saved where its weights are finite, and the error says which, and how to resume.
"""

from __future__ import annotations

import functools
import json
import shutil
import signal
import sys
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

import numpy as np

import hexapod_env  # noqa: F401  (registers the environments)
from hexapod_env.experiments.provenance import run_record, write_run_record
from hexapod_env.rl.model_files import (
    check_finite_weights,
    find_statistics,
    load_statistics,
    nonfinite_weight,
    save_npz_beside,
    verify_manifest,
)
from hexapod_env.rl.residual import RESIDUAL_ATTRIBUTE
from hexapod_env.rl.run_folder import (
    check_resume,
    keep_final,
    replay_buffer_for,
    restore_eval_history,
    resume_statistics,
    vecnormalize_for,
)
from hexapod_env.rl.training_config import (
    CLONE_LOG_STD,
    EVAL_SEED_OFFSET,
    RUN_KEYS,
    TrainConfig,
    check_clone,
    check_counts,
    check_env_id,
    check_env_kwargs,
    check_init_log_std,
    check_residual,
    load_hyperparams,
)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""Signals after which a run saves a resumable checkpoint and ``final/`` and stops."""


class InterruptedRunError(Exception):
    """A run stopped by a signal after saving; ``str()`` says where and how to resume."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum


class TrainingFailedError(Exception):
    """A run that an error stopped during training (its ``__cause__``); ``str()`` names the
    error and the checkpoint saved from the model as it was, if any."""


def _worker_processes(env) -> list:
    """The worker processes under a VecEnv and its wrappers (none for an in-process one)."""
    while hasattr(env, "venv"):
        env = env.venv
    return list(getattr(env, "processes", ()))


def close_vec_envs(*envs, kill: bool = False) -> None:
    """Close VecEnvs whatever state their workers are in. With ``kill`` (a run that failed)
    the workers are killed first: one that died, or that waits on a step the run will never
    collect, cannot close through its pipe, and they ignore SIGTERM
    (:func:`ignore_stop_signals`), which multiprocessing sends to them at exit and then
    waits. A close that fails also kills the workers left."""
    for env in envs:
        if env is None:
            continue
        workers = _worker_processes(env)
        if kill:
            _kill(workers)
        try:
            env.close()
        except Exception:  # noqa: BLE001 - a dead worker's pipe fails in several ways
            _kill(workers)


def _kill(processes: list) -> None:
    """SIGKILL each process still alive, and wait for it."""
    for process in processes:
        if process.is_alive():
            process.kill()
        process.join(timeout=10)


def ignore_stop_signals(env):
    """Applied to each env inside its SubprocVecEnv worker: the worker leaves SIGINT and
    SIGTERM to the main process (a terminal's Ctrl-C reaches the whole process group), which
    stops the run and closes the workers itself."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    return env


WORKER_START_METHOD = "forkserver"
"""How the SubprocVecEnv workers start: forked from a server process (SB3's default on POSIX),
which :func:`start_worker_server` starts with SIGINT ignored."""


def start_worker_server() -> None:
    """Start the multiprocessing fork server with SIGINT ignored, so that it and every env
    worker forked from it ignore Ctrl-C from birth: a Ctrl-C while they import the package
    and make their envs (a minute with a cold kernel cache) then reaches the main process
    only, which stops the run cleanly, instead of killing a worker with a traceback. A
    server already running is kept; outside the main thread nothing changes."""
    import threading
    from multiprocessing import forkserver

    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, previous)


def _wrapped(env, residual, in_worker: bool):
    """Each env of a training VecEnv: in a worker, deaf to the stop signals
    (:func:`ignore_stop_signals`); for a residual policy, in its
    :class:`~hexapod_env.rl.residual.ResidualAction`."""
    from hexapod_env.rl.residual import wrap_residual

    return wrap_residual(ignore_stop_signals(env) if in_worker else env, residual)


def make_vec_env(
    env_id: str, n_envs: int, seed: int, env_kwargs: dict, subproc: bool, residual=None
):
    """A Monitor-wrapped VecEnv (SubprocVecEnv when ``subproc`` and n_envs > 1), of a
    residual policy's actions where ``residual`` (a :class:`~hexapod_env.rl.residual.Residual`)
    is given."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    sub = subproc and n_envs > 1
    if sub:
        start_worker_server()
    # "module:id" makes every worker process import the package, which registers the ids.
    full_id = env_id if ":" in env_id else f"hexapod_env:{env_id}"
    return sb3_make(
        full_id,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        vec_env_cls=SubprocVecEnv if sub else DummyVecEnv,
        vec_env_kwargs={"start_method": WORKER_START_METHOD} if sub else None,
        wrapper_class=functools.partial(_wrapped, residual=residual, in_worker=sub),
    )


@contextmanager
def stop_on_signals():
    """While inside: SIGINT / SIGTERM set the yielded flag (a one-item list, the signal
    number) instead of raising; the previous handlers come back on exit. Outside the main
    thread (where Python allows no handlers) nothing changes."""
    import threading

    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():  # e.g. a Ray Tune trial
        yield received  # only the main thread may set handlers; the caller's stay in charge
        return

    def handler(signum, frame):
        if not received:
            received.append(signum)

    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield received
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def stopped_before_training(signum: int) -> InterruptedRunError:
    """The error of a run stopped by signal ``signum`` before PPO's first step (nothing to
    save)."""
    name = signal.Signals(signum).name
    return InterruptedRunError(signum, f"{name} before training started: nothing to save")


@contextmanager
def abort_on_signals(received: list[int]):
    """While inside (in the main thread, within :func:`stop_on_signals`): SIGINT / SIGTERM
    raise :class:`InterruptedRunError` at once, as does one that ``received`` already
    holds; the flagging handlers come back on exit. For the start of a run, before any
    step: the envs' workers may take a minute to start, and there is nothing to save."""
    import threading

    def abort(signum):
        raise stopped_before_training(signum)

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if received:
        abort(received[0])
    previous = {
        sig: signal.signal(sig, lambda signum, frame: abort(signum)) for sig in STOP_SIGNALS
    }
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def build_model(cfg: TrainConfig, env, tb_dir: Path):
    from stable_baselines3 import PPO, SAC

    params = {k: v for k, v in cfg.hyperparams.items() if k not in RUN_KEYS}
    cls = PPO if cfg.algo == "ppo" else SAC
    if cfg.resume:
        verify_manifest(cfg.resume)
        try:
            model = cls.load(cfg.resume, env=env, tensorboard_log=str(tb_dir))
        except Exception as e:  # noqa: BLE001 - an edited or broken zip fails in many ways
            msg = f"--resume {cfg.resume}: not a loadable {cls.__name__} model: "
            raise ValueError(msg + f"{type(e).__name__}: {e}") from None
        check_finite_weights(model, f"--resume {cfg.resume}")
        buffer = replay_buffer_for(Path(cfg.resume)) if cfg.algo == "sac" else None
        if buffer is not None:  # else SAC goes on learning from an empty buffer
            model.load_replay_buffer(str(buffer))
        return model
    model = cls(env=env, seed=cfg.seed, tensorboard_log=str(tb_dir), verbose=0, **params)
    if cfg.init_from:
        verify_manifest(cfg.init_from)
        try:
            model.set_parameters(cfg.init_from, exact_match=True)
        except Exception as e:  # noqa: BLE001 - other net shape or spaces, or a broken zip
            msg = f"--init-from {cfg.init_from}: weights do not fit this run: {e}"
            raise ValueError(msg) from e
        check_finite_weights(model, f"--init-from {cfg.init_from}")
        if cfg.init_log_std is not None:
            model.policy.log_std.data.fill_(cfg.init_log_std)
    return model


def clone_table(cfg: TrainConfig):
    """The :class:`~hexapod_env.rl.scheduled.ConstantTable` of ``cfg.clone_from``, read
    before anything of the run is made.

    Raises:
        ValueError: a tuned-constants file that does not fit the env (naming ``--clone-from``).
    """
    import gymnasium as gym

    from hexapod_env.rl.scheduled import ConstantTable

    env = gym.make(cfg.env_id)
    try:
        return ConstantTable.from_file(cfg.clone_from, cfg.env_id, env.action_space)
    finally:
        env.close()


def clone_into(
    cfg: TrainConfig, table, model, env, run: Path, received: list[int], residual: bool = False
) -> None:
    """Clone ``table``'s scheduled constant into ``model`` on the training ``env``
    (:func:`~hexapod_env.rl.imitation.clone_schedule`), and save the cloned policy, its
    statistics and ``clone.json`` in ``<run>/cloned/``, where ``--init-from`` and the
    evaluation take it as any model. For a ``residual`` policy (``table`` all zeros, ``env``
    of the residual's actions) this is the value warm-up, and the correction is then set to
    zero exactly (:func:`~hexapod_env.rl.residual.zero_correction`).

    A signal flagged in ``received`` (:func:`stop_on_signals`) during the walk stops it after
    the vector step under way, with the workers idle (a step's results half read would
    leave them unable to close), by :class:`InterruptedRunError`; one during the fit lets the
    fit end, and the run then stops as training begins, with the clone saved.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.rl.imitation import clone_schedule
    from hexapod_env.rl.scheduled import ScheduledAgent

    structure = env.get_attr("observation_structure")[0]
    log_std = CLONE_LOG_STD if cfg.init_log_std is None else cfg.init_log_std
    bar = None
    if cfg.progress:
        from tqdm import tqdm

        bar = tqdm(desc="cloning", unit="step")

    def progress(steps: int) -> None:
        if received:
            raise stopped_before_training(received[0])
        if bar is not None:
            bar.update(steps - bar.n)

    agent = ScheduledAgent(table, structure)
    report = clone_schedule(model, env, agent, cfg.clone_episodes, log_std, cfg.seed, progress)
    if residual:
        from hexapod_env.rl.residual import zero_correction

        zero_correction(model.policy)
    if bar is not None:
        bar.close()
    out = run / "cloned"
    out.mkdir()
    model.save(out / "model.zip")
    if isinstance(env, VecNormalize):
        env.save(str(out / "vecnormalize.pkl"))
        save_npz_beside(env, out / "vecnormalize.pkl")
    (out / "clone.json").write_text(json.dumps(report.as_dict(), indent=2))
    what = "warmed up the value of the residual on" if residual else "cloned"
    print(
        f"{what} {table.source}: {report.episodes} episodes, {report.env_steps} env steps, "
        f"action RMSE {report.action_rmse:.3g}, {report.wall_s:.0f} s; saved {out}/",
        file=sys.stderr,
    )


def start_residual(cfg: TrainConfig):
    """The :class:`~hexapod_env.rl.residual.Residual` a run trains on, read before anything
    of the run is made: ``--residual-of``'s, else the one recorded in the ``--resume`` or
    ``--init-from`` model, else None (a plain policy).

    Raises:
        ValueError: naming the flag and the file: a table that does not fit the env, or a
            model's residual of another env.
    """
    import gymnasium as gym

    from hexapod_env.rl.residual import RESIDUAL_ATTRIBUTE, Residual
    from hexapod_env.rl.scheduled import ConstantTable

    flag, start = ("--resume", cfg.resume) if cfg.resume else ("--init-from", cfg.init_from)
    if not (cfg.residual_of or start):  # a plain fresh run: no env to make for it
        return None
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    try:
        space, structure = env.action_space, env.unwrapped.observation_structure
    finally:
        env.close()
    if cfg.residual_of:
        table = ConstantTable.from_file(cfg.residual_of, cfg.env_id, space, "--residual-of")
        return Residual(cfg.env_id, table, cfg.residual_scale, structure)
    from stable_baselines3.common.save_util import load_from_zip_file

    where = f"{flag} {start}"
    try:
        data, _, _ = load_from_zip_file(start, load_data=True, device="cpu")
    except Exception as e:  # noqa: BLE001 - an edited data entry fails in many ways
        msg = f"{where}: its data entry does not load: {type(e).__name__}: {e}"
        raise ValueError(msg) from None
    record = (data or {}).get(RESIDUAL_ATTRIBUTE)
    if record is None:
        return None
    residual = Residual.from_record(record, space, where)
    residual.check_env(cfg.env_id, structure, where)
    return residual


def check_start_model(flag: str, model_zip: Path) -> None:
    """Refuse a ``--resume`` / ``--init-from`` model before anything is made: missing, a
    folder, not a readable SB3 zip (truncated, random bytes), or failing its manifest.

    Raises:
        ValueError: naming the flag and the file.
    """
    import zipfile

    if model_zip.is_dir():
        raise ValueError(f"{flag} {model_zip}: is a folder, not a model .zip")
    if not model_zip.is_file():
        raise ValueError(f"{flag} {model_zip}: no such model file")
    try:
        verify_manifest(model_zip)
        with zipfile.ZipFile(model_zip) as z:
            names = set(z.namelist())
            bad = z.testzip()
    except (OSError, zipfile.BadZipFile) as e:
        msg = f"{flag} {model_zip}: not a Stable-Baselines3 model zip (truncated or another file"
        raise ValueError(f"{msg}): {type(e).__name__}: {e}") from None
    except ValueError as e:
        raise ValueError(f"{flag} {model_zip}: {e}") from None
    if bad is not None or not {"data", "policy.pth"} <= names:
        raise ValueError(
            f"{flag} {model_zip}: not a Stable-Baselines3 model zip (a damaged entry {bad!r}, "
            f"or no data / policy.pth among {sorted(names)})"
        )


def warm_start_statistics(venv, model_zip: Path):
    """Copy the observation statistics saved with ``model_zip`` into a new VecNormalize.

    Raises:
        ValueError: no statistics beside the model, or observations of another shape.
    """
    found = find_statistics(model_zip) or vecnormalize_for(model_zip)
    if found is None:
        raise ValueError(f"--init-from {model_zip}: no vecnormalize.npz or .pkl beside it")
    try:  # the .npz where there is one (no code); else the pickle saved with the model
        saved = load_statistics(found)
    except ValueError as e:
        raise ValueError(f"--init-from {model_zip}: {e}") from None
    if saved.mean.shape != venv.obs_rms.mean.shape:
        raise ValueError(f"--init-from {model_zip}: its statistics {found} do not fit this env")
    venv.obs_rms.mean, venv.obs_rms.var = saved.mean.copy(), saved.var.copy()
    venv.obs_rms.count = saved.count
    venv.ret_rms.mean, venv.ret_rms.var = np.float64(saved.ret_mean), np.float64(saved.ret_var)
    venv.ret_rms.count = saved.ret_count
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
        stats = resume_statistics(Path(cfg.resume))
        verify_manifest(stats)
        try:
            env = VecNormalize.load(str(stats), env)
        except Exception as e:  # noqa: BLE001 - a garbage file fails in many ways
            msg = f"--resume {cfg.resume}: statistics file {stats} does not load: "
            raise ValueError(msg + f"{type(e).__name__}: {e}") from None
    elif not wanted:
        return env, eval_env
    else:
        env = VecNormalize(env, gamma=float(cfg.hyperparams["gamma"]))
        if cfg.init_from:
            env = warm_start_statistics(env, Path(cfg.init_from))
    return env, VecNormalize(eval_env, training=False, norm_reward=False)


def train(cfg: TrainConfig, argv: list[str] | None = None) -> Path:
    """Run (or resume) a training run; returns the run folder.

    Raises:
        ValueError: bad settings or input files (nothing is left behind).
        InterruptedRunError: SIGINT or SIGTERM stopped the run, after its checkpoint and ``final/``
            were saved.
        TrainingFailedError: an error stopped training (its ``__cause__``); the env workers
            are stopped, and a checkpoint of the model as it was is saved where its weights
            are finite.
    """
    with stop_on_signals() as received:
        return _train(cfg, argv, received)


def _train(cfg: TrainConfig, argv: list[str] | None, received: list[int]) -> Path:
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    from hexapod_env.rl.callbacks import (
        CheckpointWithNpzCallback,
        EnergyMetricsCallback,
        SameEpisodesEvalCallback,
        SaveBestStateCallback,
        StopOnSignalCallback,
    )

    torch.set_num_threads(1)  # the env step bounds training here; extra threads only contend
    check_env_id(cfg.env_id)
    check_counts(cfg)
    if not cfg.hyperparams:
        cfg.hyperparams = load_hyperparams(cfg.env_id, cfg.algo)
    if cfg.n_envs is None:
        cfg.n_envs = cfg.hyperparams["n_envs"]
        check_counts(cfg)  # the hyperparameter file's n_envs
    n_envs = cfg.n_envs
    run = Path(cfg.run_dir)
    if cfg.resume and cfg.init_from:
        raise ValueError("--resume and --init-from exclude each other")
    check_clone(cfg)
    check_residual(cfg)
    for flag, start in (("--resume", cfg.resume), ("--init-from", cfg.init_from)):
        if start:
            check_start_model(flag, Path(start))
    check_init_log_std(cfg)
    resume_steps = 0
    if cfg.resume:  # into its own run folder, or a new one (e.g. from a shipped model)
        resume_steps = check_resume(run, Path(cfg.resume))
    elif run.exists():
        raise ValueError(f"run folder {run} exists; pick a new --run-dir (or --resume)")
    check_env_kwargs(cfg.env_id, cfg.env_kwargs)
    table = clone_table(cfg) if cfg.clone_from else None
    residual = start_residual(cfg)
    created = not run.exists()
    try:
        run.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--run-dir {run}: cannot create the folder: {e}") from None
    config = write_config(run, cfg, argv)
    env = eval_env = None
    try:
        with abort_on_signals(received):  # nothing trained yet: a signal ends it at once
            env = make_vec_env(
                cfg.env_id, n_envs, cfg.seed, cfg.env_kwargs, subproc=True, residual=residual
            )
            eval_env = make_vec_env(
                cfg.env_id, 1, cfg.seed + EVAL_SEED_OFFSET, cfg.env_kwargs, False, residual
            )
            env, eval_env = normalise(cfg, env, eval_env)
            model = build_model(cfg, env, run / "tb")
            if residual is not None:  # saved with every model, read back by residual_of
                setattr(model, RESIDUAL_ATTRIBUTE, residual.as_record())
        if table is not None:  # a signal stops the walk between vector steps
            clone_into(cfg, table, model, env, run, received)
        elif cfg.residual_of:  # the value warm-up, then zero correction exactly
            clone_into(cfg, residual.table.zeroed(), model, env, run, received, residual=True)
    except Exception:  # bad files or a signal before training: no half-made run left behind
        close_vec_envs(env, eval_env)
        if created:
            shutil.rmtree(run)
        else:
            config.unlink()
        raise
    starts = {
        "resume": cfg.resume or None,
        "init_from": cfg.init_from or None,
        "clone_from": cfg.clone_from or None,
        "residual_of": cfg.residual_of or None,
    }
    if cfg.resume:  # the statistics that were loaded with it
        starts["resume_vecnormalize"] = vecnormalize_for(Path(cfg.resume))
    if cfg.init_from:
        init = Path(cfg.init_from)
        starts["init_from_vecnormalize"] = find_statistics(init) or vecnormalize_for(init)
    record = run_record(argv or sys.argv, cfg.env_id, cfg.env_kwargs, starts, algo=cfg.algo)
    write_run_record(run, record)
    per_env = lambda steps: max(steps // n_envs, 1)  # noqa: E731
    checkpoint = CheckpointWithNpzCallback(
        per_env(cfg.checkpoint_freq),
        str(run / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
        save_replay_buffer=cfg.algo == "sac",
    )
    best = SameEpisodesEvalCallback(
        eval_env,
        cfg.seed + EVAL_SEED_OFFSET,
        best_model_save_path=str(run / "best"),
        log_path=str(run / "eval"),
        eval_freq=per_env(cfg.eval_freq),
        n_eval_episodes=cfg.eval_episodes,
        deterministic=True,
        callback_on_new_best=SaveBestStateCallback(run / "best"),
    )
    if cfg.resume:  # append to the evaluation history; beat its best to replace best/
        restore_eval_history(best, run, cfg.eval_episodes, resume_steps)
    stop = StopOnSignalCallback(received)
    callbacks = CallbackList([stop, EnergyMetricsCallback(), checkpoint, best])
    failed = False
    try:
        try:
            model.learn(
                cfg.total_steps,
                callback=callbacks,
                progress_bar=cfg.progress,
                tb_log_name="run",
                reset_num_timesteps=not cfg.resume,
            )
        except Exception as error:
            received.append(0)  # a signal no longer stops anything: the saving ends first
            failed = True
            raise failed_run(error, cfg, run, model, checkpoint) from error
        return _finish(cfg, run, model, env, checkpoint, received)
    finally:  # the workers stop whatever happened (at exit they would hang the process)
        close_vec_envs(env, eval_env, kill=failed)


def _finish(cfg: TrainConfig, run: Path, model, env, checkpoint, received: list[int]) -> Path:
    """Save ``final/`` (and, after a signal, a checkpoint) once ``learn`` has returned;
    returns the run folder.

    Raises:
        InterruptedRunError: a signal stopped ``learn``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    received.append(0)  # from here on, a signal no longer stops anything: the saving ends first
    interrupted = received[0] if received[0] != 0 else None
    saved = checkpoint.save_now() if interrupted else None
    if cfg.resume:
        keep_final(run)  # the final model before this resume stays, as final-<steps>/
    final = run / "final"
    final.mkdir(exist_ok=True)
    model.save(final / "model.zip")
    if isinstance(env, VecNormalize):
        env.save(str(final / "vecnormalize.pkl"))
        save_npz_beside(env, final / "vecnormalize.pkl")
    if cfg.algo == "sac":
        model.save_replay_buffer(final / "replay_buffer.pkl")
    if interrupted:
        name = signal.Signals(interrupted).name
        raise InterruptedRunError(
            interrupted,
            f"{name} at {model.num_timesteps} env steps: saved the checkpoint {saved} and "
            f"{final}/; go on with: {resume_command(cfg, run, saved)}",
        )
    return run


def resume_command(cfg: TrainConfig, run: Path, checkpoint) -> str:
    """The command line that resumes ``run`` from ``checkpoint``, with the program the user
    ran (``hexapod-train``, ``python train.py`` or ``python -m …``)."""
    from hexapod_env.experiments.provenance import program_name

    program = program_name("train.py")
    program = f"python {program}" if program.endswith(".py") else program
    return (
        f"{program} --env {cfg.env_id} --algo {cfg.algo} --run-dir {run} --resume {checkpoint} "
        f"--total-steps <steps to add>"
    )


def failed_run(error: Exception, cfg: TrainConfig, run: Path, model, checkpoint):
    """The :class:`TrainingFailedError` of a run that ``error`` stopped during training,
    after saving a checkpoint of the model as it was where its weights are all finite (a
    diverged policy's are not: resuming from it would fail the same way)."""
    steps = model.num_timesteps
    what = f"{type(error).__name__} at {steps} env steps: {error}".rstrip(": ")
    if nonfinite_weight(model) is not None:
        return TrainingFailedError(
            f"{what}; the policy's weights are not finite, so no checkpoint was saved (the "
            f"last one in {run / 'checkpoints'}, if any, is from before)"
        )
    try:
        saved = checkpoint.save_now()
    except Exception as e:  # noqa: BLE001 - a full disk, a broken statistics wrapper
        return TrainingFailedError(f"{what}; saving a checkpoint failed too: {e}")
    return TrainingFailedError(
        f"{what}; saved the checkpoint {saved}; go on with: {resume_command(cfg, run, saved)}"
    )


def write_config(run: Path, cfg: TrainConfig, argv: list[str] | None) -> Path:
    """Write ``config.json`` (``config-resume-<n>.json`` for a resume into a run that has one;
    a resume into a new folder writes its config.json) with the command line
    and every setting; returns the file. A resume trains with the checkpoint's own
    hyperparameters, which its file says instead of the YAML's."""
    record = {"argv": argv or sys.argv, **asdict(cfg)}
    if cfg.resume:  # config.json stays the run's first start; a new folder gets its own
        record["hyperparams"] = {
            "from_checkpoint": cfg.resume,
            **{k: cfg.hyperparams[k] for k in RUN_KEYS if k in cfg.hyperparams},
        }
    if cfg.resume and (run / "config.json").exists():
        n = 1
        while (run / f"config-resume-{n}.json").exists():
            n += 1
        file = run / f"config-resume-{n}.json"
    else:
        file = run / "config.json"
    file.write_text(json.dumps(record, indent=2))
    return file
