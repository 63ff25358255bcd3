"""Residual policies (``train.py --residual-of``): a learned, bounded correction on top of the
scheduled constant, carried inside the model."""

import json

import gymnasium as gym
import numpy as np
import pytest
from test_scheduled import BODY, short_run, table_file

from hexapod_env.rl.model_files import load_model
from hexapod_env.rl.policy_agent import PolicyAgent
from hexapod_env.rl.residual import Residual, ResidualAction, residual_of
from hexapod_env.rl.scheduled import ConstantTable, ScheduledAgent


@pytest.fixture(scope="module")
def body():
    env = gym.make(BODY, speed=0.2, slope_deg=5.0, qp_every=4)
    yield env
    env.close()


@pytest.fixture
def residual(tmp_path, body):
    table = ConstantTable.from_file(table_file(tmp_path), BODY, body.action_space)
    return Residual(BODY, table, 0.25, body.unwrapped.observation_structure)


def test_the_action_is_the_scheduled_one_plus_the_bounded_correction(residual, body):
    obs, _ = body.reset(seed=0)
    base = ScheduledAgent(residual.table, residual.structure).act(obs)
    np.testing.assert_array_equal(residual.action(obs, np.zeros(8)), base)
    r = np.array([0.5, -0.5, 1.0, -1.0, 3.0, -3.0, 0.0, 0.2])
    expected = np.clip(base + 0.25 * np.clip(r, -1, 1), -1, 1)
    np.testing.assert_allclose(residual.action(obs, r), expected, atol=1e-7)
    # A table corner at the bound stays in the box whatever the correction.
    assert np.all(np.abs(residual.action(obs, np.full(8, 1.0))) <= 1.0)
    assert np.isnan(residual.action(obs, np.full(8, np.nan))).all()


def test_the_record_reads_back_to_the_same_residual(residual, body):
    record = json.loads(json.dumps(residual.as_record()))  # plain JSON types only
    back = Residual.from_record(record, body.action_space, "model m")
    assert back.scale == residual.scale and back.structure == residual.structure
    np.testing.assert_array_equal(back.table.actions, residual.table.actions)
    assert back.table.speeds == residual.table.speeds
    assert back.table.slopes == residual.table.slopes


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda r: r.pop("table"), "needs the keys"),
        (lambda r: r.update(scale=float("nan")), r"scale must be within \(0, 2\]"),
        (lambda r: r.update(scale=0.0), r"scale must be within \(0, 2\]"),
        (lambda r: r.update(scale=2.5), r"scale must be within \(0, 2\]"),
        (lambda r: r.update(scale=True), "must be a number"),
        (lambda r: r.update(scale="0.2"), "must be a number"),
        (lambda r: r.update(structure={"commanded_speed": 1}), "no 'slope' entry"),
        (lambda r: r.update(structure=["slope"]), "must map names to sizes"),
        (lambda r: r["table"]["settings"][0].update(action=[5.0] * 8), "within the action box"),
        (lambda r: r["table"].update(env_id="hexapod_env/ElSpiderGait-v1"), "tuned on"),
    ],
)
def test_a_crafted_record_is_refused_naming_where(residual, body, change, says):
    record = residual.as_record()
    change(record)
    with pytest.raises(ValueError, match=says) as err:
        Residual.from_record(record, body.action_space, "model crafted.zip")
    assert str(err.value).startswith("model crafted.zip")


def test_a_bad_scale_is_refused_when_made(residual):
    with pytest.raises(ValueError, match="residual scale"):
        Residual(residual.env_id, residual.table, -0.1, residual.structure)


def test_the_wrapped_env_walks_as_the_scheduled_constant_at_zero_correction(residual):
    plain = gym.make(BODY, speed=0.2, slope_deg=5.0, qp_every=4)
    wrapped = ResidualAction(gym.make(BODY, speed=0.2, slope_deg=5.0, qp_every=4), residual)
    assert wrapped.action_space.shape == (8,)
    with pytest.raises(gym.error.ResetNeeded):
        wrapped.step(np.zeros(8))
    agent = ScheduledAgent(residual.table, residual.structure)
    obs_p, _ = plain.reset(seed=4)
    obs_w, _ = wrapped.reset(seed=4)
    for _ in range(3):
        action = agent.act(obs_p)
        obs_p, rew_p, *_ = plain.step(action)
        obs_w, rew_w, _, _, info = wrapped.step(np.zeros(8, np.float32))
        np.testing.assert_array_equal(info["env_action"], action)
        np.testing.assert_array_equal(obs_w, obs_p)
        assert rew_w == rew_p
    plain.close()
    wrapped.close()


