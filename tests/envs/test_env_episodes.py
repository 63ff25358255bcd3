"""Episodes and rewards: lost ground ends an episode, every reward term is bounded, and the
controller's friction coefficient is its own argument (issue 21, points 1 and 2)."""

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env
from hexapod_env.envs.task import COT_BOUND, MAX_FOOT_SLIP, MAX_SPEED_ERROR
from hexapod_env.model.motors import DEFAULT_MOTORS

TERMS = ("reward_cot", "reward_speed", "reward_alive", "reward_fall", "reward_progress")


def walk(env, n_steps, seed=0, action=None, rng=None):
    """Step an env until it ends or ``n_steps`` steps; returns the list of (reward, info)."""
    env.reset(seed=seed)
    out = []
    for _ in range(n_steps):
        a = np.zeros(env.action_space.shape) if action is None else action
        if rng is not None:
            a = rng.uniform(-1, 1, env.action_space.shape)
        _, r, term, trunc, info = env.step(np.asarray(a, np.float32))
        out.append((r, term, info))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id", [hexapod_env.BODY_ENV_ID, hexapod_env.GAIT_V1_ENV_ID])
def test_a_slide_down_a_slippery_slope_ends_the_episode(env_id):
    # The case: at 30 deg on mu 0.05 the robot slid 224 m in 10 s (-399,242 reward).
    env = gym.make(env_id, speed=0.1, slope_deg=30, friction=0.05, qp_every=4)
    steps = walk(env, 100)
    reward, terminated, info = steps[-1]
    assert terminated and info["termination_reason"] == "lost_ground:speed"
    walker = env.unwrapped.walker
    assert walker.time <= 0.5  # caught within 0.1 s windows, even inside a 1 s gait phase
    assert abs(info["episode_distance"]) < 0.5
    assert info["reward_fall"] == -20.0 and info["reward_alive"] == 0.0
    assert reward == sum(info[t] for t in TERMS)
    # The walk stays stopped: a further step walks no further and ends again.
    time = walker.time
    _, _, terminated, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert terminated and walker.time == time and info["termination_reason"] == "lost_ground:speed"


def test_a_slow_slide_ends_on_foot_slip():
    # At mu 0.5 on 30 deg (below tan 30 = 0.577) the trunk slides slower than the speed
    # bound, but the stance feet drift more than MAX_FOOT_SLIP from where they touched down.
    env = gym.make(hexapod_env.BODY_ENV_ID, speed=0.1, slope_deg=30, friction=0.5, qp_every=4)
    steps = walk(env, 100)
    _, terminated, info = steps[-1]
    assert terminated and info["termination_reason"] == "lost_ground:slip"
    assert MAX_FOOT_SLIP < info["max_foot_slip"] < MAX_FOOT_SLIP + 0.1
    assert len(steps) < 30  # 3 s, not the whole 10 s episode


@pytest.mark.parametrize("env_id", [hexapod_env.BODY_ENV_ID, hexapod_env.GAIT_ENV_ID])
def test_ordinary_walks_do_not_lose_the_ground(env_id):
    # Random actions on flat ground at qp_every 4 (the fuzz test's setting) walk on.
    env = gym.make(env_id, speed=0.1, qp_every=4)
    n = min(40, env.spec.max_episode_steps)  # 4 s of the body env, 16 phases of the gait env
    steps = walk(env, n, seed=3, rng=np.random.default_rng(7))
    assert len(steps) == n and not any(term for _, term, _ in steps)
    assert all(info["termination_reason"] == "" for _, _, info in steps)
    assert max(info["max_foot_slip"] for _, _, info in steps) < MAX_FOOT_SLIP


def test_speed_and_progress_terms_stop_at_their_bounds_on_a_slide():
    weights = {"speed": 2.0, "progress": 0.6}
    env = gym.make(
        hexapod_env.BODY_ENV_ID, speed=0.1, slope_deg=30, friction=0.05, reward_weights=weights
    )
    _, _, info = walk(env, 100)[-1]
    assert info["speed"] < 0.1 - MAX_SPEED_ERROR  # the measurement is reported unclipped
    ratio = MAX_SPEED_ERROR / 0.1
    assert info["reward_speed"] == pytest.approx(-2.0 * ratio**2, rel=1e-12)
    assert info["reward_progress"] == pytest.approx(0.6 * (1 - ratio), rel=1e-12)


