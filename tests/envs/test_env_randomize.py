"""Randomised robots (issue 22, point 3): a payload, the ground's μ and the motor constants
drawn per episode into the physics and the energy meter, the controller left nominal, the
draws in info at reset; the fast step sees each episode's model."""

import copy
import math
import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from hexapod_env.envs.randomize import PAYLOAD_HEIGHT, RobotRandomization
from hexapod_env.model.motors import DEFAULT_MOTORS
from hexapod_env.walker import fast

GAIT = "hexapod_env/ElSpiderGait-v1"
ZERO = np.zeros(6)
TRUNK_MASS = 121.9


def _energy(env, n_steps=3):
    """Metered energy [J] of ``n_steps`` zero-action steps, and the final qpos."""
    total = 0.0
    for _ in range(n_steps):
        _, _, terminated, _, info = env.step(ZERO)
        assert not terminated, info["termination_reason"]
        total += info["energy"]
    return total, env.unwrapped.walker.data.qpos.copy()


def test_the_draws_lie_in_their_ranges_reach_physics_and_meter_and_differ_across_seeds():
    ranges = RobotRandomization()
    env = gym.make(GAIT, randomize=True)
    u = env.unwrapped
    nominal_r = DEFAULT_MOTORS.per_joint("joule_coeff")
    draws = []
    for seed in range(4):
        _, info = env.reset(seed=seed)
        robot = info["robot"]
        draws.append(robot)
        for name in ("payload_mass", "friction", "resistance_scale", "torque_constant_scale"):
            low, high = getattr(ranges, name)
            assert low <= robot[name] <= high, name
        x, y, z = robot["payload_position"]
        assert ranges.payload_x[0] <= x <= ranges.payload_x[1]
        assert ranges.payload_y[0] <= y <= ranges.payload_y[1] and z == PAYLOAD_HEIGHT
        model = u.walker.model
        trunk = u.walker.index.trunk_body
        assert model.body_mass[trunk] == pytest.approx(TRUNK_MASS + robot["payload_mass"])
        assert model.body_subtreemass[0] == pytest.approx(319.9 + robot["payload_mass"])
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        assert model.geom_friction[floor, 0] == robot["friction"] == info["friction"]
        scale = robot["resistance_scale"] / robot["torque_constant_scale"] ** 2
        np.testing.assert_allclose(u.walker.meter.model.r, nominal_r * scale, rtol=1e-12)
        # the controller is not told: nominal motors and its own μ
        np.testing.assert_array_equal(u.walker.controller.power_model.r, nominal_r)
        assert info["controller_friction"] == 0.6
        assert u.walker.controller.limits.friction == 0.6
        assert u.mass == pytest.approx(319.9)  # the reward's CoT: the nominal robot
    for name in ("payload_mass", "friction", "resistance_scale", "torque_constant_scale"):
        assert len({d[name] for d in draws}) == len(draws), name


def test_without_randomize_info_has_no_robot_and_the_model_is_nominal():
    env = gym.make(GAIT, randomize=False)
    _, info = env.reset(seed=0)
    assert "robot" not in info and info["friction"] == 0.8
    u = env.unwrapped
    assert u.walker.model.body_mass[u.walker.index.trunk_body] == TRUNK_MASS


