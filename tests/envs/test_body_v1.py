"""``ElSpiderBody-v1``: trunk targets and the upcoming steps' plan at 10 Hz (issue 23)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hexapod_env
from hexapod_env.envs import BODY_V1_ACTIONS
from hexapod_env.envs.body import ACTION_PERIOD, NOMINAL_TRUNK

V1 = hexapod_env.BODY_V1_ENV_ID


def action(**values) -> np.ndarray:
    """The normalised v1 action giving the named rows these physical values (others 0)."""
    return np.array(
        [r.normalised(values.get(r.name, r.nominal)) for r in BODY_V1_ACTIONS], np.float32
    )


def test_gymnasium_check_env_and_spaces():
    env = gym.make(V1)
    assert env.action_space.shape == (8,)
    assert env.spec.max_episode_steps == 300
    check_env(env.unwrapped)


def test_the_zero_action_walks_exactly_as_body_v0s():
    v0, v1 = gym.make(hexapod_env.BODY_ENV_ID), gym.make(V1)
    obs0, _ = v0.reset(seed=4)
    obs1, _ = v1.reset(seed=4)
    np.testing.assert_array_equal(obs0, obs1[:-1])
    for _ in range(12):  # across the first phase boundary (1 s at 0.1 m/s)
        obs0, r0, *_, info0 = v0.step(np.zeros(4, np.float32))
        obs1, r1, *_, info1 = v1.step(np.zeros(8, np.float32))
        np.testing.assert_array_equal(obs0, obs1[:-1])
        assert info0["energy"] == info1["energy"] and info0["reward_cot"] == info1["reward_cot"]
        assert info1["phase_sources"] in ((), ("action",)) and info1["trunk_source"] == "action"
        assert not info1["unreachable_action"]


def test_the_speed_term_and_the_last_observation_are_the_average_speed_since_reset():
    env = gym.make(V1, speed=0.2, reward_weights={"speed": 50.0})
    obs, _ = env.reset(seed=1)
    assert obs.shape == (57,) and obs[-1] == 0.0
    assert list(env.unwrapped.observation_structure)[-1] == "episode_speed"
    distance = duration = 0.0
    for _ in range(15):
        obs, reward, *_, info = env.step(np.zeros(8, np.float32))
        distance += info["distance"]
        duration += info["duration"]
        average = distance / duration
        assert obs[-1] == pytest.approx(average, rel=1e-6)
        assert info["reward_speed"] == pytest.approx(-50.0 * (average / 0.2 - 1.0) ** 2)
        assert info["speed"] == pytest.approx(info["distance"] / info["duration"])
    assert abs(info["speed"] - average) > 0.01  # the step's own speed is not what is charged


def test_with_a_speed_schedule_the_speed_term_is_against_the_mean_command_since_reset():
    env = gym.make(V1, speed=0.1, speed_schedule=[(0.5, 0.2)], reward_weights={"speed": 50.0})
    obs, _ = env.reset(seed=1)
    assert obs.shape == (60,)
    assert list(env.unwrapped.observation_structure)[-4:] == [
        "next_commanded_speed",
        "time_to_command_change",
        "episode_speed",
        "episode_command",
    ]
    distance = duration = 0.0
    for _ in range(10):
        obs, reward, *_, info = env.step(np.zeros(8, np.float32))
        distance += info["distance"]
        duration += info["duration"]
    mean_command = (0.1 * 0.5 + 0.2 * (duration - 0.5)) / duration  # [m/s]
    assert obs[-2] == pytest.approx(distance / duration, rel=1e-6)
    assert obs[-1] == pytest.approx(mean_command, rel=1e-6)
    expected = -50.0 * (distance / duration / mean_command - 1.0) ** 2
    assert info["reward_speed"] == pytest.approx(expected)
    assert env.unwrapped.commanded_speed == 0.2
    cfg = env.unwrapped.walker.planner.phase(1).config  # phase 1 starts at 1 s, at 0.2 m/s
    assert cfg.speed == 0.2


def test_footholds_apply_to_the_upcoming_phases_and_never_to_the_running_one():
    env = gym.make(V1)
    env.reset(seed=0)
    planner = env.unwrapped.walker.planner
    long_tall = action(step_length=0.16, step_height=0.05, body_height=0.6, stance_width=-0.05)
    planned = []
    for _ in range(15):
        *_, info = env.step(long_tall)
        planned += info["phase_sources"]
    assert planned == ["action"]  # phase 1 starts at 1 s; phase 2 (1.6 s long) not yet
    assert planner.phase(0).config == env.unwrapped.nominal_config(0.1)  # the running one
    cfg = planner.phase(1).config
    assert (cfg.step_length, cfg.step_height, cfg.body_height, cfg.stance_width) == (
        pytest.approx(0.16),
        pytest.approx(0.05),
        pytest.approx(0.6),
        pytest.approx(-0.05),
    )
    assert planner.phase_duration_of(1) == pytest.approx(0.16 / 0.1)
    assert info["distance"] > 0.0


def test_a_phase_is_planned_within_the_period_it_starts_in_at_the_actions_clock_rate():
    env = gym.make(V1)
    env.reset(seed=0)
    u = env.unwrapped
    fast = action(speed_scale=1.4)
    tau, i = 0.0, 0
    while tau + 1e-9 < 1.0:  # phase 1 starts at planner time 1 s (0.1 m / 0.1 m/s)
        *_, info = env.step(fast)
        assert info["phase_sources"] == ()
        tau = u.modulator.planner_time(u.walker.time + ACTION_PERIOD)
        i += 1
    assert 7 <= i < 10  # the clock speeds up by at most 0.05 per period
    *_, info = env.step(fast)  # the period in which phase 1 starts plans it
    assert info["phase_sources"] == ("action",)


def test_trunk_targets_move_at_most_their_rate_limit_per_period():
    env = gym.make(V1)
    env.reset(seed=0)
    u = env.unwrapped
    extreme = action(speed_scale=0.6, height_offset=-0.08, pitch_offset=0.1, roll_offset=-0.1)
    before = np.array(NOMINAL_TRUNK)
    for _ in range(5):
        *_, info = env.step(extreme)
        goal = np.array(u.modulator.values(u.walker.time)[0])
        np.testing.assert_allclose(goal - before, [-0.05, -0.005, 0.01, -0.01], atol=1e-12)
        before = goal
    assert info["speed_scale"] == pytest.approx(0.75)


def test_an_unreachable_phase_falls_back_and_an_unreachable_trunk_holds():
    env = gym.make(V1)
    env.reset(seed=0)
    # Long steps from a tall, wide stance straighten the knees: out of the planner's reach.
    out_of_reach = action(step_length=0.25, body_height=0.75, stance_width=0.12)
    sources, flagged = [], []
    for _ in range(25):
        obs, reward, term, trunc, info = env.step(out_of_reach)
        sources += info["phase_sources"]
        if info["phase_sources"]:
            flagged.append(info["unreachable_action"])
        assert np.isfinite(obs).all() and np.isfinite(reward) and not term
    assert sources == ["nominal", "nominal"] and flagged == [True, True]
    # A tall narrow stance with long steps is reachable, but not with the trunk raised too.
    env.reset(seed=0)
    trunks = []
    for _ in range(40):
        a = action(height_offset=0.05, step_length=0.25, body_height=0.75, stance_width=-0.25)
        obs, reward, term, trunc, info = env.step(a)
        trunks.append(info["trunk_source"])
        assert np.isfinite(obs).all() and not term, info["termination_reason"]
    assert "hold" in trunks and trunks[0] == "action"


def test_a_trunk_target_out_of_reach_stops_the_walk_instead_of_raising():
    """The walker's own guard: a modulated sample out of reach stops the walk."""
    env = gym.make(V1)
    env.reset(seed=0)
    u = env.unwrapped
    u.modulator.set_target(u.walker.time, np.array([1.0, 0.6, 0.0, 0.0]))  # 0.6 m up
    seg = u.run_walker(u.walker.time + ACTION_PERIOD)
    assert u.walker.stop_reason == "plan_unreachable"
    assert seg["duration"] < ACTION_PERIOD
    assert np.all(u.walker.data.ctrl == 0.0)
    obs, reward, term, _, info = env.step(np.zeros(8, np.float32))
    assert term and info["termination_reason"] == "plan_unreachable"
    assert np.isfinite(obs).all() and np.isfinite(reward)


