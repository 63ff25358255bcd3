"""Changing commands (issue 22, point 2): the commanded speed follows a schedule within an
episode, the policy sees the next command and the time until it, the reward charges the
command in force and the nominal plan follows it; without a schedule nothing changes."""

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env
from hexapod_env.energy import STANDARD_GRAVITY
from hexapod_env.envs import task
from hexapod_env.envs.commands import PREVIEW_HORIZON, RandomSpeedSteps

GAIT = "hexapod_env/ElSpiderGait-v1"
ZERO = np.zeros(6)


def _walk(env, n_steps, action=ZERO):
    """Observations, rewards and infos of ``n_steps`` steps of one action (the step's
    end time in info["time"])."""
    rows = []
    for _ in range(n_steps):
        obs, reward, terminated, truncated, info = env.step(action)
        assert not terminated, info["termination_reason"]
        rows.append((obs, reward, {**info, "time": env.unwrapped.walker.time}))
    return rows


def test_a_profile_adds_the_preview_to_the_observation_and_it_matches():
    env = gym.make(GAIT, speed=0.1, speed_schedule=[(3.5, 0.2), (6.75, 0.15)])
    u = env.unwrapped
    names = list(u.observation_structure)
    assert names[-2:] == ["next_commanded_speed", "time_to_command_change"]
    assert env.observation_space.shape == (task.OBS_SIZE + 2,)
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape
    t = u.walker.time
    np.testing.assert_allclose(obs[-2:], [0.2, 3.5 - t], rtol=1e-6)
    seen = []
    for obs, _, info in _walk(env, 10):
        t = info["time"]
        expected = (0.2, 3.5 - t) if t < 3.5 else (0.15, 6.75 - t) if t < 6.75 else None
        if expected is None:  # the profile is done: the command itself, the horizon
            expected = (0.15, PREVIEW_HORIZON)
        np.testing.assert_allclose(obs[-2:], expected, rtol=1e-6)
        assert obs[0] == np.float32(0.1 if t < 3.5 else 0.2 if t < 6.75 else 0.15)
        seen.append(expected)
    assert len({e[0] for e in seen}) == 2  # the walk saw both changes
    assert seen[-1] == (0.15, PREVIEW_HORIZON)  # and went past the last


def test_without_a_schedule_the_observation_keeps_its_layout():
    env = gym.make(GAIT, speed=0.1)
    assert env.unwrapped.observation_structure == task.OBSERVATION_STRUCTURE
    assert env.observation_space.shape == (task.OBS_SIZE,)


def test_a_change_after_the_episode_changes_nothing_else():
    """The schedule's machinery on, its change never reached: the same walk, bit for bit."""

    def episode(**kw):
        env = gym.make(GAIT, speed=(0.1, 0.2), **kw)
        obs, _ = env.reset(seed=4)
        rng = np.random.default_rng(1)
        rows = _walk(env, 4, rng.uniform(-1, 1, 6))
        return [obs] + [r[0] for r in rows], [r[1] for r in rows]

    plain_obs, plain_rewards = episode()
    late_obs, late_rewards = episode(speed_schedule=[(1000.0, 0.3)])
    assert plain_rewards == late_rewards
    for a, b in zip(plain_obs, late_obs, strict=True):
        np.testing.assert_array_equal(a, b[: task.OBS_SIZE])


def test_the_zero_action_plan_follows_the_new_command():
    env = gym.make(GAIT, speed=0.1, speed_schedule=[(4.5, 0.2)])
    env.reset(seed=1)
    u = env.unwrapped
    rows = _walk(env, 12)
    planner = u.walker.planner
    for k in range(1, len(rows) + 1):  # step k planned phase k
        start = planner.phase_start_time(k)
        assert planner.phase(k).config.speed == (0.2 if start >= 4.5 else 0.1)
    before = [info["speed"] for _, _, info in rows if info["time"] <= 4.5]
    after = [info["speed"] for _, _, info in rows if info["time"] - info["duration"] >= 6.0]
    assert before and after
    assert abs(np.mean(before) - 0.1) < 0.02
    assert np.mean(after) > 0.17  # the robot walks at the new command


