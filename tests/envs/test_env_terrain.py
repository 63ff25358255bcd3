"""Terrain courses through gym.make (issue 22, point 1): the ``terrain`` kwarg of every env id,
the plane by default, a course drawn per episode or given, bad input refused."""

import math

import gymnasium as gym
import numpy as np
import pytest

from hexapod_env.model import robot
from hexapod_env.model.terrain import Course, CourseRanges, RoughGround

IDS = (
    "hexapod_env/ElSpiderGait-v0",
    "hexapod_env/ElSpiderGait-v1",
    "hexapod_env/ElSpiderBody-v0",
    "hexapod_env/ElSpiderBody-v1",
)
UPHILL = [(3.0, 10.0), (3.0, -10.0)]


def _rollout(env, n_steps, seed=5):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(1)
    out = [obs]
    for _ in range(n_steps):
        obs, reward, terminated, _, info = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape))
        out.append(np.append(obs, reward))
        assert not terminated, info["termination_reason"]
    return np.concatenate(out), info


@pytest.mark.parametrize("env_id", ["hexapod_env/ElSpiderGait-v1", "hexapod_env/ElSpiderBody-v1"])
def test_the_plane_is_the_default_and_unchanged(env_id):
    n = 2 if "Gait" in env_id else 5
    default, info = _rollout(gym.make(env_id), n)
    assert "ground_slope_deg" not in info
    for terrain in ("plane", None, Course(), [(2.0, 0.0)]):
        same, _ = _rollout(gym.make(env_id, terrain=terrain), n)
        assert np.array_equal(default, same)


@pytest.mark.parametrize("env_id", IDS)
def test_every_env_id_draws_a_seeded_course_per_episode(env_id):
    env = gym.make(env_id, terrain="course")
    _, info = env.reset(seed=11)
    course = info["terrain"]
    assert isinstance(course, Course) and not course.is_plane
    ranges = CourseRanges()
    assert ranges.n_segments[0] <= len(course.segments) <= ranges.n_segments[1]
    assert all(abs(s.slope_deg) <= ranges.slope_deg for s in course.segments)
    model = env.unwrapped.walker.model
    assert len(robot.ground_geoms(model)) == len(course.segments) + 2
    assert env.reset(seed=11)[1]["terrain"] == course
    assert env.reset(seed=12)[1]["terrain"] != course
    assert info["ground_slope_deg"] == 0.0  # the robot starts on the flat lead-in
    env.close()


def test_a_given_course_is_walked_and_its_slope_observed():
    """The gait env's zero action walks a given course: the trunk climbs the 10° segment, the
    observation's slope is the slope under the trunk, the plane's obs layout kept."""
    env = gym.make("hexapod_env/ElSpiderGait-v1", terrain=UPHILL)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    assert info["terrain"] == Course.from_list(UPHILL)
    assert obs.shape == gym.make("hexapod_env/ElSpiderGait-v1").observation_space.shape
    zero = np.zeros(env.action_space.shape)
    for _ in range(15):
        obs, _, terminated, _, info = env.step(zero)
        assert not terminated, info["termination_reason"]
    x, z = u.walker.data.qpos[0], u.walker.data.qpos[2]
    assert 1.0 < x < 3.0 and info["ground_slope_deg"] == 10.0
    assert z - Course.from_list(UPHILL).height(x) == pytest.approx(
        0.525 / math.cos(math.radians(10)), abs=0.03
    )
    slope = u.observation_structure
    i = list(slope).index("slope")
    start = sum(list(slope.values())[:i])
    assert obs[start] == pytest.approx(math.radians(10.0))


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (
            {"terrain": "hills"},
            ValueError,
            r"terrain must be one of \('plane', 'course', 'rough'\)",
        ),
        ({"terrain": [(float("nan"), 5.0)]}, ValueError, r"terrain: segments\[0\]: segment length"),
        ({"terrain": [(2.0, 30.0)]}, ValueError, r"segment slope_deg must be within \[-20, 20\]"),
        ({"terrain": [(2.0, -21.0)]}, ValueError, "segment slope_deg"),
        ({"terrain": [("2", 5.0)]}, TypeError, "segment length"),
        ({"terrain": 5}, TypeError, "terrain: a course must be a Course or a list"),
        ({"terrain": [(2.0,)]}, TypeError, r"\(length \[m\], slope \[deg\]\) pair"),
        (
            {"terrain": "course", "slope_deg": 10.0},
            ValueError,
            "slope_deg must be 0 with a terrain",
        ),
        ({"terrain": UPHILL, "slope_deg": (0.0, 5.0)}, ValueError, "slope_deg must be 0"),
    ],
)
def test_bad_terrain_is_refused_when_made(kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make("hexapod_env/ElSpiderGait-v1", **kwargs)


@pytest.mark.parametrize("env_id", ["hexapod_env/ElSpiderGait-v1", "hexapod_env/ElSpiderBody-v1"])
def test_rough_ground_is_drawn_per_episode_and_walked(env_id):
    env = gym.make(env_id, terrain="rough")
    _, info = env.reset(seed=4)
    ground = info["terrain"]
    assert isinstance(ground, RoughGround) and ground.amplitude == 0.02
    assert ground.wavelength == 0.6 and ground.start == 0.5
    model = env.unwrapped.walker.model
    assert model.nhfield == 1 and model.geom_type[robot.ground_geoms(model)[0]] == 1  # hfield
    assert env.reset(seed=4)[1]["terrain"] == ground
    assert env.reset(seed=5)[1]["terrain"] != ground
    env.reset(seed=4)
    zero = np.zeros(env.action_space.shape)
    for _ in range(4 if "Gait" in env_id else 20):
        _, _, terminated, _, info = env.step(zero)
        assert not terminated, info["termination_reason"]
    assert "ground_slope_deg" in info
    fixed = gym.make(env_id, terrain=RoughGround(amplitude=0.01, seed=7))
    assert fixed.reset(seed=0)[1]["terrain"] == RoughGround(amplitude=0.01, seed=7)


def test_bad_rough_ground_is_refused_when_made():
    with pytest.raises(ValueError, match="terrain must be one of"):
        gym.make("hexapod_env/ElSpiderGait-v1", terrain="bumpy")
    with pytest.raises(ValueError, match="slope_deg must be 0"):
        gym.make("hexapod_env/ElSpiderGait-v1", terrain="rough", slope_deg=5.0)
