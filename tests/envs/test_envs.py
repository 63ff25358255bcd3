"""Gymnasium environments: API checks, determinism, fuzzing, rendering, bad kwargs."""

import copy
import os
import pickle

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hexapod_env
from hexapod_env.envs import ElSpiderBodyEnv, ElSpiderGaitEnv, RewardWeights
from hexapod_env.planner import PlannerConfig
from hexapod_env.walker import Walker, WalkerConfig

IDS = (hexapod_env.GAIT_ENV_ID, hexapod_env.BODY_ENV_ID)


def make(env_id, **kw):
    return gym.make(env_id, **kw)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_with_rendering(env_id):
    env = make(env_id, render_mode="rgb_array", width=64, height=48)
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 0
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id)
    sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("env_id", IDS)
def test_depth_rendering(env_id):
    env = make(env_id, render_mode="depth_array", width=40, height=30)
    env.reset(seed=1)
    depth = env.render()
    assert depth.shape == (30, 40) and np.isfinite(depth).all() and depth.max() > depth.min()
    env.close()


def rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, {k: v for k, v in info.items()}))
        if term or trunc:
            break
    return out


def assert_same(a, b):
    assert len(a) == len(b)
    np.testing.assert_array_equal(a[0], b[0])
    for (oa, ra, ta, tra, ia), (ob, rb, tb, trb, ib) in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb and ta == tb and tra == trb
        assert ia == ib


@pytest.mark.parametrize("env_id", IDS)
def test_rollouts_are_bit_identical(env_id):
    rng = np.random.default_rng(0)
    env_a, env_b = make(env_id), make(env_id)
    actions = rng.uniform(-0.5, 0.5, (3, *env_a.action_space.shape)).astype(np.float32)
    assert_same(rollout(env_a, 7, actions), rollout(env_b, 7, actions))
    # reset -> step -> reset(same seed) gives the same state again
    first, _ = env_a.reset(seed=11)
    env_a.step(actions[0])
    again, _ = env_a.reset(seed=11)
    np.testing.assert_array_equal(first, again)


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_and_copy_round_trip(env_id):
    env = make(env_id, speed=(0.1, 0.2))
    obs, _ = env.reset(seed=3)
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        obs_clone, _ = clone.reset(seed=3)
        np.testing.assert_array_equal(obs, obs_clone)
        a = np.zeros(env.action_space.shape, np.float32)
        env.reset(seed=3)
        assert env.step(a)[1] == clone.step(a)[1]


def test_subproc_vec_env_two_workers():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "module:id" makes each worker process import the package (and so register the ids).
    venv = make_vec_env(
        f"hexapod_env:{hexapod_env.BODY_ENV_ID}",
        n_envs=2,
        seed=5,
        vec_env_cls=SubprocVecEnv,
        env_kwargs={"speed": (0.1, 0.3), "reset_noise_scale": 0.01},
    )
    obs = venv.reset()
    assert obs.shape == (2, 56)
    assert not np.array_equal(obs[0], obs[1])  # different ranks differ
    obs, rewards, dones, infos = venv.step(np.zeros((2, 4), np.float32))
    assert np.isfinite(rewards).all() and len(infos) == 2
    venv.close()