def test_the_reward_charges_the_time_weighted_mean_command_of_the_phase():
    env = gym.make(GAIT, speed=0.1, speed_schedule=[(3.5, 0.2)])
    env.reset(seed=2)
    mass = env.unwrapped.mass
    straddled = 0
    for _, reward, info in _walk(env, 5):
        t1 = info["time"]
        t0 = t1 - info["duration"]
        if t0 < 3.5 < t1:
            v = (0.1 * (3.5 - t0) + 0.2 * (t1 - 3.5)) / (t1 - t0)
            straddled += 1
        else:
            v = 0.1 if t1 <= 3.5 else 0.2
        assert info["commanded_speed"] == pytest.approx(v, rel=1e-12)
        cot = info["energy"] / (mass * STANDARD_GRAVITY * v * info["duration"])
        assert info["cot"] == pytest.approx(cot, rel=1e-12)
        assert info["reward_cot"] == pytest.approx(-cot, rel=1e-12)
        expected_speed = -2.0 * ((info["speed"] - v) / v) ** 2
        assert info["reward_speed"] == pytest.approx(expected_speed, rel=1e-12)
        terms = ("reward_cot", "reward_speed", "reward_alive", "reward_fall", "reward_progress")
        assert reward == sum(info[t] for t in terms)
    assert straddled == 1


def _random_episode(seed, n_steps=14):
    env = gym.make(GAIT, speed=(0.08, 0.2), speed_schedule=RandomSpeedSteps(mean_hold=2.5))
    obs, _ = env.reset(seed=seed)
    rows = _walk(env, n_steps)
    return [obs] + [r[0] for r in rows], env.unwrapped.command, env.unwrapped.walker.time


def _changes(command, until):
    """The (time [s], speed [m/s]) changes of a command up to ``until`` [s]."""
    out, t = [], 0.0
    while (change := command.next_change(t)) is not None and change[0] <= until:
        out.append(change)
        t = change[0]
    return out


def test_random_steps_are_seeded_and_stay_in_the_range():
    obs_a, command_a, end = _random_episode(3)
    obs_b, _, _ = _random_episode(3)
    for a, b in zip(obs_a, obs_b, strict=True):
        np.testing.assert_array_equal(a, b)
    commands = [float(o[0]) for o in obs_a]
    assert len(set(commands)) >= 3  # the command changed within the episode, twice at least
    changes = _changes(command_a, end)
    assert len(changes) >= 2
    assert all(0.08 <= v <= 0.2 for _, v in changes)
    assert (np.diff([0.0] + [t for t, _ in changes]) >= 1.0).all()  # min_hold
    _, command_c, _ = _random_episode(4, n_steps=1)
    assert _changes(command_c, 5.0)[:1] != changes[:1]


def test_a_pickled_or_copied_env_draws_the_same_random_steps():
    env = gym.make(GAIT, speed=(0.08, 0.2), speed_schedule=RandomSpeedSteps(mean_hold=2.0))
    env.reset(seed=5)
    env.step(ZERO)
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    walks = [[e.step(ZERO)[0] for _ in range(6)] for e in [env, *clones]]
    assert len({float(o[0]) for o in walks[0]}) >= 2  # a change among the steps compared
    for walk in walks[1:]:
        for a, b in zip(walks[0], walk, strict=True):
            np.testing.assert_array_equal(a, b)


def test_true_means_random_steps_with_the_default_hold():
    env = gym.make(GAIT, speed=(0.1, 0.2), speed_schedule=True)
    assert env.unwrapped.speed_schedule == RandomSpeedSteps()
    assert env.observation_space.shape == (task.OBS_SIZE + 2,)


def test_the_body_env_plan_follows_the_new_command():
    env = gym.make(hexapod_env.BODY_ENV_ID, speed=0.1, speed_schedule=[(2.0, 0.2)])
    env.reset(seed=0)
    u = env.unwrapped
    speeds = []
    for _ in range(60):
        _, _, terminated, _, info = env.step(np.zeros(4))
        assert not terminated
        speeds.append((u.walker.time, info["speed"], info["commanded_speed"]))
    assert u.walker.planner.config.speed == 0.2
    before = np.mean([s for t, s, _ in speeds if 0.5 < t <= 2.0])
    after = np.mean([s for t, s, _ in speeds if t > 4.0])
    assert abs(before - 0.1) < 0.03 and after > 0.16
    assert speeds[-1][2] == 0.2


