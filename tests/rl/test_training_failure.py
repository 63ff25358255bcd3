"""train.py stopped by an error during training, with SubprocVecEnv workers: it exits with
one error line and code 1 instead of hanging at exit on the workers (they ignore SIGTERM),
and saves a resumable checkpoint where the model's weights are finite. Real subprocesses of
tiny runs."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml
from conftest import tiny_ppo

import hexapod_env  # noqa: F401 - registers the env ids
from hexapod_env.rl import train_cli as train
from hexapod_env.rl.run_folder import checkpoint_steps, saved_steps

ROOT = Path(__file__).resolve().parents[2]
"""The repository root (the shim train.py)."""
ENV = "hexapod_env/ElSpiderBody-v0"
TINY = tiny_ppo(n_envs=2, n_steps=8, policy_kwargs={"net_arch": [8]})
KWARGS = {"qp_every": 4, "max_episode_steps": 8}


def start(tmp_path: Path, run: Path, *extra: str) -> subprocess.Popen:
    """A tiny two-worker run of ``train.py`` in its own process group."""
    hp = tmp_path / "ppo.yml"
    hp.write_text(yaml.safe_dump({ENV: TINY}))
    cmd = [sys.executable, str(ROOT / "train.py"), "--env", ENV, "--run-dir", str(run)]
    cmd += ["--total-steps", "1000000", "--hyperparams", str(hp), "--no-progress"]
    cmd += ["--checkpoint-freq", "16", "--eval-freq", "1000000", "--eval-episodes", "1"]
    cmd += ["--env-kwargs", json.dumps(KWARGS), *extra]
    return subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip


def children(pid: int) -> list[int]:
    """The process ids whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue  # gone meanwhile
        if parent == pid:
            found.append(int(stat.parent.name))
    return found


def finish(proc: subprocess.Popen, timeout_s: float = 120) -> str:
    """Its stderr once it exits by itself within ``timeout_s`` (a hang fails the test); the
    process group is killed whatever happens."""
    try:
        return proc.communicate(timeout=timeout_s)[1]
    except subprocess.TimeoutExpired:
        pytest.fail(f"train.py still runs {timeout_s} s after the error: it hangs at exit")
    finally:
        if proc.poll() is None:
            import os

            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the workers through /proc")
def test_a_worker_that_dies_ends_the_run_with_a_resumable_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = start(tmp_path, run)
    deadline = time.monotonic() + 240
    while not checkpoint_steps(run):  # training is under way
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no checkpoint within 240 s"
        time.sleep(0.05)
    workers = [w for server in children(proc.pid) for w in children(server)]
    assert len(workers) == 2, workers  # the fork server's two env workers
    import os

    os.kill(workers[0], signal.SIGKILL)  # as the OOM killer ends one
    err = finish(proc)
    assert proc.returncode == 1, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and "env steps" in lines[0] and "saved the checkpoint" in lines[0], err
    saved = Path(lines[0].split("saved the checkpoint ")[1].split(";")[0])
    assert saved.is_file() and saved.parent == run / "checkpoints"
    assert f"--resume {saved}" in lines[0]
    steps = saved_steps(saved)
    assert (run / "checkpoints" / f"model_vecnormalize_{steps}_steps.npz").is_file()
    assert not (run / "final").exists()  # the run did not end
    hp = tmp_path / "ppo.yml"
    argv = ["--env", ENV, "--run-dir", str(run), "--resume", str(saved), "--total-steps", "16"]
    assert train.main([*argv, "--hyperparams", str(hp), "--no-progress"]) == 0
    assert saved_steps(run / "final" / "model.zip") >= steps + 16


def nan_model(tmp_path: Path) -> Path:
    """A model zip of ``ENV`` whose policy weights are all NaN (a diverged run's), with its
    statistics beside it."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.rl.model_files import save_npz_beside
    from hexapod_env.rl.training import make_vec_env

    venv = VecNormalize(make_vec_env(ENV, 1, 0, KWARGS, subproc=False))
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, policy_kwargs={"net_arch": [8]})
    with torch.no_grad():
        for p in model.policy.parameters():
            p.fill_(float("nan"))
    path = tmp_path / "nan" / "model.zip"
    model.save(path)
    venv.save(str(path.parent / "vecnormalize.pkl"))
    save_npz_beside(venv, path.parent / "vecnormalize.pkl")
    venv.close()
    return path


def test_a_model_with_nan_weights_is_refused_before_anything_is_made(tmp_path):
    """A warm start from a diverged model fails in one line naming the flag, the run folder
    is not left behind; evaluation refuses the model the same way."""
    from hexapod_env.rl import evaluate_cli as evaluate

    bad = nan_model(tmp_path)
    run = tmp_path / "run"
    err = finish(start(tmp_path, run, "--init-from", str(bad)))
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert lines == [f"error: --init-from {bad}: the policy's weights are not finite "
                     "(log_std)"], err  # fmt: skip
    assert "Traceback" not in err and not run.exists(), err
    out = tmp_path / "cmp"
    cli = ["compare", "--env", ENV, "--speeds", "0.1", "--slopes", "0", "--episodes", "1"]
    with pytest.raises(SystemExit, match=f"model {bad}: the policy's weights are not finite"):
        evaluate.main([*cli, "--model", str(bad), "--out", str(out)])
    assert not out.exists()


def test_a_policy_that_diverges_during_training_fails_without_a_checkpoint(tmp_path, monkeypatch):
    """The weights turn NaN and the step fails, in the middle of a two-worker run: no
    checkpoint of the NaN model, the error says so with its cause, and no worker is left."""
    import multiprocessing

    from hexapod_env.rl.callbacks import EnergyMetricsCallback
    from hexapod_env.rl.training import TrainingFailedError
    from hexapod_env.rl.training import train as run_training
    from hexapod_env.rl.training_config import TrainConfig

    calls = []

    def diverge(self) -> bool:
        calls.append(self.num_timesteps)
        if len(calls) == 12:  # 24 env steps, past the first update (8 of each env)
            with torch.no_grad():
                for p in self.model.policy.parameters():
                    p.fill_(float("nan"))
            raise RuntimeError("the update diverged")
        return True

    monkeypatch.setattr(EnergyMetricsCallback, "_on_step", diverge)
    run = tmp_path / "run"
    cfg = TrainConfig(
        ENV, run_dir=str(run), total_steps=1000, n_envs=2, env_kwargs=KWARGS,
        hyperparams=dict(TINY), eval_freq=10**6, eval_episodes=1, checkpoint_freq=10**6,
        progress=False,
    )  # fmt: skip
    with pytest.raises(TrainingFailedError) as failed:
        run_training(cfg)
    message = str(failed.value)
    assert message.startswith("RuntimeError at 24 env steps: the update diverged; "), message
    assert "weights are not finite, so no checkpoint was saved" in message
    assert isinstance(failed.value.__cause__, RuntimeError)
    assert checkpoint_steps(run) == [] and not (run / "final").exists()
    assert [p for p in multiprocessing.active_children() if "Fork" not in p.name] == []