@pytest.mark.parametrize("env_id, n_steps, speed", [(IDS[0], 100, 0.3), (IDS[1], 1900, 0.1)])
def test_fuzz_random_extreme_and_non_finite_actions(env_id, n_steps, speed):
    """2000 steps in all (100 gait phases + 1900 body steps), qp every 4th step for speed."""
    env = make(env_id, speed=speed, qp_every=4)
    rng = np.random.default_rng(123)
    shape = env.action_space.shape
    env.reset(seed=0)
    steps = rejected = 0
    while steps < n_steps:
        kind = steps % 4
        if kind == 0:
            a = rng.uniform(-1, 1, shape)
        elif kind == 1:
            a = rng.choice([-1.0, 1.0], shape)
        elif kind == 2:
            a = rng.uniform(-5, 5, shape)  # out of the box: clipped
        else:
            a = rng.uniform(-1, 1, shape)
            a[rng.integers(shape[0])] = rng.choice([np.nan, np.inf, -np.inf])
            with pytest.raises(ValueError, match="finite"):
                env.step(a)
            rejected += 1
            steps += 1
            continue
        obs, r, term, trunc, info = env.step(a.astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(r)
        assert (
            info["reward_cot"]
            + info["reward_speed"]
            + info["reward_alive"]
            + info["reward_fall"]
            + info["reward_progress"]
            == r
        )
        steps += 1
        if term or trunc:
            assert info.get("termination_reason", "") != "" or trunc
            env.reset(seed=int(rng.integers(1 << 30)))
    assert rejected > 0


def test_zero_action_matches_walker_energy_per_metre():
    env = ElSpiderGaitEnv(speed=0.1)
    env.reset(seed=0)  # runs the nominal start-up phase 0
    energy = distance = 0.0
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.zeros(6, np.float32))
        assert not term
        energy += info["energy"]
        distance += info["distance"]
    walker = Walker(PlannerConfig(speed=0.1), WalkerConfig(record=False))
    # The env's seeded reset draws its joint noise from default_rng(seed).
    walker.reset(np.random.default_rng(0), env.reset_noise_scale)
    first = walker.run_phases(1)
    e0, d0 = first.energy, first.distance
    res = walker.run(10 * walker.planner.phase_duration)
    assert res.stop_reason == ""
    assert energy == pytest.approx(res.energy - e0, rel=1e-9)
    assert energy / distance == pytest.approx((res.energy - e0) / (res.distance - d0), rel=1e-9)


def test_progress_weight_pays_for_distance_walked_and_defaults_to_nothing():
    rewards = {}
    for progress in (0.0, 0.6):
        env = ElSpiderGaitEnv(speed=0.1, reward_weights={"speed": 50.0, "progress": progress})
        env.reset(seed=3)
        obs, r, term, trunc, info = env.step(np.zeros(6, np.float32))
        rewards[progress] = (r, info)
    (r0, i0), (r1, i1) = rewards[0.0], rewards[0.6]
    assert i0["reward_progress"] == 0.0 and i1["energy"] == i0["energy"]  # the same walk
    assert i1["reward_progress"] == pytest.approx(0.6 * i1["speed"] / 0.1, rel=1e-12)
    assert r1 == pytest.approx(r0 + i1["reward_progress"], rel=1e-12)
    # CoT and progress terms together: -(E - w m g d) / (m g v* dt).
    m_g = env.mass * 9.81
    joint = -(i1["energy"] - 0.6 * m_g * i1["distance"]) / (m_g * 0.1 * i1["duration"])
    assert i1["reward_cot"] + i1["reward_progress"] == pytest.approx(joint, rel=1e-9)


def test_speed_tolerance_lets_small_speed_errors_pass_free():
    weights = RewardWeights(speed=50.0, speed_tolerance=0.03)
    assert weights.speed_term(0.102, 0.1) == 0.0 and weights.speed_term(0.0975, 0.1) == 0.0
    assert weights.speed_term(0.105, 0.1) == pytest.approx(-50.0 * 0.02**2, rel=1e-9)
    assert weights.speed_term(0.09, 0.1) == pytest.approx(-50.0 * 0.07**2, rel=1e-9)
    rng = np.random.default_rng(0)  # at tolerance 0: the old −w e² to the last bit
    draws = zip(rng.uniform(0, 80, 500).tolist(), rng.uniform(0, 0.6, 500).tolist(), strict=True)
    for i, (w, v) in enumerate(draws):
        v_cmd = (0.1, 0.3)[i % 2]
        assert RewardWeights(speed=w).speed_term(v, v_cmd) == -w * ((v - v_cmd) / v_cmd) ** 2
    env = ElSpiderGaitEnv(speed=0.1, reward_weights={"speed": 50.0, "speed_tolerance": 0.5 - 1e-9})
    env.reset(seed=3)
    info = env.step(np.zeros(6, np.float32))[4]
    assert info["reward_speed"] == 0.0 and abs(info["speed"] / 0.1 - 1.0) > 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"reward_weights": {"progress": -0.5}}, "progress"),
        ({"reward_weights": {"speed_tolerance": 0.5}}, "speed_tolerance"),
        ({"reward_weights": {"speed_tolerance": -0.01}}, "speed_tolerance"),
        ({"controller": "mpc"}, "controller"),
        ({"slope_deg": 35.0}, "slope_deg"),
        ({"slope_deg": (10.0, 5.0)}, "slope_deg"),
        ({"slope_deg": (0.0, 31.0)}, "slope_deg"),
        ({"speed": -0.1}, "speed"),
        ({"speed": (0.3, 0.1)}, "speed"),
        ({"gait": "gallop"}, "gait"),
        ({"kappa": 1.5}, "kappa"),
        ({"friction": 0.0}, "friction"),
        ({"qp_every": 0}, "qp_every"),
        ({"reward_weights": {"cot": -1.0}}, "cot"),
        ({"reward_weights": {"progress": 1e300}}, r"progress must be within \[0, 1e\+06\]"),
        ({"reward_weights": {"fall": float("nan")}}, "fall must be within"),
        ({"reset_noise_scale": 1.0}, "reset_noise"),
    ],
)
@pytest.mark.parametrize("cls", [ElSpiderGaitEnv, ElSpiderBodyEnv])
def test_bad_kwargs_name_the_argument(cls, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cls(**kwargs)


@pytest.mark.parametrize(
    "env_id, mode, steps",
    [(hexapod_env.BODY_ENV_ID, "rgb_array", 5), (hexapod_env.GAIT_ENV_ID, "rgb_array_list", 1)],
)
def test_record_video(tmp_path, env_id, mode, steps):
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        make(env_id, render_mode=mode, width=32, height=24, qp_every=4),
        str(tmp_path),
        episode_trigger=lambda e: True,
    )
    env.reset(seed=0)
    for _ in range(steps):
        env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    assert list(tmp_path.glob("*.mp4"))


