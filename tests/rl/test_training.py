"""train.py / evaluate.py smoke tests: run folder contents, resume, save/load, bad input."""

import dataclasses
import json

import numpy as np
import pytest
import yaml
from conftest import tiny_ppo

from hexapod_env.resources import AGENTS
from hexapod_env.rl import train_cli as train
from hexapod_env.rl.episodes import ConstantAgent, Setting, run_episode
from hexapod_env.rl.policy_agent import PolicyAgent

ENV = "hexapod_env/ElSpiderBody-v0"
TINY = {ENV: tiny_ppo()}


@pytest.fixture(scope="module")
def tiny_yaml(tmp_path_factory):
    path = tmp_path_factory.mktemp("hp") / "ppo.yml"
    path.write_text(yaml.safe_dump(TINY))
    return path


def args(run_dir, hp, steps=64, extra=()):
    return [
        "--env",
        ENV,
        "--run-dir",
        str(run_dir),
        "--total-steps",
        str(steps),
        "--hyperparams",
        str(hp),
        "--eval-freq",
        "16",
        "--eval-episodes",
        "1",
        "--checkpoint-freq",
        "16",
        "--no-progress",
        "--env-kwargs",
        json.dumps({"qp_every": 4, "max_episode_steps": 8}),
        *extra,
    ]


SMOKE_STEPS = 256
"""Env steps of the smoke run (a few hundred, as the issue asks)."""


@pytest.fixture(scope="module")
def trained(tmp_path_factory, tiny_yaml):
    run = tmp_path_factory.mktemp("runs") / "body-ppo"
    # Two envs: SubprocVecEnv workers must find the registered ids.
    assert train.main(args(run, tiny_yaml, steps=SMOKE_STEPS, extra=("--n-envs", "2"))) == 0
    return run


def test_run_folder_contents(trained):
    cfg = json.loads((trained / "config.json").read_text())
    assert cfg["env_id"] == ENV and cfg["total_steps"] == SMOKE_STEPS and cfg["argv"]
    run = json.loads((trained / "run.json").read_text())  # issue 21 point 8
    assert run["env_id"] == ENV and run["env_kwargs"] == {"qp_every": 4, "max_episode_steps": 8}
    assert run["command"] == cfg["argv"] and run["algo"] == "ppo"
    assert run["files"] == {
        "resume": None,
        "init_from": None,
        "clone_from": None,
        "residual_of": None,
    }
    assert run["package_version"] and "git_commit" in run
    for folder in ("final", "best"):  # statistics without pickle beside each pickle
        assert (trained / folder / "vecnormalize.npz").is_file()
    assert list((trained / "checkpoints").glob("model_vecnormalize_*_steps.npz"))
    assert sorted(p.name for p in (trained / "checkpoints").iterdir())
    assert list((trained / "checkpoints").glob("model_*_steps.zip"))
    assert list((trained / "checkpoints").glob("model_vecnormalize_*_steps.pkl"))
    assert (trained / "best" / "best_model.zip").exists()
    assert (trained / "best" / "vecnormalize.pkl").exists()
    assert (trained / "final" / "model.zip").exists()
    assert (trained / "final" / "vecnormalize.pkl").exists()
    assert list((trained / "tb" / "run_1").glob("events.out.tfevents.*"))


def test_energy_metrics_reach_tensorboard(trained):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(trained / "tb" / "run_1"))
    acc.Reload()
    tags = acc.Tags()["scalars"]
    assert "train/loss" in tags and "eval/mean_reward" in tags
    for name in ("energy_J", "cot", "average_power_W", "speed_error", "fall", "solver_failures"):
        assert f"episode/{name}" in tags


def _episode_return(env, act, seed: int) -> tuple[float, list]:
    obs, _ = env.reset(seed=seed)
    total, actions = 0.0, []
    for _ in range(5):
        action = act(obs)
        actions.append(np.asarray(action).copy())
        obs, reward, term, trunc, _ = env.step(action)
        total += float(reward)
        if term or trunc:
            break
    return total, actions


