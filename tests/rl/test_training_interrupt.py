"""train.py stopped by Ctrl-C (SIGINT to its process group, as a terminal sends it) or SIGTERM
(to the main process, as a scheduler sends it): a resumable checkpoint and final/ are saved
and it exits cleanly with a message (issue 21, point 10). A real subprocess of a tiny run."""

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import interrupt_when, tiny_ppo

from hexapod_env.rl import train_cli as train
from hexapod_env.rl.run_folder import checkpoint_steps, saved_steps

ROOT = Path(__file__).resolve().parents[2]
"""The repository root (the shims train.py and evaluate.py, README.md, agents/)."""
ENV = "hexapod_env/ElSpiderBody-v0"
TINY = tiny_ppo(n_envs=2, n_steps=8, policy_kwargs={"net_arch": [8]})


def start(tmp_path: Path, run: Path, n_envs: int) -> subprocess.Popen:
    hp = tmp_path / "ppo.yml"
    hp.write_text(yaml.safe_dump({ENV: TINY}))
    cmd = [sys.executable, str(ROOT / "train.py"), "--env", ENV, "--run-dir", str(run)]
    cmd += ["--total-steps", "1000000", "--hyperparams", str(hp), "--no-progress"]
    cmd += ["--n-envs", str(n_envs)]
    cmd += ["--checkpoint-freq", "16", "--eval-freq", "1000000", "--eval-episodes", "1"]
    cmd += ["--env-kwargs", json.dumps({"qp_every": 4, "max_episode_steps": 8})]
    return subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell job has
    )


@pytest.mark.parametrize(
    ("sig", "n_envs"),
    [(signal.SIGINT, 2), (signal.SIGTERM, 1)],  # Ctrl-C also reaches the SubprocVecEnv workers
)
def test_a_signal_saves_a_resumable_checkpoint_and_final(tmp_path, sig, n_envs):
    run = tmp_path / "run"
    proc = start(tmp_path, run, n_envs)
    seen = []

    def training() -> bool:  # under way: the second checkpoint is written
        seen[:] = checkpoint_steps(run)
        return len(seen) >= 2

    err = interrupt_when(proc, training, "second checkpoint", sig, group=sig == signal.SIGINT)
    before = seen[-1]
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    assert f"interrupted: {signal.Signals(sig).name} at" in err and "--resume" in err
    final = saved_steps(run / "final" / "model.zip")
    last = checkpoint_steps(run)[-1]
    assert final == last >= before  # the checkpoint of the step reached is the newest
    ckpt = run / "checkpoints" / f"model_{last}_steps.zip"
    for name in ("vecnormalize.pkl", "vecnormalize.npz"):
        assert (run / "final" / name).is_file()
    assert (run / "checkpoints" / f"model_vecnormalize_{last}_steps.pkl").is_file()
    assert json.loads((run / "run.json").read_text())["env_id"] == ENV
    if sig == signal.SIGTERM:
        return  # one resume suffices to show the checkpoint goes on
    hp = tmp_path / "ppo.yml"
    argv = ["--env", ENV, "--run-dir", str(run), "--resume", str(ckpt), "--total-steps", "16"]
    assert train.main([*argv, "--hyperparams", str(hp), "--no-progress"]) == 0
    assert saved_steps(run / "final" / "model.zip") >= last + 16
    assert (run / f"final-{last}" / "model.zip").is_file()
    assert len(json.loads((run / "run.json").read_text())["resumes"]) == 1


def test_ctrl_c_while_the_env_workers_start_stops_cleanly(tmp_path):
    """Ctrl-C before training is under way (the SubprocVecEnv workers still making their
    envs) stops the run at once and cleanly: no traceback from any process, exit 130, and
    no half-made run folder (before the fix the fork server died with a traceback)."""
    run = tmp_path / "run"
    proc = start(tmp_path, run, 2)
    config = run / "config.json"  # written just before the envs are made

    def making_envs() -> bool:
        if not config.is_file():
            return False
        time.sleep(0.3)  # the workers are importing the package and making their envs
        return True

    err = interrupt_when(proc, making_envs, "config.json")
    assert "Traceback" not in err, err
    assert proc.returncode == 130, err
    assert "interrupted: SIGINT before training started: nothing to save" in err
    assert not run.exists()  # no half-made run folder is left behind


def test_ctrl_c_during_the_clone_walk_stops_cleanly(tmp_path):
    """Ctrl-C while ``--clone-from`` walks the scheduled constant (before PPO has trained)
    stops at once: exit 130, one message, no traceback, no half-made run folder."""
    env = "hexapod_env/ElSpiderBody-v1"
    hp = tmp_path / "ppo.yml"
    hp.write_text(yaml.safe_dump({env: TINY}))
    table = tmp_path / "tuned_actions.json"
    rows = [{"speed": v, "slope": 0.0, "action": [0.0] * 8} for v in (0.1, 0.3)]
    table.write_text(json.dumps({"env_id": env, "env_kwargs": {}, "settings": rows}))
    run, log = tmp_path / "run", tmp_path / "stderr.txt"
    cmd = [sys.executable, str(ROOT / "train.py"), "--env", env, "--run-dir", str(run)]
    cmd += ["--total-steps", "1000", "--hyperparams", str(hp), "--n-envs", "2"]
    cmd += ["--clone-from", str(table), "--clone-episodes", "100000"]  # a walk that lasts
    cmd += ["--env-kwargs", json.dumps({"qp_every": 4, "max_episode_steps": 4})]
    with log.open("w") as stderr:
        proc = subprocess.Popen(
            cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=stderr, text=True,
            start_new_session=True,
        )  # fmt: skip

        def walking() -> bool:  # the clone's progress bar has counted env steps
            return re.search(r"cloning: [1-9]\d*step", log.read_text()) is not None

        interrupt_when(proc, walking, "clone walk")
    err = log.read_text()
    assert "Traceback" not in err, err
    assert proc.returncode == 130, err
    assert "interrupted: SIGINT before training started: nothing to save" in err
    assert not run.exists()