def test_extreme_gait_action_at_top_speed_is_handled():
    env = ElSpiderGaitEnv(speed=0.5, qp_every=4)
    env.reset(seed=0)
    # duration scale 0.75 at 0.5 m/s asks for 0.67 m/s, beyond the planner's 0.6 m/s
    obs, r, term, trunc, info = env.step(np.array([0, -1, 0, 0, 0, 0], np.float32))
    assert info["unreachable_action"] is True
    assert np.isfinite(obs).all() and np.isfinite(r)


@pytest.mark.parametrize(
    "env_id, steps", [(hexapod_env.GAIT_ENV_ID, 1), (hexapod_env.BODY_ENV_ID, 3)]
)
def test_frame_list_rendering_follows_simulated_time(env_id, steps):
    env = make(env_id, render_mode="rgb_array_list", width=32, height=24, qp_every=4)
    env.reset(seed=0)
    start = env.unwrapped.walker.time
    first = env.render()
    assert len(first) == round(start * 30) + 1  # the reset's own walking, then the first obs
    zero = np.zeros(env.action_space.shape, np.float32)
    duration = sum(env.step(zero)[4]["duration"] for _ in range(steps))
    frames = env.render()
    assert abs(len(frames) - duration * 30) <= 1
    assert all(f.shape == (24, 32, 3) and f.dtype == np.uint8 for f in frames)
    assert env.render() == []  # taken: nothing new since the last call
    env.close()


@pytest.mark.parametrize("cls", [ElSpiderGaitEnv, ElSpiderBodyEnv])
def test_slope_range_draws_a_terrain_per_episode(cls):
    env = cls(slope_deg=(0.0, 10.0), qp_every=4)
    slope_index = list(env.observation_structure).index("slope")
    offset = sum(list(env.observation_structure.values())[:slope_index])
    slopes = []
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert 0.0 <= info["slope_deg"] <= 10.0
        assert obs[offset] == pytest.approx(np.radians(info["slope_deg"]), rel=1e-6)
        normal = env.unwrapped.walker.normal
        assert np.degrees(np.arccos(normal[2])) == pytest.approx(info["slope_deg"], abs=1e-9)
        obs, _, terminated, _, step_info = env.step(np.zeros(env.action_space.shape))
        assert not terminated and step_info["energy"] > 0
        slopes.append(info["slope_deg"])
    assert len(set(slopes)) == 3
    again = cls(slope_deg=(0.0, 10.0), qp_every=4)
    assert again.reset(seed=1)[1]["slope_deg"] == slopes[1]


