"""Ray: evaluation grids on a real two-node cluster, Tune sweeps and RLlib (issue 8).

One multi-process cluster on loopback (a head node and one worker node, one CPU each) is
shared by the whole module, so Ray's start-up is paid once.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")  # a dependency of the test extra: a missing one fails below

from hexapod_env.experiments.runners import LocalRunner, RayRunner  # noqa: E402
from hexapod_env.rl.episodes import Setting, ZeroAgent  # noqa: E402
from hexapod_env.rl.evaluation import evaluate  # noqa: E402

GAIT, BODY = "hexapod_env/ElSpiderGait-v0", "hexapod_env/ElSpiderBody-v0"
FAST = {"qp_every": 4}


def test_ray_is_installed():
    # importorskip above must never hide a missing Ray in CI: the test extra installs it.
    assert ray.__version__


@pytest.fixture(scope="module")
def cluster():
    from ray.cluster_utils import Cluster

    node = {"num_cpus": 1, "object_store_memory": 80 * 1024**2}
    c = Cluster(initialize_head=True, head_node_args={**node, "include_dashboard": False})
    c.add_node(**node)
    ray.init(address=c.address, log_to_driver=False)
    c.wait_for_nodes()
    # Functions and classes defined in this file travel by value: workers cannot import it.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield c
    ray.shutdown()
    c.shutdown()


def test_cluster_has_two_nodes(cluster):
    alive = [n for n in ray.nodes() if n["Alive"]]
    assert len(alive) == 2
    assert ray.cluster_resources()["CPU"] == 2


def test_grid_on_the_cluster_equals_the_local_run(cluster, tmp_path):
    import evaluate as cli

    common = ["--env", GAIT, "--speeds", "0.1", "0.2", "--slopes", "0", "--episodes", "1"]
    common += ["--controllers", "energy", "pd", "--max-steps", "2", "--no-progress"]
    assert cli.main(["compare", *common, "--out", str(tmp_path / "local")]) == 0
    remote = ["--out", str(tmp_path / "ray"), "--ray-address", cluster.address]
    assert cli.main([*common, *remote]) == 0
    for name in ("episodes.csv", "summary.md", "summary.json"):
        assert (tmp_path / "local" / name).read_text() == (tmp_path / "ray" / name).read_text()
    rows = list(csv.DictReader((tmp_path / "ray" / "episodes.csv").open()))
    # The shipped policy and two baselines, two speeds, one episode each.
    assert {r["agent"] for r in rows} == {"policy", "baseline:energy", "baseline:pd"}
    assert len(rows) == 3 * 2
    assert len((tmp_path / "ray" / "episodes.jsonl").read_text().splitlines()) == len(rows)
    assert json.loads((tmp_path / "ray" / "failures.json").read_text()) == []


def _die_once(marker: str) -> int:
    """Kills its worker process the first time it runs, returns the worker's pid after."""
    if not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)
    return os.getpid()


def test_a_dead_worker_is_retried(cluster, tmp_path):
    marker = str(tmp_path / "died-once")
    with RayRunner(address=cluster.address, max_retries=2) as runner:
        results, failures = runner.map(_die_once, [marker], progress=False)
    assert failures == [] and isinstance(results[0], int)
    assert Path(marker).read_text() == "died"


def test_no_retries_means_a_reported_failure(cluster, tmp_path):
    marker = str(tmp_path / "died-once")
    with RayRunner(address=cluster.address, max_retries=0) as runner:
        results, failures = runner.map(_die_once, [marker], progress=False)
    assert results == [None] and len(failures) == 1 and "died" in failures[0].error.lower()


class _BrokenAgent:
    def act(self, obs):
        raise RuntimeError("policy exploded")


@pytest.mark.parametrize("remote", [False, True])
def test_a_failing_job_keeps_the_others(cluster, tmp_path, remote):
    agents = {"baseline:energy": ZeroAgent((6,)), "broken": _BrokenAgent()}
    runner = RayRunner(address=cluster.address) if remote else LocalRunner()
    with runner:
        summary = evaluate(
            GAIT,
            agents,
            [Setting(0.1, 0.0)],
            episodes=1,
            out_dir=tmp_path / "out",
            env_kwargs=FAST,
            progress=False,
            runner=runner,
            max_steps=1,
        )
    failures = json.loads((tmp_path / "out" / "failures.json").read_text())
    assert len(failures) == 1 and "policy exploded" in failures[0]["error"]
    assert [r["agent"] for r in summary] == ["baseline:energy"]
    assert "1 job(s) failed" in (tmp_path / "out" / "summary.md").read_text()
    assert len((tmp_path / "out" / "episodes.csv").read_text().splitlines()) == 2


def test_tune_sweep_runs_trials_and_survives_a_crash(cluster, tmp_path):
    from hexapod_env.rl.sweep import SweepConfig, run_sweep

    # seed -1 is invalid: that trial crashes at start-up, the other two must finish.
    space = {"seed": {"grid": [0, 1, -1]}, "n_steps": 16, "batch_size": 8, "n_epochs": 1}
    cfg = SweepConfig(
        env_id=BODY,
        sweep_dir=str(tmp_path / "sweep"),
        space=space,
        total_steps=16,
        env_kwargs={**FAST, "max_episode_steps": 4},
        eval_freq=8,
        eval_episodes=1,
        checkpoint_freq=8,
    )
    summary = run_sweep(cfg, address=cluster.address)
    assert summary["trials"] == 3 and summary["failed"] == 1
    rows = list(csv.DictReader((tmp_path / "sweep" / "trials.csv").open()))
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 2 and {json.loads(r["config"])["seed"] for r in ok} == {0, 1}
    for r in ok:
        run = Path(r["run_dir"])
        assert (run / "final" / "model.zip").exists() and (run / "config.json").exists()
        assert list((run / "checkpoints").glob("model_*_steps.zip"))
        assert list((run / "tb").rglob("events.out.tfevents.*"))
        assert math.isfinite(float(r["eval_reward_best"]))
    best = tmp_path / "sweep" / "best"
    assert (best / "model.zip").exists() and (best / "vecnormalize.pkl").exists()
    assert (best / "vecnormalize.npz").exists() and (best / "run.json").exists()  # issue 21
    assert (tmp_path / "sweep" / "run.json").exists()
    best_reward = max(float(r["eval_reward_best"]) for r in ok)
    assert float(summary["best"]["eval_reward_best"]) == best_reward
    with pytest.raises(ValueError, match="exists"):
        run_sweep(cfg, address=cluster.address)


@pytest.mark.parametrize("name", ["ElSpiderGait-v0", "ElSpiderBody-v0"])
def test_rllib_ppo_trains_one_iteration(cluster, name):
    from ray.rllib.algorithms.ppo import PPOConfig

    from hexapod_env.rl.rllib_envs import register_envs

    register_envs()
    config = (
        PPOConfig()
        .environment(name, env_config={**FAST, "max_episode_steps": 4})
        .env_runners(num_env_runners=0, rollout_fragment_length=8)
        .training(train_batch_size_per_learner=8, minibatch_size=4, num_epochs=1)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        result = algo.train()
    finally:
        algo.stop()
    assert result["training_iteration"] == 1
    assert result["env_runners"]["num_env_steps_sampled"] >= 8
    loss = result["learners"]["default_policy"]["total_loss"]
    assert np.isfinite(loss)
