"""The scheduled constant (tuned constants interpolated over speed and slope) and its cloning
into a PPO policy before training (``train.py --clone-from``)."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import tiny_ppo

from hexapod_env.envs.task import observed
from hexapod_env.rl import train_cli as train
from hexapod_env.rl.policy_agent import PolicyAgent
from hexapod_env.rl.scheduled import ConstantTable, ScheduledAgent

BODY = "hexapod_env/ElSpiderBody-v1"
GRID = {  # (speed, slope) -> action: each component a different plane over the grid
    (0.1, 0.0): [0.0, 0.2, 0.0, 0.0, 0.5, -1.0, 1.0, 0.0],
    (0.1, 10.0): [0.0, 0.0, 0.1, 0.0, 0.0, -1.0, 0.0, 0.0],
    (0.3, 0.0): [0.2, 0.0, 0.0, 0.0, 1.0, -1.0, 0.5, 0.2],
    (0.3, 10.0): [0.0, 0.4, 0.0, -0.2, 1.0, 0.0, 0.0, 0.0],
}
TINY = {BODY: tiny_ppo(policy_kwargs={"net_arch": [16, 16]})}
ENV_KWARGS = {"speed": [0.1, 0.3], "slope_deg": [0.0, 10.0], "qp_every": 4}


def table_file(tmp_path, grid=GRID, env_id=BODY, name="tuned_actions.json"):
    rows = [{"speed": v, "slope": a, "action": act} for (v, a), act in grid.items()]
    path = tmp_path / name
    path.write_text(json.dumps({"env_id": env_id, "env_kwargs": {}, "settings": rows}))
    return path


@pytest.fixture(scope="module")
def space():
    env = gym.make(BODY)
    yield env.action_space
    env.close()


def test_the_table_gives_its_constants_at_the_grid_and_interpolates_between(tmp_path, space):
    table = ConstantTable.from_file(table_file(tmp_path), BODY, space)
    assert table.speeds == (0.1, 0.3) and table.slopes == (0.0, 10.0)
    for (v, a), action in GRID.items():
        np.testing.assert_allclose(table.action(v, a), action, atol=1e-7)
    centre = np.mean([np.array(a) for a in GRID.values()], axis=0)
    np.testing.assert_allclose(table.action(0.2, 5.0), centre, atol=1e-7)
    edge = 0.75 * np.array(GRID[(0.1, 0.0)]) + 0.25 * np.array(GRID[(0.3, 0.0)])
    np.testing.assert_allclose(table.action(0.15, 0.0), edge, atol=1e-7)
    # Outside the grid: the nearest edge's action, never extrapolated out of the box.
    np.testing.assert_allclose(table.action(0.5, 20.0), GRID[(0.3, 10.0)], atol=1e-7)
    np.testing.assert_allclose(table.action(0.05, -5.0), GRID[(0.1, 0.0)], atol=1e-7)
    with pytest.raises(ValueError, match="finite"):
        table.action(float("nan"), 0.0)


def test_a_one_setting_table_is_a_constant(tmp_path, space):
    one = {(0.2, 0.0): GRID[(0.1, 0.0)]}
    table = ConstantTable.from_file(table_file(tmp_path, one), BODY, space)
    for v, a in [(0.05, 0.0), (0.2, 0.0), (0.5, 30.0)]:
        np.testing.assert_allclose(table.action(v, a), GRID[(0.1, 0.0)], atol=1e-7)


@pytest.mark.parametrize(
    ("grid", "env_id", "says"),
    [
        ({k: v for k, v in GRID.items() if k != (0.3, 10.0)}, BODY, r"missing \(speed, slope\)"),
        (GRID, "hexapod_env/ElSpiderGait-v1", "tuned on hexapod_env/ElSpiderGait-v1"),
        ({(0.1, 0.0): [0.0] * 6}, BODY, r"has shape \(6,\)"),
        ({(0.1, 0.0): [float("nan")] * 8}, BODY, "must be finite and within the action box"),
        ({(0.1, 0.0): [2.0] * 8}, BODY, "must be finite and within the action box"),
    ],
)
def test_a_bad_table_is_refused_naming_the_flag(tmp_path, space, grid, env_id, says):
    path = table_file(tmp_path, grid, env_id)
    with pytest.raises(ValueError, match=says) as err:
        ConstantTable.from_file(path, BODY, space)
    assert str(err.value).startswith(f"--clone-from {path}")


def test_the_scheduled_agent_acts_at_the_observed_command_and_slope(tmp_path, space):
    table = ConstantTable.from_file(table_file(tmp_path), BODY, space)
    env = gym.make(BODY, speed=0.2, slope_deg=5.0, qp_every=4)
    obs, _ = env.reset(seed=0)
    structure = env.unwrapped.observation_structure
    assert observed(obs, structure, "commanded_speed")[0] == pytest.approx(0.2)
    agent = ScheduledAgent(table, structure)
    np.testing.assert_allclose(agent.act(obs), table.action(0.2, 5.0), atol=1e-6)
    env.close()
    with pytest.raises(KeyError, match="no observation entry 'terrain'"):
        observed(obs, structure, "terrain")
    with pytest.raises(ValueError, match="obs has shape"):
        observed(obs[:-1], structure, "slope")


def short_run(root, run, *start: str):
    """Train a tiny PPO on Body-v1 for 16 steps of 8-step episodes into ``root / run``,
    started as ``start`` (flags) says; returns the run folder and the hyperparameter file."""
    hp = root / "ppo.yml"
    hp.write_text(yaml.safe_dump(TINY))
    folder = root / run
    kwargs = {**ENV_KWARGS, "max_episode_steps": 8}
    cli = ["--env", BODY, "--run-dir", str(folder), "--total-steps", "16", "--hyperparams", str(hp)]
    cli += ["--eval-freq", "16", "--eval-episodes", "1", "--checkpoint-freq", "16"]
    cli += ["--no-progress", "--env-kwargs", json.dumps(kwargs), *start]
    assert train.main(cli) == 0
    return folder, hp


@pytest.fixture(scope="module")
def cloned(tmp_path_factory):
    """A run cloned from the table over 24 short episodes, then one PPO update."""
    root = tmp_path_factory.mktemp("clone")
    table = table_file(root)
    clone = ("--clone-from", str(table), "--clone-episodes", "24", "--init-log-std", "-2.0")
    run, _ = short_run(root, "run", *clone)
    return run, table


def test_clone_from_starts_ppo_at_the_scheduled_constant(cloned, space):
    run, table_path = cloned
    report = json.loads((run / "cloned" / "clone.json").read_text())
    assert report["episodes"] >= 24 and report["env_steps"] >= 24 * 8
    assert report["log_std"] == -2.0 and report["noise_std"] == pytest.approx(math.exp(-2.0))
    assert report["action_rmse"] < 0.05
    recorded = json.loads((run / "run.json").read_text())["files"]["clone_from"]
    assert recorded["path"] == str(table_path) and len(recorded["sha256"]) == 64
    # The cloned policy, loaded as any model, acts as the table does where the env walks.
    table = ConstantTable.from_file(table_path, BODY, space)
    agent = PolicyAgent(run / "cloned" / "model.zip", run / "cloned" / "vecnormalize.npz")
    errors = []
    for seed, (v, a) in enumerate([(0.1, 0.0), (0.3, 10.0), (0.2, 5.0)]):
        env = gym.make(BODY, speed=v, slope_deg=a, qp_every=4)
        obs, _ = env.reset(seed=seed)
        for _ in range(3):
            errors.append(np.abs(agent.act(obs) - table.action(v, a)).max())
            obs, *_ = env.step(table.action(v, a))
        env.close()
    # Within 0.3 everywhere, 0.1 on average: a fresh policy's mean is near 0, which is off
    # by up to 1 (the table's corners).
    assert max(errors) < 0.3 and np.mean(errors) < 0.1, errors
    from hexapod_env.rl.model_files import load_model

    log_std = load_model(run / "cloned" / "model.zip").policy.log_std.detach().numpy()
    np.testing.assert_allclose(log_std, -2.0)


RESIDUAL_EXCLUDES = "excludes --resume, --init-from and --clone-from"


@pytest.mark.parametrize(
    ("flag", "extra", "says"),
    [
        ("--clone-from", ("--init-from", "{table}"), "excludes --resume and --init-from"),
        ("--clone-from", ("--algo", "sac"), "needs --algo ppo"),
        (
            "--clone-from",
            ("--clone-episodes", "0"),
            r"--clone-episodes must be an integer within \[1, 100000\]",
        ),
        ("--residual-of", ("--clone-from", "{table}"), RESIDUAL_EXCLUDES),
        ("--residual-of", ("--resume", "{table}"), RESIDUAL_EXCLUDES),
        ("--residual-of", ("--algo", "sac"), "needs --algo ppo"),
        ("--residual-of", ("--residual-scale", "0"), r"--residual-scale: .* within \(0, 2\]"),
        ("--residual-of", ("--residual-scale", "nan"), r"--residual-scale: .* within \(0, 2\]"),
    ],
)
def test_bad_combinations_with_a_table_start_are_refused(tmp_path, flag, extra, says):
    table = table_file(tmp_path)
    run = tmp_path / "run"
    extra = [e.replace("{table}", str(table)) for e in extra]
    cli = ["--env", BODY, "--run-dir", str(run), flag, str(table), *extra]
    with pytest.raises(SystemExit, match=says):
        train.main(cli)
    assert not run.exists()


@pytest.mark.parametrize("flag", ["--clone-from", "--residual-of"])
@pytest.mark.parametrize("bad", ["missing", "garbage", "hole"])
def test_a_bad_table_file_leaves_no_run_folder(tmp_path, flag, bad):
    path = tmp_path / "t.json"
    if bad == "garbage":
        path.write_text("not json {")
    elif bad == "hole":
        path = table_file(tmp_path, {k: v for k, v in GRID.items() if k != (0.1, 0.0)})
    run = tmp_path / "run"
    cli = ["--env", BODY, "--run-dir", str(run), flag, str(path), "--n-envs", "1"]
    cli += ["--env-kwargs", json.dumps({"qp_every": 4}), "--no-progress"]
    with pytest.raises(SystemExit, match=f"{flag} {path}"):
        train.main(cli)
    assert not run.exists()


def test_evaluate_compares_the_scheduled_constant(tmp_path):
    from conftest import TINY_COMPARE

    from hexapod_env.rl import evaluate_cli as evaluate

    out = tmp_path / "out"
    cli = [*TINY_COMPARE, "--env", BODY, "--model", str(tmp_path / "none.zip")]
    with pytest.raises(SystemExit, match="--model"):  # no policy file: refused as before
        evaluate.main([*cli, "--out", str(out)])
    cli = [*TINY_COMPARE, "--env", BODY, "--scheduled-from", str(table_file(tmp_path))]
    assert evaluate.main([*cli, "--out", str(out)]) == 0
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    scheduled = [r for r in rows if r["agent"] == "scheduled_constant"]
    assert len(scheduled) == 1 and not scheduled[0]["fell"]
    # At 0.1 m/s on flat ground it walks the table's (0.1, 0) constant.
    np.testing.assert_allclose(scheduled[0]["mean_action"], GRID[(0.1, 0.0)], atol=1e-6)
    hole = table_file(tmp_path, {(0.1, 0.0): GRID[(0.1, 0.0)], (0.3, 10.0): GRID[(0.3, 10.0)]})
    bad = [*TINY_COMPARE, "--env", BODY, "--scheduled-from", str(hole)]
    bad += ["--out", str(tmp_path / "b")]
    with pytest.raises(SystemExit, match=f"--scheduled-from {hole}: its settings must form"):
        evaluate.main(bad)
    assert not (tmp_path / "b").exists()


def test_the_course_task_takes_the_plane_tasks_constants(tmp_path):
    """ElSpiderCourse-v0's scheduled constant is Gait-v1's tuned table (the plane task with
    its action box), looked up at the observed command and slope; a table of another id, or
    one tuned on another plane task, is refused."""
    course_id, gait_id = "hexapod_env/ElSpiderCourse-v0", "hexapod_env/ElSpiderGait-v1"
    course = gym.make(course_id)
    six = {k: v[:6] for k, v in GRID.items()}
    gait = table_file(tmp_path, six, gait_id)
    table = ConstantTable.from_file(gait, course_id, course.action_space)
    obs, _ = course.reset(seed=0)
    structure = course.unwrapped.observation_structure
    observed(obs, structure, "commanded_speed")[0] = 0.2
    observed(obs, structure, "slope")[0] = math.radians(10.0)  # the observation holds rad
    expected = 0.5 * (np.array(six[(0.1, 10.0)]) + np.array(six[(0.3, 10.0)]))
    np.testing.assert_allclose(ScheduledAgent(table, structure).act(obs), expected, atol=1e-6)
    other = table_file(tmp_path, six, "hexapod_env/ElSpiderGait-v0", name="v0.json")
    with pytest.raises(ValueError, match="not hexapod_env/ElSpiderCourse-v0 or .*Gait-v1"):
        ConstantTable.from_file(other, course_id, course.action_space)
    rows = [{"speed": v, "slope": a, "action": act} for (v, a), act in six.items()]
    for kwargs, ok in (({"qp_every": 4}, True), ({"friction": 0.5, "qp_every": 4}, False)):
        path = tmp_path / "kw.json"
        path.write_text(json.dumps({"env_id": gait_id, "env_kwargs": kwargs, "settings": rows}))
        if ok:
            ConstantTable.from_file(path, course_id, course.action_space)
        else:
            with pytest.raises(ValueError, match=r"with env kwargs \['friction'\], which change"):
                ConstantTable.from_file(path, course_id, course.action_space)
    course.close()
