"""A valid action never makes ``step()`` raise: an unreachable phase falls back to the
nominal one, then to a recovery step, and ends the episode cleanly as ``plan_unreachable``
only when none is reachable (the spirit of issue 21)."""

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env

ENV_IDS = (
    hexapod_env.GAIT_ENV_ID,
    hexapod_env.GAIT_V1_ENV_ID,
    hexapod_env.BODY_ENV_ID,
    hexapod_env.BODY_V1_ENV_ID,
)
GAITS = ("tripod", "quadruped", "wave")


def corner_walk(env, n_steps, rng_seed=0, reset_seed=1):
    """Step ``env`` with seeded corner actions (every entry ±1); returns the infos."""
    rng = np.random.default_rng(rng_seed)
    env.reset(seed=reset_seed)
    infos = []
    for _ in range(n_steps):
        a = rng.choice([-1.0, 1.0], env.action_space.shape).astype(np.float32)
        obs, reward, term, trunc, info = env.step(a)
        infos.append((obs, reward, term, info))
        if term or trunc:
            break
    return infos


def test_a_phase_whose_nominal_fallback_is_unreachable_takes_a_recovery_step():
    # Before the fix, the 10th step raised "planner target unreachable: leg LH ... phase 10":
    # a short step left the hind feet far behind, so the nominal step was out of reach too.
    env = gym.make(hexapod_env.GAIT_V1_ENV_ID, gait="quadruped", qp_every=4)
    steps = corner_walk(env, 10)
    assert len(steps) == 10
    obs, reward, term, info = steps[-1]
    assert info["phase_source"] == "recovery" and info["unreachable_action"]
    assert not term and info["termination_reason"] == ""
    assert np.isfinite(obs).all() and np.isfinite(reward)
    assert info["distance"] > 0.0  # the recovery step walks on


def test_no_reachable_phase_ends_the_episode_as_plan_unreachable(monkeypatch):
    env = gym.make(hexapod_env.GAIT_V1_ENV_ID, gait="quadruped", qp_every=4)
    # Without any fallback, the 2nd corner action (unreachable) leaves no phase to walk.
    monkeypatch.setattr(env.unwrapped, "recovery_configs", lambda k: ())
    steps = corner_walk(env, 4)
    obs, reward, term, info = steps[-1]
    assert len(steps) == 2 and term
    assert info["termination_reason"] == "plan_unreachable" and info["phase_source"] == ""
    assert info["reward_fall"] == -env.unwrapped.weights.fall and info["reward_alive"] == 0.0
    assert info["duration"] == 0.0 and np.isfinite(obs).all() and np.isfinite(reward)
    # Stepping a finished episode on neither raises nor walks.
    obs, reward, term, _, info = env.step(env.action_space.sample())
    assert term and info["duration"] == 0.0 and np.isfinite(reward)


@pytest.mark.parametrize("gait", GAITS)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_and_corner_actions_never_raise(env_id, gait):
    env = gym.make(env_id, gait=gait, speed=0.1, qp_every=4)
    env.action_space.seed(3)
    env.reset(seed=3)
    shape = env.action_space.shape
    actions = [env.action_space.sample() for _ in range(2)]
    actions += [np.full(shape, -1.0), np.full(shape, 1.0), np.array([1.0, -1.0] * 4)[: shape[0]]]
    for a in actions:
        obs, reward, term, trunc, info = env.step(np.asarray(a, np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        if term or trunc:
            assert info["termination_reason"] != "" or trunc
            break