def test_gait_v1_widens_the_box_and_keeps_the_baseline():
    from hexapod_env.envs import GAIT_ACTIONS, GAIT_ACTIONS_V1

    v1 = make(hexapod_env.GAIT_V1_ENV_ID, speed=0.1, qp_every=4)
    assert v1.unwrapped.action_ranges == GAIT_ACTIONS_V1
    assert [r.nominal for r in GAIT_ACTIONS_V1] == [r.nominal for r in GAIT_ACTIONS]
    wider = {r.name for r, o in zip(GAIT_ACTIONS_V1, GAIT_ACTIONS, strict=True) if r != o}
    assert wider == {"step_length", "step_height", "body_height"}
    cfg = v1.unwrapped.phase_config(np.array([1, 0, 1, -1, 1, 0], np.float32))
    assert (cfg.step_length, cfg.step_height, cfg.body_height) == (0.25, 0.03, 0.75)
    check_env(v1.unwrapped, skip_render_check=True)
    # The zero action is the paper's nominal plan in both versions: same walk, bit for bit.
    v0 = make(hexapod_env.GAIT_ENV_ID, speed=0.1, qp_every=4)
    for env in (v0, v1):
        env.reset(seed=3)
    for _ in range(3):
        a = v0.step(np.zeros(6, np.float32))
        b = v1.step(np.zeros(6, np.float32))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]
    # The corner v0 cannot reach walks in v1 (no fallback to the nominal phase).
    v1.reset(seed=4)
    _, _, term, _, info = v1.step(np.array([-0.33, 0, 0.53, -0.8, 1, 0], np.float32))
    assert not term and not info["unreachable_action"]
    assert v1.unwrapped.walker.planner.config.body_height == pytest.approx(0.75)


def test_action_range_normalised_inverts_value():
    from hexapod_env.envs import GAIT_ACTIONS_V1

    for r in GAIT_ACTIONS_V1:  # asymmetric about the nominal value
        for a in (-1.0, -0.3, 0.0, 0.6, 1.0):
            assert r.normalised(r.value(a)) == pytest.approx(a, abs=1e-12)
        with pytest.raises(ValueError, match=r.name):
            r.normalised(r.high + 0.01)


@pytest.mark.parametrize("speed, slope", [(0.05, 0.0), (0.3, 10.0)])
@pytest.mark.parametrize("env_id", (*IDS, hexapod_env.GAIT_V1_ENV_ID))
def test_wave_gait_resets_and_walks_at_its_defaults(env_id, speed, slope):
    """Issue 20: ``gym.make(..., gait="wave").reset()`` raised "planner target unreachable"."""
    env = make(env_id, gait="wave", speed=speed, slope_deg=slope)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(2):
        _, _, terminated, truncated, info = env.step(zero)
        assert not terminated and not truncated, info.get("termination_reason")
        assert not info.get("unreachable_action", False)
    env.close()


def test_observation_of_a_diverged_state_is_finite_and_laid_out_in_order():
    """task.observe: the entries in OBSERVATION_STRUCTURE's order (the feet in contact,
    the gait clock, the power, an env's own trailing entries), and a state gone NaN or inf
    reaches the policy as 0 and ±1e6, never as NaN."""
    from hexapod_env.envs import task

    env = make(hexapod_env.BODY_V1_ENV_ID)
    env.reset(seed=0)
    walker = env.unwrapped.walker
    obs = task.observe(walker, 0.1, 0.0, 0.25, 500.0, extra=(0.7,))
    layout = dict(task.OBSERVATION_STRUCTURE)
    assert obs.shape == (sum(layout.values()) + 1,) and obs.dtype == np.float32
    names = list(layout)
    start = {n: sum(layout[m] for m in names[: names.index(n)]) for n in names}
    contacts = obs[start["foot_contacts"] : start["foot_contacts"] + 6]
    assert np.array_equal(contacts, walker.index.feet_in_contact(walker.data))
    assert contacts.sum() >= 3  # standing on the ground at reset
    assert obs[start["gait_phase"]] == pytest.approx(1.0) and obs[-2] == pytest.approx(0.5)
    assert obs[-1] == np.float32(0.7)
    walker.data.qvel[6] = np.nan
    walker.data.qvel[7] = np.inf
    walker.data.qpos[8] = -np.inf
    obs = task.observe(walker, 0.1, 0.0, 0.25, 500.0)
    assert np.isfinite(obs).all()
    joints_q, joints_qd = start["joint_positions"], start["joint_velocities"]
    assert obs[joints_qd] == 0.0 and obs[joints_qd + 1] == np.float32(1e6)
    assert obs[joints_q + 1] == np.float32(-1e6)