def test_seeded_random_actions_are_deterministic():
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (6, 8)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = gym.make(V1, qp_every=4)
        out = [env.reset(seed=9)[0]]
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            out.append((obs, r, info["phase_sources"], info["trunk_source"]))
        runs.append(out)
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    for a, b in zip(runs[0][1:], runs[1][1:], strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]


def test_the_modulators_kept_blend_is_the_blend_made_afresh():
    """TrajectoryModulator keeps its blend per time: every answer (values, planner time,
    modulation) equals a fresh modulator's that replays the same targets, whatever the
    order of the queries; set_target and reset forget it; a shallow copy has buffers of its
    own; a speed scale not > 0 is refused."""
    import copy

    from hexapod_env.envs.body import TrajectoryModulator

    kept = TrajectoryModulator()
    targets = [(0.0, (1.2, 0.01, 0.02, -0.03)), (0.06, (0.8, -0.02, 0.0, 0.05))]
    targets += [(0.13, (1.0, 0.0, 0.0, 0.0))]  # each before the last blend has ended
    times = [0.0, 0.05, 0.05, 0.07, 0.0, 0.1, 0.1, 0.13, 0.07]  # after each target's start

    def answers(modulator, t):
        out = np.empty(11)
        tau = modulator.modulation(t, out)
        return modulator.values(t), modulator.planner_time(t), tau, out.tolist()

    for start, goal in targets:
        kept.set_target(start, np.array(goal))
        fresh = TrajectoryModulator()
        for s, g in targets[: targets.index((start, goal)) + 1]:
            fresh.set_target(s, np.array(g))
        for t in times:
            t += start
            reference = copy.deepcopy(fresh)
            reference.planner_time(-1.0)  # a blend at another time first: t's is made afresh
            assert answers(kept, t) == answers(reference, t)
    twin = copy.copy(kept)
    before = answers(twin, 0.25)
    answers(kept, 0.21)  # the original blends at another time
    assert answers(twin, 0.25) == before
    kept.reset()
    assert answers(kept, 0.05) == answers(TrajectoryModulator(), 0.05)
    for scale in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="speed scale"):
            kept.set_target(0.1, np.array([scale, 0.0, 0.0, 0.0]))


