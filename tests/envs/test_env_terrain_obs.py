"""The terrain ahead in the observation (issue 22, point 4): ``observe_terrain=True`` appends
the ground heights ahead of and beside the trunk and under each foot's next foothold, 0 on a
plane, the course's heights on a course, after the speed schedule's preview entries; off by
default, and observing never changes the walk."""

import gymnasium as gym
import numpy as np
import pytest

from hexapod_env.envs import task
from hexapod_env.model.terrain import Course, RoughGround

IDS = (
    "hexapod_env/ElSpiderGait-v0",
    "hexapod_env/ElSpiderGait-v1",
    "hexapod_env/ElSpiderBody-v0",
    "hexapod_env/ElSpiderBody-v1",
)
HILL = [(2.0, 12.0), (2.0, -8.0)]  # from x = 0: the ground ahead rises at once
N_AHEAD = len(task.TERRAIN_AHEAD_X) * len(task.TERRAIN_SIDE_Y)


def _entries(env, obs):
    structure = env.unwrapped.observation_structure
    ahead = task.observed(obs, structure, "terrain_ahead")
    return ahead, task.observed(obs, structure, "foothold_heights")


def _expected_ahead(ground, qpos):
    """The ground heights at the documented sample points, from the ground's own function."""
    x, y = qpos[0], qpos[1]
    rows = [
        [ground.height_at(x + dx, y + dy) - ground.height_at(x, y) for dy in task.TERRAIN_SIDE_Y]
        for dx in task.TERRAIN_AHEAD_X
    ]
    return np.array(rows).ravel()


@pytest.mark.parametrize("env_id", IDS)
def test_on_a_course_the_entries_are_the_course_heights(env_id):
    env = gym.make(env_id, terrain=HILL, observe_terrain=True)
    obs, info = env.reset(seed=2)
    course = info["terrain"]
    assert isinstance(course, Course)
    zero = np.zeros(env.action_space.shape)
    for _ in range(3):
        assert env.observation_space.contains(obs)
        ahead, feet = _entries(env, obs)
        qpos = env.unwrapped.walker.data.qpos
        np.testing.assert_allclose(ahead, _expected_ahead(course, qpos), atol=2e-6)  # float32
        # the course rises ahead: 1.5 m up a 12° slope is 0.32 m above the trunk's ground
        assert ahead.reshape(len(task.TERRAIN_AHEAD_X), -1)[-1].min() > 0.2
        assert np.isfinite(feet).all() and (np.abs(feet) < 0.6).all()
        assert (feet > 0).any()  # the front feet stand up the slope
        obs, _, terminated, _, info = env.step(zero)
        assert not terminated, info["termination_reason"]


def test_on_rough_ground_the_entries_follow_its_heightfield_across_the_trunk():
    env = gym.make(IDS[1], terrain="rough", observe_terrain=True)
    obs, info = env.reset(seed=4)
    ground = info["terrain"]
    assert isinstance(ground, RoughGround)
    for _ in range(8):  # into the rough part, past its fade-in
        obs, _, terminated, _, _ = env.step(np.zeros(6))
        assert not terminated
    ahead, _ = _entries(env, obs)
    expected = _expected_ahead(ground, env.unwrapped.walker.data.qpos)
    np.testing.assert_allclose(ahead, expected, atol=2e-6)
    grid = expected.reshape(len(task.TERRAIN_AHEAD_X), -1)
    assert np.ptp(grid[1:], axis=1).max() > 1e-3  # heights differ beside the trunk too


@pytest.mark.parametrize(("env_id", "kwargs"), [(IDS[0], {"slope_deg": 10.0}), (IDS[2], {})])
def test_on_a_plane_every_terrain_entry_is_zero(env_id, kwargs):
    env = gym.make(env_id, observe_terrain=True, **kwargs)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        ahead, feet = _entries(env, obs)
        assert ahead.shape == (N_AHEAD,) and feet.shape == (6,)
        assert not ahead.any() and not feet.any()
        obs, *_ = env.step(np.zeros(env.action_space.shape))