def test_randomised_episodes_are_seeded():
    def episode():
        env = gym.make(GAIT, randomize=True)
        obs, info = env.reset(seed=7)
        rows = [obs]
        for _ in range(2):
            obs, reward, *_ = env.step(ZERO)
            rows.append(np.append(obs, reward))
        return info["robot"], rows

    (robot_a, rows_a), (robot_b, rows_b) = episode(), episode()
    assert robot_a == robot_b
    for a, b in zip(rows_a, rows_b, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_pickled_or_copied_randomised_env_walks_on_the_same():
    env = gym.make(GAIT, randomize=True)
    env.reset(seed=2)
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    walks = [[e.step(ZERO)[:2] for _ in range(2)] for e in [env, *clones]]
    for walk in walks[1:]:
        for (obs_a, reward_a), (obs_b, reward_b) in zip(walks[0], walk, strict=True):
            np.testing.assert_array_equal(obs_a, obs_b)
            # a clone's rewards differ by ~4e-16 from the second step on, randomize off too
            assert reward_a == pytest.approx(reward_b, rel=1e-12)
    assert clones[0].unwrapped.robot_draw == env.unwrapped.robot_draw
    model, copied = env.unwrapped.walker.model, clones[1].unwrapped.walker.model
    np.testing.assert_array_equal(model.body_mass, copied.body_mass)
    np.testing.assert_array_equal(model.geom_friction, copied.geom_friction)


def _fixed(**values):
    """Ranges fixing every draw: the defaults' midpoints, ``values`` where given."""
    base = {"payload_mass": 0.0, "payload_x": 0.0, "payload_y": 0.0, "friction": 0.8}
    base |= {"resistance_scale": 1.0, "torque_constant_scale": 1.0}
    return base | values


def test_a_heavier_payload_raises_the_metered_energy():
    energies = []
    for mass in (0.0, 40.0):
        env = gym.make(GAIT, randomize=_fixed(payload_mass=mass))
        env.reset(seed=0)
        energies.append(_energy(env)[0])
    assert energies[1] > 1.05 * energies[0]


def test_a_larger_resistance_raises_the_metered_energy_and_leaves_the_walk_alone():
    runs = []
    for scale in (1.0, 1.5):
        env = gym.make(GAIT, randomize=_fixed(resistance_scale=scale))
        env.reset(seed=0)
        runs.append(_energy(env))
    (e1, q1), (e2, q2) = runs
    np.testing.assert_array_equal(q1, q2)  # only the meter knows R
    assert e2 > 1.1 * e1


def test_a_larger_torque_constant_lowers_the_metered_energy():
    runs = []
    for scale in (1.0, 1.2):
        env = gym.make(GAIT, randomize=_fixed(torque_constant_scale=scale))
        env.reset(seed=0)
        runs.append(_energy(env)[0])
    assert runs[1] < 0.9 * runs[0]


def test_lower_drawn_friction_reaches_the_contacts():
    """A μ the controller's pyramid overestimates makes feet slip more."""
    slips = []
    for mu in (1.0, 0.3):
        env = gym.make(GAIT, slope_deg=12.0, randomize=_fixed(friction=mu))
        env.reset(seed=0)
        for _ in range(3):
            *_, info = env.step(ZERO)
        slips.append(info["max_foot_slip"])
    assert slips[1] > 2 * slips[0]


def test_the_fast_step_walks_randomised_episodes_as_the_reference(monkeypatch):
    def episodes():
        env = gym.make(GAIT, randomize=True, qp_every=2)
        rows = []
        for seed in (0, 1):  # a second episode: a new payload in the same model
            obs, info = env.reset(seed=seed)
            rows.append(obs)
            for _ in range(2):
                obs, reward, *_ = env.step(ZERO)
                rows.append(np.append(obs, reward))
        return rows, env.unwrapped.walker._fast is not None

    quick, used = episodes()
    monkeypatch.setattr(fast.FastSolve, "available", staticmethod(lambda walker: False))
    reference, unused = episodes()
    assert used and not unused
    for a, b in zip(quick, reference, strict=True):
        np.testing.assert_array_equal(a, b)


BAD = [
    ("yes", TypeError, "randomize must be None, False, True"),
    (1, TypeError, "randomize must be None, False, True"),
    ({"color": 1}, TypeError, "randomize has unknown keys"),
    ({"payload_mass": -1.0}, ValueError, r"randomize.payload_mass must be within \[0, 100\] kg"),
    ({"payload_mass": 200.0}, ValueError, r"randomize.payload_mass must be within \[0, 100\]"),
    ({"payload_mass": (30.0, 10.0)}, ValueError, "randomize.payload_mass .* low <= high"),
    ({"payload_mass": "10"}, TypeError, "randomize.payload_mass must be a number"),
    ({"friction": math.nan}, ValueError, r"randomize.friction must be within \(0, 2\]"),
    ({"friction": (0.0, 0.5)}, ValueError, r"randomize.friction must be within \(0, 2\]"),
    ({"resistance_scale": 0.0}, ValueError, r"randomize.resistance_scale must be within \(0, 3\]"),
    ({"torque_constant_scale": (0.9, 2.5)}, ValueError, r"torque_constant_scale .*\[0.5, 2\]"),
    ({"payload_x": 0.5}, ValueError, r"randomize.payload_x must be within \[-0.3, 0.3\] m"),
]


@pytest.mark.parametrize("value, error, match", BAD)
def test_bad_randomize_arguments_are_refused_naming_them(value, error, match):
    with pytest.raises(error, match=match):
        gym.make(GAIT, randomize=value)