def test_the_nominal_config_follows_each_episodes_slope():
    """The env keeps its last nominal config only while its inputs stay: each reset's new
    slope (a slope_deg range) gives a config of that slope, equal to one made afresh."""
    from hexapod_env.planner import PlannerConfig

    env = gym.make(V1, slope_deg=(0.0, 15.0))
    u = env.unwrapped
    slopes = set()
    for seed in range(3):
        env.reset(seed=seed)
        config = u.nominal_config(u.commanded_speed)
        assert config.slope_deg == u.slope_deg and u.walker.planner.config.slope_deg == u.slope_deg
        fresh = PlannerConfig(
            gait=u.gait, speed=u.commanded_speed, slope_deg=u.slope_deg, body_motion=u.body_motion
        )
        assert config == fresh
        slopes.add(u.slope_deg)
    assert len(slopes) == 3


def test_a_diverged_state_reaches_the_policy_finite_episode_speed_included():
    """v1's own trailing entry (the average speed since reset) goes through the same
    NaN guard as the rest of the observation."""
    env = gym.make(V1)
    env.reset(seed=0)
    env.step(np.zeros(8, np.float32))
    u = env.unwrapped
    u.walker.data.qpos[0] = np.nan  # the trunk's x: the average speed becomes NaN
    assert np.isnan(u.episode_speed())
    obs = u._observation()
    assert np.isfinite(obs).all() and obs[-1] == 0.0