def test_the_foothold_entries_predict_where_the_plan_lands_the_feet():
    """In the gait env an observation comes at a phase boundary; the feet that swing in the
    next (nominal) phase land where their entries said, up to the change of the ground's mean
    slope over one stride (a few mm here); a foot's first swing from the home stance lands
    half a step further than one stride (the entry is off by half a step's rise there)."""
    env = gym.make(IDS[1], terrain=HILL, observe_terrain=True)
    obs, info = env.reset(seed=1)
    u = env.unwrapped
    errors = []
    for step in range(7):
        _, feet = _entries(env, obs)
        x, y = u.walker.data.qpos[:2]
        k = u._next_phase
        obs, _, terminated, _, _ = env.step(np.zeros(6))
        assert not terminated
        phase = u.walker.planner.phase(k)
        landed = phase.feet_end[phase.swing]
        truth = info["terrain"].height_at(landed[:, 0], landed[:, 1]) - info["terrain"].height(x)
        error = np.abs(feet[phase.swing] - truth)
        assert error.max() < (0.02 if step == 0 else 0.005), (step, error)
        errors.extend(error)
        assert np.abs(truth).max() > 0.05  # the check is not on flat ground
    assert min(errors) < 1e-6  # exact where the ground's mean slope holds


def test_the_terrain_entries_follow_the_preview_entries():
    schedule = [(3.0, 0.2)]
    gait = gym.make(IDS[1], speed_schedule=schedule, terrain=HILL, observe_terrain=True)
    names = list(gait.unwrapped.observation_structure)
    assert names[-4:] == [
        "next_commanded_speed",
        "time_to_command_change",
        "terrain_ahead",
        "foothold_heights",
    ]
    assert names[: len(task.OBSERVATION_STRUCTURE)] == list(task.OBSERVATION_STRUCTURE)
    assert gait.observation_space.shape == (task.OBS_SIZE + 2 + N_AHEAD + 6,)
    obs, _ = gait.reset(seed=0)
    preview = task.observed(obs, gait.unwrapped.observation_structure, "next_commanded_speed")
    assert preview[0] == np.float32(0.2)
    body = gym.make(IDS[3], speed_schedule=schedule, terrain=HILL, observe_terrain=True)
    names = list(body.unwrapped.observation_structure)
    assert names[-6:] == [
        "next_commanded_speed",
        "time_to_command_change",
        "terrain_ahead",
        "foothold_heights",
        "episode_speed",
        "episode_command",
    ]
    obs, _ = body.reset(seed=0)
    assert body.observation_space.contains(obs)


@pytest.mark.parametrize("env_id", [IDS[1], IDS[3]])
def test_observing_the_terrain_changes_nothing_else(env_id):
    """Off by default (the observation of today); on, the same walk with the entries added."""
    runs = {}
    for observe in (None, False, True):
        kwargs = {} if observe is None else {"observe_terrain": observe}
        env = gym.make(env_id, terrain=HILL, **kwargs)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        rows = [obs]
        for _ in range(4):
            obs, reward, *_ = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape))
            rows.append(np.append(obs, reward))
        runs[observe] = (env.unwrapped.observation_structure, rows)
    structure, plain = runs[None]
    assert runs[False][0] == structure
    assert all(np.array_equal(a, b) for a, b in zip(plain, runs[False][1], strict=True))
    observed_structure, rows = runs[True]
    assert "terrain_ahead" not in structure and "terrain_ahead" in observed_structure
    kept = [
        np.concatenate(
            [task.observed(r[:-1] if i else r, observed_structure, n) for n in structure]
        )
        for i, r in enumerate(rows)
    ]
    for i, (a, b) in enumerate(zip(plain, kept, strict=True)):
        np.testing.assert_array_equal(a[:-1] if i else a, b)
        if i:
            assert a[-1] == rows[i][-1]  # the same reward, bit for bit


@pytest.mark.parametrize("bad", [1, 0, "yes", None, 1.0, [True]])
def test_a_non_bool_observe_terrain_is_refused_by_name(bad):
    with pytest.raises(TypeError, match="observe_terrain must be True or False"):
        gym.make(IDS[0], observe_terrain=bad)
    env = gym.make(IDS[0], observe_terrain=np.bool_(True))  # NumPy's bool is a bool
    assert "terrain_ahead" in env.unwrapped.observation_structure