def test_save_load_round_trip_is_deterministic(trained, tmp_path):
    """The deterministic return of the model in memory equals that of the model reloaded
    from its zip and ``vecnormalize.pkl`` (training=False, norm_reward=False)."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.rl.training import make_vec_env

    venv = VecNormalize(make_vec_env(ENV, 1, 0, {"qp_every": 4}, subproc=False))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=8, n_epochs=1, seed=0, verbose=0)
    model.learn(32)  # moves both the weights and the running statistics off their start
    venv.training, venv.norm_reward = False, False
    assert venv.obs_rms.count > 1

    def in_memory(obs):
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    model.save(tmp_path / "model.zip")
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    reloaded = PolicyAgent(tmp_path / "model.zip", tmp_path / "vecnormalize.pkl")
    env = gym.make(ENV, speed=0.1, slope_deg=0.0, qp_every=4)
    before, acts_before = _episode_return(env, in_memory, seed=123)
    after, acts_after = _episode_return(env, reloaded.act, seed=123)
    env.close()
    venv.close()
    assert np.isfinite(before) and before == after
    np.testing.assert_array_equal(np.array(acts_before), np.array(acts_after))
    assert reloaded.norm.mean.shape == venv.obs_rms.mean.shape  # read from the pickle named
    # The same through the evaluation's episodes, twice from the run's saved final model.
    setting = Setting(0.1, 0.0)
    agent = PolicyAgent(trained / "final" / "model.zip", trained / "final" / "vecnormalize.pkl")
    a = run_episode(ENV, agent, setting, seed=123, env_kwargs={"qp_every": 4}, max_steps=5)
    again = PolicyAgent(trained / "final" / "model.zip", trained / "final" / "vecnormalize.pkl")
    b = run_episode(ENV, again, setting, seed=123, env_kwargs={"qp_every": 4}, max_steps=5)
    assert a == b and np.isfinite(a["average_power_W"])


def test_resume_continues_the_same_curve(trained, tiny_yaml):
    from hexapod_env.rl.run_folder import latest_checkpoint, saved_steps

    ckpt = latest_checkpoint(trained)
    history = np.load(trained / "eval" / "evaluations.npz")["timesteps"].tolist()
    final_steps = saved_steps(trained / "final" / "model.zip")
    assert saved_steps(ckpt) == final_steps == SMOKE_STEPS
    # A best that no resumed evaluation can beat: best/ must stay as it is.
    best_json = trained / "best" / "best.json"
    assert json.loads(best_json.read_text())["steps"] <= SMOKE_STEPS
    best_json.write_text(json.dumps({"mean_reward": 1e9, "steps": 16}))
    best_model = (trained / "best" / "best_model.zip").read_bytes()
    assert train.main(args(trained, tiny_yaml, steps=16, extra=("--resume", str(ckpt)))) == 0
    assert (trained / "best" / "best_model.zip").read_bytes() == best_model
    assert json.loads(best_json.read_text())["mean_reward"] == 1e9
    assert not (trained / "tb" / "run_2").exists()
    resumed = json.loads((trained / "config-resume-1.json").read_text())
    assert resumed["resume"] == str(ckpt) and resumed["n_envs"] == 1
    assert resumed["env_kwargs"] == {"qp_every": 4, "max_episode_steps": 8}
    assert resumed["hyperparams"] == {"from_checkpoint": str(ckpt), "n_envs": 1, "normalize": True}
    # The eval history goes on after the old one; the old final model is kept.
    after = np.load(trained / "eval" / "evaluations.npz")["timesteps"].tolist()
    assert after[: len(history)] == history and len(after) > len(history)
    assert (trained / f"final-{final_steps}" / "model.zip").exists()
    assert saved_steps(trained / "final" / "model.zip") > final_steps
    # An earlier checkpoint would write over later ones: refused, nothing written.
    first = sorted((trained / "checkpoints").glob("model_*_steps.zip"), key=saved_steps)[0]
    configs = sorted(trained.glob("config-resume-*.json"))
    with pytest.raises(SystemExit, match="would overwrite"):
        train.main(args(trained, tiny_yaml, steps=16, extra=("--resume", str(first))))
    with pytest.raises(SystemExit, match="no such model file"):
        train.main(args(trained, tiny_yaml, steps=16, extra=("--resume", str(trained / "x.zip"))))
    assert sorted(trained.glob("config-resume-*.json")) == configs


def test_resume_keeps_the_checkpoint_statistics(trained, tmp_path):
    import pickle

    from hexapod_env.rl.run_folder import resume_statistics, saved_steps, vecnormalize_for

    ckpt = sorted((trained / "checkpoints").glob("model_*_steps.zip"), key=saved_steps)[0]
    steps = ckpt.stem.split("_")[1]
    stats = vecnormalize_for(ckpt)
    assert stats == ckpt.with_name(f"model_vecnormalize_{steps}_steps.pkl")
    with open(stats, "rb") as f:
        assert pickle.load(f).obs_rms.count > 1  # real running statistics, not fresh ones
    assert vecnormalize_for(trained / "final" / "model.zip").name == "vecnormalize.pkl"
    lonely = tmp_path / "model_8_steps.zip"
    lonely.write_bytes(ckpt.read_bytes())
    assert vecnormalize_for(lonely) is None
    with pytest.raises(ValueError, match="observation statistics"):
        resume_statistics(lonely)


def test_existing_run_folder_is_refused(trained, tiny_yaml):
    before = (trained / "config.json").read_text()
    with pytest.raises(SystemExit, match="exists"):
        train.main(args(trained, tiny_yaml))
    assert (trained / "config.json").read_text() == before


def test_unknown_env_and_missing_key(tmp_path, tiny_yaml):
    with pytest.raises(SystemExit, match="env id"):
        train.main(["--env", "hexapod_env/Nope-v0", "--run-dir", str(tmp_path / "a")])
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml.safe_dump({ENV: {"n_envs": 1}}))
    with pytest.raises(SystemExit, match=r"--hyperparams .*bad\.yml: .* lacks keys"):
        train.main(args(tmp_path / "b", bad))
    with pytest.raises(SystemExit, match="does not exist"):
        train.main(args(tmp_path / "c", tmp_path / "missing.yml"))
    assert not any((tmp_path / n).exists() for n in "abc")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"bogus": 1}, "bogus"), ({"controller": "foo"}, "controller"), ({"speed": -1.0}, "speed")],
)
def test_bad_env_kwargs_are_refused_before_a_run_folder(tmp_path, tiny_yaml, kwargs, match):
    cli = args(tmp_path / "run", tiny_yaml, steps=16)
    cli[cli.index("--env-kwargs") + 1] = json.dumps(kwargs)
    with pytest.raises(SystemExit, match=match):
        train.main(cli)
    assert not (tmp_path / "run").exists()


def test_evaluate_runs_one_setting(trained, tmp_path):
    from hexapod_env.rl import evaluate_cli as evaluate

    out = tmp_path / "cmp"
    assert (
        evaluate.main(
            [
                "compare",
                "--env",
                ENV,
                "--model",
                str(trained / "final" / "model.zip"),
                "--speeds",
                "0.1",
                "--slopes",
                "0",
                "--episodes",
                "1",
                "--controllers",
                "energy",
                "--out",
                str(out),
                "--no-progress",
                "--max-steps",
                "2",
                "--tune",
                "2",
                "--video",
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert {r["agent"] for r in summary} == {"baseline:energy", "policy", "tuned_constant"}
    assert len(summary) == 3 and all(r["speed"] == 0.1 and r["episodes"] == 1 for r in summary)
    for plot in ("cot_vs_speed", "cot_vs_slope", "power_traces", "params_vs_speed"):
        assert (out / f"{plot}.png").stat().st_size > 1000
    assert (out / "summary.md").exists()
    targets = json.loads((out / "targets.json").read_text())
    assert sorted((t["agent"], t["speed"]) for t in targets) == [
        ("policy", 0.1),
        ("tuned_constant", 0.1),
    ]
    assert "## Against `baseline:energy`" in (out / "summary.md").read_text()
    # The baseline's physical parameters are the nominal plan's.
    base = next(r for r in summary if r["agent"] == "baseline:energy")
    assert base["params"] == pytest.approx(
        {"speed_scale": 1.0, "height_offset": 0.0, "pitch_offset": 0.0, "roll_offset": 0.0}
    )
    traces = (out / "power_traces.csv").read_text().splitlines()
    assert len(traces) == 1 + 3 * 2  # header, three agents, two env steps each
    assert [v.name for v in (out / "videos").iterdir()] == ["policy_v0.1_slope0.mp4"]
    # The tuned constant is saved, and a later evaluation reuses it without a new search.
    again = tmp_path / "again"
    cli = ["compare", "--env", ENV, "--speeds", "0.1", "--slopes", "0", "--episodes", "1"]
    cli += ["--controllers", "energy", "--max-steps", "2", "--no-progress"]
    assert evaluate.main([*cli, "--out", str(again), "--tuned-from", str(out)]) == 0
    first = json.loads((out / "tuned_actions.json").read_text())
    assert json.loads((again / "tuned_actions.json").read_text()) == first
    cot = {r["agent"]: r["cot"] for r in json.loads((again / "summary.json").read_text())}
    assert cot["tuned_constant"] == next(
        r["cot"] for r in summary if r["agent"] == "tuned_constant"
    )
    with pytest.raises(SystemExit, match="no tuned constant"):
        evaluate.main(
            [*cli, "--speeds", "0.2", "--out", str(tmp_path / "x"), "--tuned-from", str(out)]
        )


def test_training_curve_plot(trained, tmp_path):
    from hexapod_env.rl.training_curve import plot, scalars

    data = scalars(trained)
    assert len(data["train/loss"]) >= 1
    out = plot(trained, tmp_path / "curve.png")
    assert out.stat().st_size > 1000


def test_tuned_constant_baseline_search():
    from hexapod_env.rl.tuning import tune_constant

    setting, kw = Setting(0.1, 0.0), {"qp_every": 4}
    best = tune_constant(ENV, setting, kw, candidates=5, steps=3)
    assert best.shape == (4,) and np.all(np.abs(best) <= 1.0)

    def feasible(res):
        return not res["fell"] and abs(res["achieved_speed"] - 0.1) <= 0.005

    # The zero action is evaluated first on the same seed, so the search never returns
    # something worse than it: with a feasible zero action, a feasible pick of lower CoT;
    # otherwise a pick that misses the speed by no more than the zero action does.
    zero = run_episode(ENV, ConstantAgent(np.zeros(4)), setting, 0, kw, 3)
    picked = run_episode(ENV, ConstantAgent(best), setting, 0, kw, 3)
    assert picked == run_episode(ENV, ConstantAgent(best), setting, 0, kw, 3)  # deterministic
    if feasible(zero):
        assert feasible(picked)
        assert np.array_equal(best, np.zeros(4)) or picked["cot"] < zero["cot"]
    else:
        miss = abs(picked["achieved_speed"] - 0.1)
        assert not picked["fell"] and miss <= abs(zero["achieved_speed"] - 0.1)
    assert np.array_equal(best, tune_constant(ENV, setting, kw, candidates=5, steps=3))


def test_tuned_constant_search_checks_its_arguments():
    from hexapod_env.rl.tuning import tune_constant

    setting = Setting(0.1, 0.0)
    with pytest.raises(ValueError, match="candidates, steps and seeds"):
        tune_constant(ENV, setting, {}, candidates=0)
    with pytest.raises(ValueError, match="seeds must be >= 1"):
        tune_constant(ENV, setting, {}, candidates=3, seeds=0)
    with pytest.raises(ValueError, match="steps"):
        tune_constant(ENV, setting, {}, candidates=3, steps=0)
    with pytest.raises(ValueError, match=r"sigma must be in \(0, 1\]"):
        tune_constant(ENV, setting, {}, candidates=3, sigma=1.5)


def test_a_search_over_several_seeds_scores_the_mean_cot_and_needs_every_episode(monkeypatch):
    import hexapod_env.rl.tuning as tu

    seen = []

    def fake(env_id, agent, setting, seed, env_kwargs, steps):
        """Seed 1 falls unless the first component is below -0.5; CoT 1 + |a| + seed."""
        a = np.asarray(agent.action, float)
        seen.append(seed)
        fell = seed == 1 and a[0] >= -0.5
        cot = 1.0 + float(np.abs(a).sum()) + seed
        return {
            "fell": fell,
            "achieved_speed": setting.speed,
            "commanded_speed": setting.speed,
            "cot": cot,
        }

    monkeypatch.setattr(tu, "run_episode", fake)
    one = tu.tune_constant(ENV, Setting(0.1, 0.0), {}, candidates=18, seed=0, steps=1)
    assert np.array_equal(one, np.zeros(4)) and set(seen) == {0}  # seed 0 alone: zero is best
    seen.clear()
    both = tu.tune_constant(ENV, Setting(0.1, 0.0), {}, candidates=18, seed=0, steps=1, seeds=2)
    assert set(seen[0::2]) == {0} and set(seen[1::2]) == {1}  # each candidate on both seeds
    # The zero action falls on seed 1; of the scan's candidates only a[0] = -1 stays up on
    # both seeds, so it wins though its mean CoT is above the zero action's.
    assert both[0] == -1.0 and np.array_equal(both[1:], np.zeros(3))


def test_tune_job_episode_length_is_the_envs_capped_by_max_steps(monkeypatch):
    import hexapod_env.rl.tuning as tu

    seen = []
    monkeypatch.setattr(
        tu, "tune_constant", lambda *a, steps, **k: seen.append(steps) or np.zeros(4)
    )
    tu.run_tune_job(tu.TuneJob(ENV, Setting(0.1, 0.0), {}, 4))
    tu.run_tune_job(tu.TuneJob(ENV, Setting(0.1, 0.0), {}, 4, max_steps=3))
    tu.run_tune_job(tu.TuneJob(ENV, Setting(0.1, 0.0), {}, 4, max_steps=30, steps=5))
    tu.run_tune_job(tu.TuneJob("hexapod_env/ElSpiderGait-v1", Setting(0.1, 0.0), {}, 4))
    assert seen == [100, 3, 5, 16]  # the body env's 100 steps, the gait env's 16 phases


def test_tuned_constant_search_ranks_infeasible_candidates_by_violation(monkeypatch):
    import hexapod_env.rl.tuning as ev

    # A fake episode: below a_0 = 0.5 the speed falls short by (0.5 - a_0) / 2 of the
    # command, so the zero action misses it by 25 % and a_0 >= 0.4 is within 5 %.
    def episode(env_id, agent, setting, seed, kw, steps):
        a = float(agent.act(None)[0])
        speed = setting.speed * (1.0 - 0.5 * max(0.5 - a, 0.0))
        return {
            "fell": False,
            "achieved_speed": speed,
            "commanded_speed": setting.speed,
            "cot": 1.0 - 0.1 * a,
        }

    monkeypatch.setattr(ev, "run_episode", episode)
    monkeypatch.setattr(ev, "SCAN_LEVELS", ())  # CMA-ES alone
    # It must climb out of the infeasible region, which a flat penalty would not let it
    # see, and end on a feasible action.
    best = ev.tune_constant(ENV, Setting(0.1, 0.0), {}, candidates=40, sigma=0.1)
    assert best[0] >= 0.4


def test_coordinate_scan_combines_the_best_level_of_each_component(monkeypatch):
    import hexapod_env.rl.tuning as tu

    calls = []

    # Separable fake CoT; a_1 = -1 falls, so the scan must settle on a_1 = -0.5.
    def episode(env_id, agent, setting, seed, kw, steps):
        a = agent.act(None).astype(float)
        calls.append(a)
        cot = 1.0 - 0.1 * a[0] + 0.05 * a[1] - 0.02 * a[2]
        return {
            "fell": a[1] <= -1.0,
            "achieved_speed": setting.speed,
            "commanded_speed": setting.speed,
            "cot": cot,
        }

    monkeypatch.setattr(tu, "run_episode", episode)
    n = 4  # the body env's action size
    best = tu.tune_constant(ENV, Setting(0.1, 0.0), {}, candidates=len(tu.SCAN_LEVELS) * n + 2)
    np.testing.assert_array_equal(best, [1.0, -0.5, 1.0, 0.0])
    assert len(calls) == len(tu.SCAN_LEVELS) * n + 2  # zero, the scan, the combination
    np.testing.assert_array_equal(calls[0], np.zeros(n))
    # With budget left, CMA-ES starts from there and never returns anything worse.
    more = tu.tune_constant(ENV, Setting(0.1, 0.0), {}, candidates=40)
    assert episode(ENV, tu.ConstantAgent(more), Setting(0.1, 0.0), 0, {}, 1)["cot"] <= 0.855


def test_init_from_warm_starts_a_new_run(trained, tiny_yaml, tmp_path):
    import pickle

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.rl.training import build_model, make_vec_env, warm_start_statistics
    from hexapod_env.rl.training_config import TrainConfig, load_hyperparams

    source = trained / "final" / "model.zip"
    hp = load_hyperparams(ENV, "ppo", str(tiny_yaml))
    cfg = TrainConfig(ENV, hyperparams=hp, init_from=str(source))
    env = make_vec_env(ENV, 1, 0, {"qp_every": 4}, subproc=False)

    env = warm_start_statistics(VecNormalize(env), source)
    with open(trained / "final" / "vecnormalize.pkl", "rb") as f:
        saved = pickle.load(f)
    np.testing.assert_array_equal(env.obs_rms.mean, saved.obs_rms.mean)
    model = build_model(cfg, env, tmp_path / "tb")
    want = PPO.load(source).policy.state_dict()
    for name, tensor in model.policy.state_dict().items():
        assert torch.equal(tensor, want[name]), name
    # --init-log-std resets only the exploration noise.
    noisy = build_model(dataclasses.replace(cfg, init_log_std=-1.6), env, tmp_path / "tb")
    for name, tensor in noisy.policy.state_dict().items():
        if name == "log_std":
            assert torch.all(tensor == -1.6) and not torch.equal(tensor, want[name])
        else:
            assert torch.equal(tensor, want[name]), name
    env.close()
    # Through the CLI: a new run folder, a fresh curve, the source recorded in its config.
    run = tmp_path / "warm"
    assert train.main(args(run, tiny_yaml, steps=16, extra=("--init-from", str(source)))) == 0
    assert json.loads((run / "config.json").read_text())["init_from"] == str(source)
    assert (run / "final" / "model.zip").exists() and (run / "tb" / "run_1").exists()


def test_init_from_bad_input(trained, tiny_yaml, tmp_path):
    source = str(trained / "final" / "model.zip")
    with pytest.raises(SystemExit, match="exclude"):
        train.main(
            args(tmp_path / "a", tiny_yaml, extra=("--init-from", source, "--resume", source))
        )
    with pytest.raises(SystemExit, match="no such model"):
        train.main(args(tmp_path / "b", tiny_yaml, extra=("--init-from", str(tmp_path / "x.zip"))))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    # Weights of another network shape do not fit.
    wide = {ENV: {**TINY[ENV], "policy_kwargs": {"net_arch": [16, 16]}}}
    hp = tmp_path / "wide.yml"
    hp.write_text(yaml.safe_dump(wide))
    with pytest.raises(SystemExit, match="do not fit"):
        train.main(args(tmp_path / "c", hp, steps=16, extra=("--init-from", source)))
    assert not (tmp_path / "c").exists()  # no half-made run folder left behind
    for extra, match in [
        (("--init-log-std", "-1.0"), "needs --init-from"),
        (("--init-from", source, "--init-log-std", "3.0"), r"within \[-5.0, 1.0\]"),
        (("--init-from", source, "--init-log-std", "nan"), "init-log-std"),
    ]:
        with pytest.raises(SystemExit, match=match):
            train.main(args(tmp_path / "d", tiny_yaml, steps=16, extra=extra))
        assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("folder", sorted(p.name for p in (AGENTS / "pretrained").iterdir()))
def test_shipped_policies_load_and_walk_their_env(folder):
    root = AGENTS / "pretrained" / folder
    env_id = f"hexapod_env/{folder}"
    assert json.loads((root / "config.json").read_text())["env_id"] == env_id
    agent = PolicyAgent(root / "model.zip", root / "vecnormalize.pkl")
    res = run_episode(
        env_id, agent, Setting(0.2, 0.0), seed=5, env_kwargs={"qp_every": 4}, max_steps=2
    )
    assert not res["fell"] and np.isfinite(res["cot"]) and res["cot"] > 0


def test_evaluate_refuses_missing_statistics_and_bad_env_kwargs(trained, tmp_path):
    import shutil

    from hexapod_env.control import CONTROLLERS
    from hexapod_env.rl import evaluate_cli as evaluate

    assert set(evaluate.CONTROLLER_NAMES) == set(CONTROLLERS)
    lonely = tmp_path / "lonely" / "model.zip"
    lonely.parent.mkdir()
    shutil.copy(trained / "final" / "model.zip", lonely)
    cli = ["compare", "--env", ENV, "--speeds", "0.1", "--slopes", "0", "--episodes", "1"]
    cli += ["--controllers", "energy", "--max-steps", "1", "--no-progress"]
    with pytest.raises(SystemExit, match="no statistics beside"):
        evaluate.main([*cli, "--model", str(lonely), "--out", str(tmp_path / "a")])
    with pytest.raises(SystemExit, match="not found"):
        none = ["--vecnormalize", str(tmp_path / "none.pkl"), "--out", str(tmp_path / "a")]
        evaluate.main([*cli, "--model", str(lonely), *none])
    for kwargs, match in [({"speed": 0.2}, "may not set"), ({"bogus": 1}, "bogus")]:
        with pytest.raises(SystemExit, match=match):
            evaluate.main([*cli, "--env-kwargs", json.dumps(kwargs), "--out", str(tmp_path / "b")])
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    # Said outright, a model without statistics runs, and --env-kwargs reach every agent.
    out = tmp_path / "raw"
    raw = [*cli, "--model", str(lonely), "--no-vecnormalize", "--out", str(out)]
    assert evaluate.main([*raw, "--env-kwargs", json.dumps({"qp_every": 4})]) == 0
    rows = json.loads((out / "summary.json").read_text())
    assert {r["agent"] for r in rows} == {"baseline:energy", "policy"}


def test_sac_trains_into_a_run_folder(tmp_path):
    tiny_sac = {
        ENV: {
            "n_envs": 1,
            "normalize": True,
            "policy": "MlpPolicy",
            "learning_rate": 3e-4,
            "buffer_size": 1000,
            "batch_size": 8,
            "learning_starts": 16,
            "gamma": 0.95,
            "tau": 0.02,
            "train_freq": 1,
            "gradient_steps": 1,
            "policy_kwargs": {"net_arch": [8, 8]},
        }
    }
    hp = tmp_path / "sac.yml"
    hp.write_text(yaml.safe_dump(tiny_sac))
    run = tmp_path / "sac-run"
    assert train.main(args(run, hp, steps=48, extra=("--algo", "sac"))) == 0
    assert (run / "final" / "model.zip").exists() and (run / "best" / "vecnormalize.pkl").exists()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run / "tb" / "run_1"))
    acc.Reload()
    assert "episode/cot" in acc.Tags()["scalars"]
    counts = [e.value for e in acc.Scalars("episode/count")]
    # 6 episodes of 8 steps; the evaluation every 16 steps writes the log: means of 2 episodes.
    assert counts == [2.0, 2.0, 2.0]
    # The replay buffer is saved with every checkpoint and the final model, and resumed.
    assert list((run / "checkpoints").glob("model_replay_buffer_*_steps.pkl"))
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.rl.training import build_model, make_vec_env
    from hexapod_env.rl.training_config import TrainConfig

    final = run / "final"
    cfg = TrainConfig(ENV, algo="sac", hyperparams=tiny_sac[ENV], resume=str(final / "model.zip"))
    env = VecNormalize.load(str(final / "vecnormalize.pkl"), make_vec_env(ENV, 1, 0, {}, False))
    resumed = build_model(cfg, env, tmp_path / "tb")
    assert resumed.replay_buffer.size() == 48
    env.close()
    agent = PolicyAgent(run / "final" / "model.zip", run / "final" / "vecnormalize.pkl")
    res = run_episode(
        ENV, agent, Setting(0.1, 0.0), seed=1, env_kwargs={"qp_every": 4}, max_steps=2
    )
    assert np.isfinite(res["average_power_W"])


def test_resume_from_a_model_into_a_new_run_folder(trained, tiny_yaml, tmp_path):
    from hexapod_env.rl.run_folder import latest_checkpoint, saved_steps

    source = latest_checkpoint(trained)
    run = tmp_path / "more"
    assert train.main(args(run, tiny_yaml, steps=16, extra=("--resume", str(source)))) == 0
    # A new folder gets config.json (config-resume-<n>.json only beside an existing one).
    assert (run / "config.json").exists() and not (run / "config-resume-1.json").exists()
    assert saved_steps(run / "final" / "model.zip") == saved_steps(source) + 16
    # Resumed again without --env-kwargs: the run's own settings, from its config.
    bare = args(run, tiny_yaml, steps=16, extra=("--resume", str(run / "final" / "model.zip")))
    i = bare.index("--env-kwargs")
    del bare[i : i + 2]
    assert train.main(bare) == 0
    again = json.loads((run / "config-resume-1.json").read_text())
    assert again["env_kwargs"] == {"qp_every": 4, "max_episode_steps": 8}
    other = [*bare]
    other[other.index("--env") + 1] = "hexapod_env/ElSpiderGait-v1"
    other[other.index("--resume") + 1] = str(run / "final" / "model.zip")
    with pytest.raises(SystemExit, match="trained on hexapod_env/ElSpiderBody-v0"):
        train.main(other)


def test_every_evaluation_walks_the_same_episodes(tmp_path):
    """The eval env is re-seeded before each evaluation: a policy that does not change (a
    zero learning rate, no normalisation to drift) scores the same at every evaluation, on
    a task whose episodes differ (speed, slope and robot drawn per episode)."""
    hp = tmp_path / "ppo.yml"
    hp.write_text(yaml.safe_dump({ENV: tiny_ppo(learning_rate=0.0, normalize=False)}))
    kwargs = {"speed": [0.1, 0.3], "slope_deg": [0.0, 10.0], "randomize": True}
    cli = args(tmp_path / "run", hp, steps=64, extra=("--eval-episodes", "2"))
    cli[cli.index("--env-kwargs") + 1] = json.dumps(
        {**kwargs, "qp_every": 4, "max_episode_steps": 4}
    )
    assert train.main(cli) == 0
    results = np.load(tmp_path / "run" / "eval" / "evaluations.npz")["results"]
    assert results.shape[0] >= 3 and results[0, 0] != results[0, 1]  # the episodes differ
    np.testing.assert_array_equal(results, np.repeat(results[:1], len(results), axis=0))