def test_lost_ground_compares_with_the_command_in_force():
    """After a step from 0.05 to 0.5 m/s, a window at 1.8 m/s is within 1.5 m/s of it."""
    env = gym.make(GAIT, speed=0.05, speed_schedule=[(0.5, 0.5)])
    env.reset(seed=0)  # the start-up phase runs past the change
    u = env.unwrapped
    assert u.walker.time > 0.5 and u.commanded_speed == 0.5
    assert u.lost_ground(1.8) == ""
    assert u.lost_ground(2.1) == "lost_ground:speed"


BAD = [
    ("fast", TypeError, "speed_schedule must be None, True"),
    (3.0, TypeError, "speed_schedule must be None, True"),
    ({"mean_hold": 3.0}, TypeError, "speed_schedule must be None, True"),
    ([], ValueError, "speed profile must hold at least one"),
    ([(1.0,)], TypeError, "speed profile entry 0 must be a"),
    ([(2.0, 0.2), (1.0, 0.1)], ValueError, "speed profile times must increase strictly"),
    ([(2.0, 0.2), (2.0, 0.1)], ValueError, "speed profile times must increase strictly"),
    ([(math.nan, 0.2)], ValueError, r"speed profile time 0 must be within \(0, inf\] s"),
    ([(0.0, 0.2)], ValueError, r"speed profile time 0 must be within \(0, inf\] s"),
    ([(1.0, 0.9)], ValueError, r"speed profile speed 0 must be within \[0.05, 0.5\] m/s"),
    ([(1.0, math.nan)], ValueError, r"speed profile speed 0 must be within"),
    ([(1.0, "0.2")], TypeError, "speed profile speed 0 must be a real number"),
    (RandomSpeedSteps, TypeError, "speed_schedule must be None"),  # the class, not an instance
]


@pytest.mark.parametrize("value, error, match", BAD)
def test_bad_schedules_are_refused_naming_them(value, error, match):
    with pytest.raises(error, match=match):
        gym.make(GAIT, speed=(0.1, 0.2), speed_schedule=value)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"mean_hold": 0.5, "min_hold": 1.0}, ValueError, r"mean_hold must be within \[1, 60\]"),
        ({"min_hold": 0.0}, ValueError, r"min_hold must be within \(0, 60\] s"),
        ({"mean_hold": "4"}, TypeError, "mean_hold must be a real number"),
        ({"mean_hold": math.inf}, ValueError, "mean_hold must be within"),
        ({"speeds": (0.2, 0.1)}, ValueError, "RandomSpeedSteps.speeds must be .* low <= high"),
        ({"speeds": (0.1, 0.2, 0.3)}, TypeError, "RandomSpeedSteps.speeds must be a .* range"),
        ({"speeds": (0.2, 0.2)}, ValueError, "RandomSpeedSteps.speeds must be .* low < high"),
        ({"speeds": (0.01, 0.2)}, ValueError, r"speeds must be within \[0.05, 0.5\] m/s"),
        ({"speeds": (0.1, math.nan)}, ValueError, "RandomSpeedSteps.speeds must be within"),
        ({"speeds": 0.2}, ValueError, "RandomSpeedSteps.speeds must be .* low < high"),
        ({"speeds": "fast"}, TypeError, r"RandomSpeedSteps.speeds must be a \(low, high\) range"),
    ],
)
def test_bad_random_steps_are_refused_naming_the_field(kwargs, error, match):
    with pytest.raises(error, match=match):
        RandomSpeedSteps(**kwargs)


def test_random_steps_need_a_speed_range():
    with pytest.raises(ValueError, match=r"speed must be a \(low, high\) range with low < high"):
        gym.make(GAIT, speed=0.1, speed_schedule=True)


def test_random_steps_with_their_own_speeds_start_at_a_fixed_command():
    """An evaluation setting fixes the initial command; the schedule's ``speeds`` still step
    it over their whole range."""
    steps = RandomSpeedSteps(mean_hold=3.0, min_hold=2.5, speeds=(0.12, 0.22))
    env = gym.make(GAIT, speed=0.1, speed_schedule=steps)
    _, info = env.reset(seed=2)
    assert info["commanded_speed"] == 0.1
    commands = {float(obs[0]) for obs, _, _ in _walk(env, 16)}
    later = commands - {np.float32(0.1)}
    assert len(later) >= 2
    assert all(0.12 - 1e-6 <= v <= 0.22 + 1e-6 for v in later)