def test_a_residual_of_another_env_is_refused(residual):
    env = gym.make("hexapod_env/ElSpiderGait-v1")
    with pytest.raises(ValueError, match="a residual policy of hexapod_env/ElSpiderBody-v1"):
        ResidualAction(env, residual)
    env.close()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A residual run: value warm-up over 4 short episodes, then one PPO update."""
    root = tmp_path_factory.mktemp("residual")
    table = table_file(root)
    residual = ("--residual-of", str(table), "--clone-episodes", "4", "--residual-scale", "0.3")
    run, hp = short_run(root, "run", *residual)
    return run, table, hp


def _agent(folder):
    return PolicyAgent(folder / "model.zip", folder / "vecnormalize.npz")


def test_a_residual_run_starts_at_the_scheduled_constant_exactly(trained, body):
    run, table_path, _ = trained
    table = ConstantTable.from_file(table_path, BODY, body.action_space)
    report = json.loads((run / "cloned" / "clone.json").read_text())
    assert report["episodes"] >= 4
    assert json.loads((run / "config.json").read_text())["residual_scale"] == 0.3
    assert json.loads((run / "run.json").read_text())["files"]["residual_of"]["path"] == str(
        table_path
    )
    cloned = _agent(run / "cloned")
    scheduled = ScheduledAgent(table, body.unwrapped.observation_structure)
    for seed, (v, a) in enumerate([(0.1, 0.0), (0.3, 10.0), (0.2, 5.0)]):
        env = gym.make(BODY, speed=v, slope_deg=a, qp_every=4)
        obs, _ = env.reset(seed=seed)
        for _ in range(3):
            np.testing.assert_array_equal(cloned.act(obs), scheduled.act(obs))
            obs, *_ = env.step(table.action(v, a))
        env.close()


def test_every_saved_model_carries_its_residual(trained, body):
    run, _, _ = trained
    checkpoints = sorted((run / "checkpoints").glob("model_*_steps.zip"))
    for path in [run / "final" / "model.zip", run / "best" / "best_model.zip", *checkpoints]:
        found = residual_of(load_model(path), str(path))
        assert found is not None and found.scale == 0.3 and found.env_id == BODY
    # The trained policy acts as its residual says: scheduled action + 0.3 * network output.
    agent = _agent(run / "final")
    obs, _ = body.reset(seed=1)
    full = agent.act(obs)
    raw, _ = agent.model.predict(agent.norm.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(full, agent.residual.action(obs, raw))
    agent.check(body.observation_space.shape, (8,), BODY, body.unwrapped.observation_structure)
    gait = gym.make("hexapod_env/ElSpiderGait-v1")
    with pytest.raises(ValueError, match="a residual policy of"):
        agent.check(None, None, "hexapod_env/ElSpiderGait-v1", gait.unwrapped.observation_structure)
    gait.close()


def test_a_resumed_residual_run_keeps_its_residual(trained, tmp_path):
    run, _, _ = trained
    last = sorted((run / "checkpoints").glob("model_*_steps.zip"))[-1]
    new, _ = short_run(tmp_path, "resumed", "--resume", str(last))
    found = residual_of(load_model(new / "final" / "model.zip"), "resumed")
    assert found is not None and found.scale == 0.3


def test_a_crafted_residual_in_a_model_is_refused_before_any_episode(trained, tmp_path):
    run, _, _ = trained
    model = load_model(run / "final" / "model.zip")
    model.residual = {**model.residual, "scale": float("inf")}
    model.save(tmp_path / "model.zip")
    agent = PolicyAgent(tmp_path / "model.zip", run / "final" / "vecnormalize.npz")
    with pytest.raises(ValueError, match=r"^model .*scale must be within"):
        agent.check()


def test_the_shipped_body_policy_corrects_its_scheduled_constant_within_its_scale(body):
    """What its README says: a residual policy of its folder's tuned_actions.json with scale
    0.25, whose (searched) correction moves the scheduled action, by at most 0.25."""
    from hexapod_env.resources import AGENTS

    folder = AGENTS / "pretrained" / "ElSpiderBody-v1"
    agent = _agent(folder)
    table = ConstantTable.from_file(folder / "tuned_actions.json", BODY, body.action_space)
    scheduled = ScheduledAgent(table, body.unwrapped.observation_structure)
    obs, _ = body.reset(seed=2)
    moved = 0.0
    for _ in range(3):
        action = agent.act(obs)
        gap = np.abs(action - scheduled.act(obs)).max()
        assert gap <= 0.25 + 1e-6
        moved = max(moved, gap)
        obs, *_ = body.step(action)
    assert moved > 1e-4  # the correction is not zero
    np.testing.assert_array_equal(agent.residual.table.actions, table.actions)
    assert agent.residual.scale == 0.25