def test_cot_term_stops_at_its_bound():
    # Motors with 10^4 times the winding resistance burn ~1000 kW holding the robot up.
    motors = DEFAULT_MOTORS.scaled(resistance=1e4)
    env = gym.make(hexapod_env.BODY_ENV_ID, motors=motors, reward_weights={"cot": 1.5})
    _, _, info = walk(env, 1)[0]
    assert info["cot"] > COT_BOUND
    assert info["reward_cot"] == -1.5 * COT_BOUND


@pytest.mark.parametrize("env_id", [hexapod_env.BODY_ENV_ID, hexapod_env.GAIT_ENV_ID])
def test_every_reward_term_is_bounded_as_documented(env_id):
    # The env's own reward function, driven beyond each bound in both directions.
    w = {"cot": 1.0, "speed": 2.0, "alive": 1.5, "fall": 20.0, "progress": 0.6}
    env = gym.make(env_id, speed=0.05, reward_weights=w).unwrapped
    env.reset(seed=0)
    v, ratio = 0.05, MAX_SPEED_ERROR / 0.05
    for cot in (-1e12, 1e12):
        for speed in (-1e3, 1e3):
            for ended in (False, True):
                terms = env.reward_terms(cot, speed, ended)
                assert abs(terms["reward_cot"]) == COT_BOUND * w["cot"]
                assert terms["reward_speed"] == pytest.approx(-w["speed"] * ratio**2, rel=1e-12)
                bound = w["progress"] * (1 + np.sign(speed) * ratio)
                assert terms["reward_progress"] == pytest.approx(bound, rel=1e-12)
                assert terms["reward_alive"] == (0.0 if ended else w["alive"])
                assert terms["reward_fall"] == (-w["fall"] if ended else 0.0)
    assert env.reward_terms(0.0, v, False)["reward_speed"] == 0.0


@pytest.mark.parametrize("env_id", [hexapod_env.BODY_ENV_ID, hexapod_env.GAIT_ENV_ID])
def test_controller_friction_defaults_below_the_grounds_and_is_reported(env_id):
    env = gym.make(env_id, friction=0.5, qp_every=4)
    _, info = env.reset(seed=0)
    assert (info["friction"], info["controller_friction"]) == (0.5, 0.375)  # 0.75 x mu
    assert env.unwrapped.walker.controller.limits.friction == 0.375
    info = env.step(np.zeros(env.action_space.shape, np.float32))[4]
    assert (info["friction"], info["controller_friction"]) == (0.5, 0.375)
    # The default ground keeps the controller's 0.6 to the bit (0.75 * 0.8 in binary is not).
    default = gym.make(env_id, qp_every=4)
    assert default.reset(seed=0)[1]["controller_friction"] == 0.6


def test_controller_friction_is_its_own_argument():
    env = gym.make(hexapod_env.GAIT_ENV_ID, friction=0.5, controller_friction=0.5, qp_every=4)
    _, info = env.reset(seed=0)
    assert info["controller_friction"] == 0.5
    assert env.unwrapped.walker.controller.limits.friction == 0.5
    with pytest.raises(ValueError, match=r"controller_friction must be within \(0, 2\]"):
        gym.make(hexapod_env.GAIT_ENV_ID, controller_friction=0.0)
    with pytest.raises(TypeError, match="controller_friction"):
        gym.make(hexapod_env.GAIT_ENV_ID, controller_friction="0.5")


def test_evaluation_results_report_both_friction_coefficients():
    from hexapod_env.rl.episodes import Setting, ZeroAgent, run_episode

    res = run_episode(
        hexapod_env.BODY_ENV_ID,
        ZeroAgent((4,)),
        Setting(0.1, 0.0),
        seed=0,
        env_kwargs={"friction": 0.5, "qp_every": 4},
        max_steps=2,
    )
    assert (res["friction"], res["controller_friction"]) == (0.5, 0.375)
    assert res["termination_reason"] == "" and not res["fell"]
